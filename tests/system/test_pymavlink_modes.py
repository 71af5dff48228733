"""pymavlink's ``mavutil`` names the autopilot's modes right, for both airframes.

What these tests prove, against the real ``autopilot`` process over UDP:

* the vehicle's HEARTBEAT makes ``master.flightmode`` show the ArduPilot mode name
  (pymavlink picks the copter or plane table from MAV_TYPE and decodes
  ``custom_mode`` because CUSTOM_MODE_ENABLED is set), from the first heartbeat
  on and after every change made with ``master.set_mode(NAME)``
  (MAV_CMD_DO_SET_MODE) or the legacy SET_MODE message;
* every change is acknowledged with MAV_RESULT_ACCEPTED, and the mode number in
  the heartbeat is the one in pymavlink's ``mode_mapping()``;
* a mode the vehicle lacks (copter POSHOLD, plane CRUISE) is refused with
  MAV_RESULT_UNSUPPORTED, one STATUSTEXT says why, and ``flightmode`` keeps the
  old name;
* AUTO (after a mission upload), and RTL/LAND in flight, show up by name too,
  with ``motors_armed()`` following the SAFETY_ARMED flag.
"""

from __future__ import annotations

import re

import pytest
from pymavlink import mavutil

from .harness import HOME, Item, M, upload_mission, wait_ready

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]


def change_mode(ap, name: str, legacy: bool = False) -> int:
    """Change mode by name as a pymavlink script does; returns the COMMAND_ACK result."""
    mon = ap.monitor
    number = mon.conn.mode_mapping()[name]
    since = mon.mark()
    if legacy:
        mon.mav.set_mode_send(ap.sysid, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)
        command = M.MAVLINK_MSG_ID_SET_MODE  # ArduPilot acknowledges SET_MODE as command 11
    else:
        mon.conn.set_mode(name)
        command = M.MAV_CMD_DO_SET_MODE
    ack = mon.wait_for("COMMAND_ACK", lambda m: mon.for_me(m) and m.command == command, since=since)
    if ack.result == M.MAV_RESULT_ACCEPTED:
        beat = mon.wait_for("HEARTBEAT", lambda m: m.get_srcSystem() == ap.sysid and m.custom_mode == number,
                            timeout=5, since=since, what=f"a HEARTBEAT in {name}")
        assert beat.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        assert mavutil.mode_string_v10(beat) == name
        # master.flightmode is updated by every heartbeat; a later one is still in this mode
        assert mon.conn.flightmode == name
    return ack.result


def assert_explained_once(mon, since: int, pattern: str) -> None:
    """One STATUSTEXT gives the reason of a refusal (not the flight code's and the
    command server's both)."""
    text = mon.wait_record("STATUSTEXT", lambda m: re.search(pattern, m.text), since=since)
    # texts go out at the end of the poll that handled the command: a heartbeat sent
    # after the first one comes from a later poll, so every copy has arrived by then
    mon.wait_for("HEARTBEAT", since=text.index, timeout=5)
    copies = [t for t in mon.statustexts(since) if re.search(pattern, t)]
    assert len(copies) == 1, copies


def assert_first_mode(ap, name: str, mav_type: int) -> None:
    beat = ap.heartbeat
    assert beat.type == mav_type
    assert beat.autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert mavutil.mode_string_v10(beat) == name
    assert ap.monitor.conn.flightmode == name


