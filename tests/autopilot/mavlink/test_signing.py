"""MAVLink 2 signing on the vehicle: key files, SETUP_SIGNING, verification, replay, restart."""

import os
import stat

import pytest

from autopilot.mavlink import MavlinkEndpoint
from autopilot.mavlink.signing import (Signing, SigningKeyError, generate_key, read_key_file,
                                       signing_timestamp, write_key_file)
from autopilot.mavlink.wire import mavlink

from .fake_flight import FakeFlight
from .helpers import GCS_COMPID, GCS_SYSID, FakeClock, MemoryLink, make_store

pytestmark = pytest.mark.timeout(120)

M = mavlink
UNIX = 1.7e9
KEY = bytes(range(1, 33))


class Gcs:
    """A pymavlink encoder playing the ground station, optionally signing."""

    def __init__(self, key=None, link_id=0, unix=UNIX):
        self.mav = M.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=GCS_COMPID)
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.link_id = link_id
            self.mav.signing.sign_outgoing = True
            self.mav.signing.timestamp = signing_timestamp(unix)

    def pack(self, msg):
        data = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return data


def read_req(name=b"TST_GAIN"):
    return M.MAVLink_param_request_read_message(1, 1, name, -1)


@pytest.fixture
def rig(tmp_path):
    def make(key_path=None):
        clock, link = FakeClock(), MemoryLink()
        endpoint = MavlinkEndpoint(FakeFlight(), make_store(), 1, [link], clock,
                                   unix_clock=lambda: UNIX, signing_key_path=key_path)
        return endpoint, clock, link
    made = []

    def factory(key_path=None):
        r = make(key_path)
        made.append(r[0])
        return r
    yield factory
    for e in made:
        e.close()


def answers(endpoint, link, data):
    link.sent.clear()
    link.inject(data)
    endpoint.poll()
    return link.sent.of("PARAM_VALUE")


def test_key_file_is_0600_and_round_trips(tmp_path):
    key = generate_key()
    path = write_key_file(tmp_path / "k", key)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert read_key_file(path) == key
    os.chmod(path, 0o644)
    with pytest.raises(SigningKeyError, match="chmod 600"):
        read_key_file(path)


@pytest.mark.parametrize("content, why", [(b"abc", "hexadecimal"), (b"00" * 32, "all-zero")])
def test_bad_key_files_are_refused_with_one_line(tmp_path, content, why):
    path = tmp_path / "k"
    path.write_bytes(content)
    os.chmod(path, 0o600)
    with pytest.raises(SigningKeyError, match=why):
        read_key_file(path)


def test_unsigned_setup_then_only_signed_accepted(rig, tmp_path):
    key_path = tmp_path / "vehicle.key"
    endpoint, _, link = rig(key_path)
    plain = Gcs()
    assert answers(endpoint, link, plain.pack(read_req()))  # no key yet: everything accepted
    link.sent.clear()
    link.inject(plain.pack(M.MAVLink_setup_signing_message(1, 1, KEY, signing_timestamp(UNIX))))
    endpoint.poll()
    assert link.sent
    assert endpoint.signing.enabled and read_key_file(key_path) == KEY
    assert stat.S_IMODE(key_path.stat().st_mode) == 0o600
    assert all(m.get_msgbuf()[2] & 1 for m in link.sent)  # everything sent after is signed

    assert not answers(endpoint, link, plain.pack(read_req()))                  # unsigned
    assert not answers(endpoint, link, Gcs(generate_key()).pack(read_req()))    # wrong key
    good = Gcs(KEY)
    frame = good.pack(read_req())
    assert answers(endpoint, link, frame)
    assert not answers(endpoint, link, frame)                                   # replayed
    c = endpoint.signing.counters
    assert (c.rejected_unsigned, c.rejected_signature, c.rejected_replay, c.accepted) == (1, 1, 1, 1)
    assert endpoint.stats.rx_rejected == 3


def test_radio_status_accepted_unsigned_heartbeat_not(rig):
    endpoint, _, link = rig()
    endpoint.signing.set_key(KEY)
    seen = []
    endpoint.subscribe("RADIO_STATUS", seen.append)
    endpoint.subscribe("HEARTBEAT", seen.append)
    plain = Gcs()
    link.inject(plain.pack(M.MAVLink_radio_status_message(200, 190, 90, 50, 40, 10, 3)))
    link.inject(plain.pack(M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)))
    endpoint.poll()
    assert [m.get_type() for m in seen] == ["RADIO_STATUS"]
    assert endpoint.gcs.last_heard() is None  # a spoofed GCS heartbeat keeps no failsafe away


def test_forged_frame_with_future_timestamp_does_not_lock_out_the_real_sender(rig):
    endpoint, _, link = rig()
    endpoint.signing.set_key(KEY)
    forger = Gcs(generate_key(), unix=UNIX + 1e6)  # same stream ids, far-future timestamp
    assert not answers(endpoint, link, forger.pack(read_req()))
    assert answers(endpoint, link, Gcs(KEY).pack(read_req()))


def test_stale_new_stream_is_refused(rig):
    endpoint, _, link = rig()
    endpoint.signing.set_key(KEY)
    old = Gcs(KEY, unix=UNIX - 120)  # recorded two minutes ago, never seen by this vehicle
    assert not answers(endpoint, link, old.pack(read_req()))
    assert endpoint.signing.counters.rejected_replay == 1


def test_key_change_needs_current_key_and_disable_removes_file(rig, tmp_path):
    key_path = tmp_path / "vehicle.key"
    write_key_file(key_path, KEY)
    endpoint, _, link = rig(key_path)
    assert endpoint.signing.enabled  # loaded at start: survives a restart
    other = generate_key()
    link.inject(Gcs().pack(M.MAVLink_setup_signing_message(1, 1, other, 1)))
    endpoint.poll()
    assert endpoint.signing.key == KEY  # an unsigned key change is refused
    link.inject(Gcs(KEY).pack(M.MAVLink_setup_signing_message(1, 1, bytes(32), 0)))
    endpoint.poll()
    assert not endpoint.signing.enabled and not key_path.exists()
    assert "Signing disabled" in link.sent.texts()


def test_broadcast_setup_signing_is_ignored(rig):
    endpoint, _, link = rig()
    link.inject(Gcs().pack(M.MAVLink_setup_signing_message(0, 0, KEY, 1)))
    endpoint.poll()
    assert not endpoint.signing.enabled


def test_signing_object_timestamps_follow_wall_clock():
    now = [UNIX]
    signing = Signing(KEY, unix_clock=lambda: now[0])
    mav = M.MAVLink(None, 1, 1)
    signing.attach(mav, 3)
    assert mav.signing.link_id == 3 and mav.signing.timestamp == signing_timestamp(UNIX)
    now[0] += 10
    signing.stamp(mav)
    assert mav.signing.timestamp == signing_timestamp(UNIX + 10)


def test_gcs_heartbeats_reach_the_flight_code_for_the_failsafe(rig):
    endpoint, clock, link = rig()
    heard = []
    endpoint.flight.gcs_heartbeat = heard.append
    link.inject(Gcs().pack(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, 8, 0, 0, 4, 3)))
    link.inject(Gcs().pack(M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, 3, 0, 0, 4, 3)))
    endpoint.poll()
    assert heard == [clock()]  # only the GCS one, at the endpoint's clock
