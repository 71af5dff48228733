"""Fuzzing both MAVLink stacks: framing, signing and every protocol state machine.

Properties (hypothesis, plus seeded random mutation of valid packets):

* no input raises out of the vehicle's link framer, the ground station's `Framer`, the
  vehicle endpoint's poll, or a ground-station protocol operation;
* no vehicle server raises inside the endpoint either (``handler_errors`` stays 0:
  the endpoint would survive it, but it would be a bug);
* a valid packet sent after garbage, in its own datagram, is still decoded: garbage
  costs only itself;
* signing: with a key loaded, nothing unsigned (other than RADIO_STATUS), mis-signed or
  replayed passes, whatever the bytes.
"""

import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from autopilot.mavlink import MavlinkEndpoint
from autopilot.mavlink.signing import Signing as VehicleSigning
from gcs.link.codec import Framer
from gcs.link.signing import Signing as GcsSigning
from gcs.services.channel import RttEstimator
from gcs.services.command import CommandSend
from gcs.services.log_files import LogDownloadOp, LogEntry, LogListOp
from gcs.services.mission import MissionDownload, MissionUpload
from gcs.services.param import ParamDownload, ParamEncoding, ParamRead, ParamSet
from gcs.mission_item import MissionItem
from tests.autopilot.mavlink.fake_flight import FakeFlight
from tests.autopilot.mavlink.helpers import FakeClock, MemoryLink, make_store
from tests.fuzz.corpus import M, mutate, packets, to_gcs, to_vehicle

pytestmark = pytest.mark.timeout(120)

FAST = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
KEY = bytes(range(7, 39))
VEHICLE_CORPUS = packets(to_vehicle(), 255, 190)
GCS_CORPUS = packets(to_gcs(), 1, 1)
PROBE = packets([M.MAVLink_param_request_read_message(1, 1, b"TST_GAIN", -1)], 250, 191)[0]
HEARTBEAT = packets([to_gcs()[0]], 1, 1)[0]


def endpoint_rig(key=None):
    clock, link = FakeClock(), MemoryLink()
    endpoint = MavlinkEndpoint(FakeFlight(home_set=True, home_lat_deg=47.4, home_lon_deg=8.5),
                               make_store(), 1, [link], clock, unix_clock=lambda: 1.7e9)
    if key is not None:
        endpoint.signing.set_key(key)
    return endpoint, clock, link


garbage = st.lists(st.binary(min_size=0, max_size=600), min_size=1, max_size=8)


@FAST
@given(chunks=garbage, datagram=st.booleans())
def test_vehicle_link_survives_any_bytes_and_still_decodes_after(chunks, datagram):
    link = MemoryLink(datagram=datagram)
    for chunk in chunks:
        link.inject(chunk)
    link.receive(0.0)
    if not datagram:
        link.inject(bytes(300))  # a stream framer needs the wreck flushed by non-marker bytes
        link.receive(0.0)
    link.inject(PROBE)
    got = link.receive(0.0)
    assert [m.get_type() for m in got][-1:] == ["PARAM_REQUEST_READ"]


@FAST
@given(chunks=garbage, datagram=st.booleans())
def test_gcs_framer_survives_any_bytes_and_still_decodes_after(chunks, datagram):
    framer = Framer()
    for chunk in chunks:
        framer.feed(chunk, datagram=datagram)
    if not datagram:
        framer.feed(bytes(1200))  # flush a partial frame the garbage left behind
    got = framer.feed(HEARTBEAT, datagram=True)
    assert [m.get_type() for m in got] == ["HEARTBEAT"]