def test_heli_mode_names(start_autopilot):
    ap = start_autopilot("heli")
    mon = ap.monitor
    assert_first_mode(ap, "STABILIZE", M.MAV_TYPE_HELICOPTER)
    wait_ready(mon)

    for name in ("ALT_HOLD", "LOITER", "GUIDED", "LAND", "STABILIZE"):
        assert change_mode(ap, name) == M.MAV_RESULT_ACCEPTED, name
    assert change_mode(ap, "LOITER", legacy=True) == M.MAV_RESULT_ACCEPTED

    since = mon.mark()
    assert change_mode(ap, "POSHOLD") == M.MAV_RESULT_UNSUPPORTED
    assert mon.conn.flightmode == "LOITER"
    assert_explained_once(mon, since, r"unknown mode 16")

    lat, lon, _ = HOME
    ack = upload_mission(mon, ap.sysid, [
        Item(M.MAV_CMD_NAV_WAYPOINT, lat, lon, 0.0, frame=M.MAV_FRAME_GLOBAL),
        Item(M.MAV_CMD_NAV_TAKEOFF, lat, lon, 5.0),
        Item(M.MAV_CMD_NAV_WAYPOINT, lat + 2e-4, lon, 5.0),
    ])
    assert ack.type == M.MAV_MISSION_ACCEPTED
    assert change_mode(ap, "GUIDED") == M.MAV_RESULT_ACCEPTED
    # no auto-disarm after 10 s landed (1 s of wall time at 10×) before AUTO takes off
    since = mon.mark()
    mon.mav.param_set_send(ap.sysid, 1, b"DISARM_DELAY", 0, M.MAV_PARAM_TYPE_INT8)
    mon.wait_for("PARAM_VALUE", lambda m: m.param_id == "DISARM_DELAY" and m.param_value == 0, since=since)
    assert mon.command(ap.sysid, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    mon.wait_for("HEARTBEAT", lambda m: m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED, timeout=5)
    assert change_mode(ap, "AUTO") == M.MAV_RESULT_ACCEPTED
    assert mon.conn.motors_armed()
    mon.wait_for("GLOBAL_POSITION_INT", lambda m: m.relative_alt > 2000, timeout=30,
                 what="the helicopter climbing in AUTO")
    for name in ("RTL", "LAND"):
        assert change_mode(ap, name) == M.MAV_RESULT_ACCEPTED, name


def test_plane_mode_names(start_autopilot):
    ap = start_autopilot("plane")
    mon = ap.monitor
    assert_first_mode(ap, "MANUAL", M.MAV_TYPE_FIXED_WING)
    wait_ready(mon)

    for name in ("FBWA", "LOITER", "GUIDED", "RTL", "TAKEOFF", "MANUAL"):
        assert change_mode(ap, name) == M.MAV_RESULT_ACCEPTED, name
    assert change_mode(ap, "FBWA", legacy=True) == M.MAV_RESULT_ACCEPTED

    since = mon.mark()
    assert change_mode(ap, "CRUISE") == M.MAV_RESULT_UNSUPPORTED
    assert mon.conn.flightmode == "FBWA"
    assert_explained_once(mon, since, r"unknown mode 7")

    lat, lon, _ = HOME
    ack = upload_mission(mon, ap.sysid, [
        Item(M.MAV_CMD_NAV_WAYPOINT, lat, lon, 0.0, frame=M.MAV_FRAME_GLOBAL),
        Item(M.MAV_CMD_NAV_TAKEOFF, lat, lon, 30.0, params=(10.0, 0.0, 0.0, 0.0)),
        Item(M.MAV_CMD_NAV_WAYPOINT, lat + 5e-3, lon, 40.0),
    ])
    assert ack.type == M.MAV_MISSION_ACCEPTED
    assert change_mode(ap, "AUTO") == M.MAV_RESULT_ACCEPTED
    assert not mon.conn.motors_armed()
    assert mon.command(ap.sysid, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    mon.wait_for("HEARTBEAT", lambda m: m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED, timeout=5)
    assert mon.conn.motors_armed() and mon.conn.flightmode == "AUTO"
    mon.wait_for("GLOBAL_POSITION_INT", lambda m: m.relative_alt > 10000, timeout=40,
                 what="the plane climbing out in AUTO")
    for name in ("LOITER", "RTL"):
        assert change_mode(ap, name) == M.MAV_RESULT_ACCEPTED, name
