"""What the bad-link transfer tests share: setting the vehicle up and checking the results.

Used by `test_relay_impairments.py` (bursty loss and jitter) and `test_relay_cut.py`
(a 10 s cut); two files so the two long real-time runs go to different test workers.
"""

import zlib

from tests.system.gcs.support import f32, mavlink, message_values, wait_until, wire_values

__all__ = ["CUT", "SPEEDUP", "make_log", "setup", "check"]

CUT = 10.0
SPEEDUP = 1.0


def make_log(ap):
    """Arm (forced) on the ground and let DISARM_DELAY disarm: one on-board log."""
    ap.monitor.request(mavlink.MAVLink_command_long_message(
        1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 21196, 0, 0, 0, 0, 0),
        "COMMAND_ACK", lambda m: m.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 5.0)
    wait_until(lambda: ap.monitor.heartbeat(1, since=ap.monitor.mark()).base_mode & 128, 5, "armed")
    wait_until(lambda: not ap.monitor.heartbeat(1, since=ap.monitor.mark()).base_mode & 128, 20,
               "auto disarm")


def setup(autopilot, ground_station, gcs_port, tmp_path, relay, **gs_options):
    log_dir = tmp_path / "logs"
    # real time: the vehicle's own timeouts (1 s per mission item request, in simulated time)
    # must be wall seconds, as on a real vehicle (faster runs shrink them)
    ap = autopilot("heli", links=[f"udpout:127.0.0.1:{relay.listen_address[1]}"],
                   extra=["--log-dir", str(log_dir)], speedup=SPEEDUP)
    make_log(ap)
    reference = ap.monitor.param_list(1)
    gs = ground_station(f"udpin:127.0.0.1:{gcs_port}", **gs_options)
    v = gs.vehicle(1, timeout=30)
    state = v.wait_for(lambda s: s.has_home, 30, "HOME_POSITION")
    home = (state.home_latitude_deg, state.home_longitude_deg, state.home_altitude_msl)
    on_disk = sorted(log_dir.glob("*.BIN"))[-1].read_bytes()
    return ap, v, reference, home, on_disk


def check(ap, params, reference, mission, log, on_disk):
    count = next(iter(reference.values())).param_count
    assert len(params) == count
    for index, msg in reference.items():
        p = params[msg.param_id]
        assert (p.index, p.type, f32(p.value)) == (index, msg.param_type, f32(msg.param_value))
    raw = ap.monitor.download_mission(1)
    assert [message_values(m) for m in raw[1:]] == [wire_values(it) for it in mission[1:]]
    assert log.data == on_disk and zlib.crc32(log.data) == zlib.crc32(on_disk)