@FAST
@given(seed=st.integers(0, 2 ** 32 - 1), count=st.integers(1, 60))
def test_vehicle_endpoint_mutated_protocol_traffic(seed, count):
    rng = random.Random(seed)
    endpoint, clock, link = endpoint_rig()
    for _ in range(count):
        frame = rng.choice(VEHICLE_CORPUS)
        link.inject(mutate(frame, rng, rng.choice(VEHICLE_CORPUS)) if rng.random() < 0.8 else frame)
        if rng.random() < 0.3:
            clock.advance(rng.choice((0.02, 0.5, 2.0)))
            endpoint.poll()
    endpoint.poll()
    link.sent.clear()
    link.inject(PROBE)
    endpoint.poll()
    assert link.sent.of("PARAM_VALUE"), "valid request after the garbage not answered"
    assert endpoint.handler_errors == 0
    endpoint.close()


def _field_strategy():
    ints = st.integers(-2 ** 31, 2 ** 31 - 1)
    floats = st.floats(allow_nan=True, allow_infinity=True, width=32)
    return ints, floats


@FAST
@given(data=st.data())
def test_vehicle_servers_take_any_field_values(data):
    """Well-framed messages with arbitrary field values (what mutation rarely reaches)."""
    ints, floats = _field_strategy()
    u8, u16 = st.integers(0, 255), st.integers(0, 65535)
    endpoint, clock, link = endpoint_rig()
    builders = [
        lambda: M.MAVLink_param_set_message(1, 1, data.draw(st.binary(max_size=16)),
                                            data.draw(floats), data.draw(u8)),
        lambda: M.MAVLink_param_request_read_message(1, 1, data.draw(st.binary(max_size=16)),
                                                     data.draw(st.integers(-32768, 32767))),
        lambda: M.MAVLink_mission_count_message(1, 1, data.draw(u16), data.draw(u8)),
        lambda: M.MAVLink_mission_item_int_message(
            1, 1, data.draw(u16), data.draw(u8), data.draw(u16), data.draw(u8), data.draw(u8),
            data.draw(floats), data.draw(floats), data.draw(floats), data.draw(floats),
            data.draw(ints), data.draw(ints), data.draw(floats), data.draw(u8)),
        lambda: M.MAVLink_mission_request_int_message(1, 1, data.draw(u16), data.draw(u8)),
        lambda: M.MAVLink_command_long_message(1, 1, data.draw(u16), data.draw(u8),
                                               *[data.draw(floats) for _ in range(7)]),
        lambda: M.MAVLink_command_int_message(1, 1, data.draw(u8), data.draw(u16), 0, 0,
                                              *[data.draw(floats) for _ in range(4)],
                                              data.draw(ints), data.draw(ints), data.draw(floats)),
        lambda: M.MAVLink_log_request_data_message(1, 1, data.draw(u16), data.draw(ints) & 0xFFFFFFFF,
                                                   data.draw(ints) & 0xFFFFFFFF),
        lambda: M.MAVLink_log_request_list_message(1, 1, data.draw(u16), data.draw(u16)),
        lambda: M.MAVLink_file_transfer_protocol_message(0, 1, 1, data.draw(st.binary(min_size=251,
                                                                                     max_size=251))),
        lambda: M.MAVLink_request_data_stream_message(1, 1, data.draw(u8), data.draw(u16), data.draw(u8)),
        lambda: M.MAVLink_setup_signing_message(1, 1, data.draw(st.binary(min_size=32, max_size=32)),
                                                data.draw(st.integers(0, 2 ** 64 - 1))),
        lambda: M.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, data.draw(u8), data.draw(u16), *[data.draw(floats) for _ in range(11)]),
    ]
    for _ in range(data.draw(st.integers(1, 12))):
        msg = builders[data.draw(st.integers(0, len(builders) - 1))]()
        link.inject(packets([msg], 255, 190)[0])
        if data.draw(st.booleans()):
            clock.advance(data.draw(st.sampled_from((0.02, 1.0, 5.0))))
        endpoint.poll()
    assert endpoint.handler_errors == 0
    endpoint.close()


