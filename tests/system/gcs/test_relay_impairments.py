"""Parameters, a 100-item mission and a log through a bad link, against the real autopilot.

`gcs.relay.LossyRelay` sits between the autopilot process and an in-process ground station:

* bursty loss (30 % long-run, bursts of 3 datagrams on average, Gilbert model), 5 %
  duplication, 10 % reordering and 50 ms + up to 200 ms of jitter each way: a full
  parameter download, a 100-item mission upload and an on-board log download must all
  complete and be exactly right (checked against a lossless pymavlink monitor and the
  log file on the vehicle's disk). One seed here, at real time (the upload alone takes
  about 95 s); `test_mission_protocol_lossy.py` runs the two mission state machines
  against each other through the same impairments over many seeds in simulated time;
* a 10 s link cut in the middle of each of the three transfers (the ground station's
  link-lost limit raised to 30 s): each one resumes after the cut and completes.

Wall times and relay counters are printed.
"""

import threading
import time
import zlib

import pytest

from gcs.relay import LossyRelay
from tests.system.gcs.support import (f32, make_mission, mavlink, message_values, wait_until,
                                      wire_values)

CUT = 10.0
SPEEDUP = 1.0


def _make_log(ap):
    """Arm (forced) on the ground and let DISARM_DELAY disarm: one on-board log."""
    ap.monitor.request(mavlink.MAVLink_command_long_message(
        1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 21196, 0, 0, 0, 0, 0),
        "COMMAND_ACK", lambda m: m.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 5.0)
    wait_until(lambda: ap.monitor.heartbeat(1, since=ap.monitor.mark()).base_mode & 128, 5, "armed")
    wait_until(lambda: not ap.monitor.heartbeat(1, since=ap.monitor.mark()).base_mode & 128, 20,
               "auto disarm")


def _setup(autopilot, ground_station, gcs_port, tmp_path, relay, **gs_options):
    log_dir = tmp_path / "logs"
    # real time: the vehicle's own timeouts (1 s per mission item request, in simulated time)
    # must be wall seconds, as on a real vehicle (faster runs shrink them)
    ap = autopilot("heli", links=[f"udpout:127.0.0.1:{relay.listen_address[1]}"],
                   extra=["--log-dir", str(log_dir)], speedup=SPEEDUP)
    _make_log(ap)
    reference = ap.monitor.param_list(1)
    gs = ground_station(f"udpin:127.0.0.1:{gcs_port}", **gs_options)
    v = gs.vehicle(1, timeout=30)
    state = v.wait_for(lambda s: s.has_home, 30, "HOME_POSITION")
    home = (state.home_latitude_deg, state.home_longitude_deg, state.home_altitude_msl)
    on_disk = sorted(log_dir.glob("*.BIN"))[-1].read_bytes()
    return ap, v, reference, home, on_disk


def _check(ap, params, reference, mission, log, on_disk):
    count = next(iter(reference.values())).param_count
    assert len(params) == count
    for index, msg in reference.items():
        p = params[msg.param_id]
        assert (p.index, p.type, f32(p.value)) == (index, msg.param_type, f32(msg.param_value))
    raw = ap.monitor.download_mission(1)
    assert [message_values(m) for m in raw[1:]] == [wire_values(it) for it in mission[1:]]
    assert log.data == on_disk and zlib.crc32(log.data) == zlib.crc32(on_disk)


@pytest.mark.slow
@pytest.mark.timeout(400)  # the upload takes about 95 s, 1 in 1000 simulated runs 240 s
def test_bursty_loss_and_jitter(autopilot, ground_station, gcs_port, tmp_path, capsys):
    relay = LossyRelay(("127.0.0.1", 0), ("127.0.0.1", gcs_port), loss=0.3, duplicate=0.05,
                       reorder=0.1, delay=0.05, jitter=0.2, burst=3.0, seed=5).start()
    try:
        ap, v, reference, home, on_disk = _setup(autopilot, ground_station, gcs_port, tmp_path, relay)
        times = {}
        t0 = time.monotonic()
        params = v.params.download()
        times["params"] = time.monotonic() - t0
        mission = make_mission(home, 100)
        t0 = time.monotonic()
        assert v.mission.upload(mission) == 100
        times["mission"] = time.monotonic() - t0
        t0 = time.monotonic()
        log = v.logs.download()
        times["log"] = time.monotonic() - t0
    finally:
        relay.stop()
    with capsys.disabled():
        print(f"\n[relay bursty 30% + jitter 50+0..200 ms] {len(params)} params {times['params']:.1f} s, "
              f"100-item upload {times['mission']:.1f} s, log {len(log.data)} B {times['log']:.1f} s; "
              f"a->b {relay.a_to_b}; b->a {relay.b_to_a}")
    for c in (relay.a_to_b, relay.b_to_a):
        assert 0.2 < c.dropped / c.received < 0.4 and c.bursts > 10 and c.duplicated
    _check(ap, params, reference, mission, log, on_disk)


def _with_cut(relay, run, fraction, cuts):
    """Run `run(progress)` on a thread, cutting the link once `fraction` is done."""
    out = {}

    def progress(done, total):
        if not cuts and done >= fraction * total:
            relay.cut(CUT)
            cuts.append(time.monotonic())

    def target():
        t0 = time.monotonic()
        try:
            out["result"] = run(progress)
        except Exception as exc:  # noqa: BLE001 - handed to the test thread
            out["error"] = exc
        out["seconds"] = time.monotonic() - t0

    thread = threading.Thread(target=target)
    thread.start()
    thread.join(90)
    assert not thread.is_alive(), "transfer did not finish"
    if "error" in out:
        raise out["error"]
    assert cuts, "the link was never cut"
    return out["result"], out["seconds"]


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_transfers_resume_after_a_ten_second_cut(autopilot, ground_station, gcs_port, tmp_path,
                                                 capsys):
    relay = LossyRelay(("127.0.0.1", 0), ("127.0.0.1", gcs_port), loss=0.05, duplicate=0.0,
                       reorder=0.0, delay=0.02, jitter=0.05, seed=6).start()
    try:
        ap, v, reference, home, on_disk = _setup(autopilot, ground_station, gcs_port, tmp_path, relay,
                                                 link_lost_after=30.0)
        mission = make_mission(home, 100)
        params, t_params = _with_cut(relay, lambda p: v.params.download(progress=p), 0.3, [])
        count, t_mission = _with_cut(relay, lambda p: v.mission.upload(mission, progress=p), 0.3, [])
        assert count == 100
        log, t_log = _with_cut(relay, lambda p: v.logs.download(progress=p), 0.3, [])
    finally:
        relay.stop()
    with capsys.disabled():
        print(f"\n[relay 10 s cut at 30 %] params {t_params:.1f} s, 100-item upload {t_mission:.1f} s, "
              f"log {len(log.data)} B {t_log:.1f} s; cut drops a->b {relay.a_to_b.cut}, "
              f"b->a {relay.b_to_a.cut}")
    for seconds in (t_params, t_mission, t_log):
        assert CUT <= seconds < CUT + 30
    _check(ap, params, reference, mission, log, on_disk)