@FAST
@given(seed=st.integers(0, 2 ** 32 - 1))
def test_signing_lets_nothing_forged_through_on_either_side(seed):
    """With a key, mutations of signed frames and unsigned frames never pass, except
    byte-identical fresh frames and RADIO_STATUS."""
    rng = random.Random(seed)
    signed = packets(to_vehicle(), 255, 190, key=KEY)
    unsigned = packets(to_vehicle(), 255, 190)
    vsign = VehicleSigning(KEY, unix_clock=lambda: 1.7e9)
    gsign = GcsSigning(KEY, unix_clock=lambda: 1.7e9)
    vlink = MemoryLink()
    vlink.attach_signing(vsign, 0)
    framer = Framer(signing=gsign)
    frames = [mutate(rng.choice(signed), rng, rng.choice(unsigned)) for _ in range(40)]
    frames += [rng.choice(unsigned) for _ in range(10)]
    for frame in frames:
        vlink.inject(frame)
    passed_v = vlink.receive(0.0)
    passed_g = [m for f in frames for m in framer.feed(f, datagram=True)]
    for msg in passed_v + passed_g:
        buf = bytes(msg.get_msgbuf())
        assert buf in signed or msg.get_type() == "RADIO_STATUS", msg


def _ops():
    rtt = RttEstimator()
    item = MissionItem(frame=3, command=16, x=47.4, y=8.5, z=10.0)
    entry = LogEntry(1, 900, 0)
    return [
        ParamDownload(lambda m: None, (1, 1), rtt, ParamEncoding.C_CAST),
        ParamRead(lambda m: None, (1, 1), rtt, ParamEncoding.C_CAST, "TST_GAIN"),
        ParamSet(lambda m: None, (1, 1), rtt, ParamEncoding.C_CAST, "TST_GAIN", 0.5,
                 M.MAV_PARAM_TYPE_REAL32),
        MissionUpload(lambda m: None, (1, 1), rtt, [item, item, item]),
        MissionDownload(lambda m: None, (1, 1), rtt),
        CommandSend(lambda m: None, (1, 1), rtt, M.MAV_CMD_COMPONENT_ARM_DISARM, (1,)),
        LogListOp(lambda m: None, (1, 1), rtt),
        LogDownloadOp(lambda m: None, (1, 1), rtt, entry),
    ]


@FAST
@given(seed=st.integers(0, 2 ** 32 - 1))
def test_gcs_protocol_operations_take_any_answer(seed):
    """Each ground-station operation fed mutated vehicle traffic and timeouts never raises;
    it either keeps going or ends with a result or a GcsError."""
    from gcs.errors import GcsError

    rng = random.Random(seed)
    decoder = Framer()
    msgs = []
    for _ in range(80):
        frame = rng.choice(GCS_CORPUS)
        msgs += decoder.feed(mutate(frame, rng, rng.choice(GCS_CORPUS)) if rng.random() < 0.7
                             else frame, datagram=True)
    for op in _ops():
        now = 0.0
        op.start(now)
        for msg in msgs:
            if op.done:
                break
            now += rng.choice((0.001, 0.05, 0.5))
            op.handle_message(msg, now)
            if not op.done and op.deadline is not None and now >= op.deadline:
                op.handle_timeout(now)
        for _ in range(1000):  # then silence: every operation must end by its retries (and stall time)
            if op.done:
                break
            now = max(now, op.deadline or now) + 0.01
            op.handle_timeout(now)
        assert op.done, type(op).__name__
        assert op.error is None or isinstance(op.error, GcsError), repr(op.error)


@pytest.mark.parametrize("side", ["vehicle", "gcs"])
def test_random_bytes_quick_volume(side):
    """A fast slice of the volume run (the full one is bench/fuzz_volume.py, marked slow)."""
    from bench.fuzz_volume import fuzz_gcs, fuzz_vehicle

    report = (fuzz_vehicle if side == "vehicle" else fuzz_gcs)(50_000, 5_000, seed=11)
    assert report.valid_processed == report.valid_sent > 0
