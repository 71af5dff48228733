"""The three failsafes in flight, against the real ``autopilot`` process over UDP.

In each test a helicopter takes off in GUIDED, flies 40 m out and then:

* **GCS heartbeat loss**: the ground station (this test's pymavlink monitor, which
  sends a GCS HEARTBEAT every 0.2 simulated seconds until told to stop) falls silent;
* **battery low**: ``BATT_LOW_VOLT`` is raised above the pack voltage in flight, so
  the voltage has been low from that moment on and ``BATT_LOW_TIMER`` runs;
* **geofence**: ``FENCE_RADIUS`` 30 m, and the GUIDED target lies 80 m out.

Each must switch the vehicle to RTL (HEARTBEAT ``custom_mode`` 6), say why in a
STATUSTEXT, and bring it back over home and down. "On time" is measured on the
vehicle's own clock, ``time_boot_ms`` of its ATTITUDE stream (requested at 50 Hz
simulated, so it brackets any event to 20 ms): the failsafe's moment is the last
ATTITUDE sent before its STATUSTEXT, and it must come the threshold after the moment
it refers to within ``TOLERANCE``: the last heartbeat (dated by the answer to a
command sent right behind it), the parameter change (by its PARAM_VALUE echo), the
fence crossing (interpolated on the vehicle's GLOBAL_POSITION_INT). The vehicle's own
count in the heartbeat-loss STATUSTEXT is checked too.

The vehicle runs at a 10× or 20× speed-up, so every protocol and failsafe timer is
simulated time while the test waits on the wall clock (with deadlines).
"""

from __future__ import annotations

import re
import threading

import pytest

from .harness import M, distance_m, wait_ready

# Simulated seconds per wall second. The heartbeat-loss flight runs slower: its
# heartbeats come from a wall-clock thread, and at 10× a 0.5 s wall stall of this test
# process still leaves them inside FS_GCS_TIMEOUT (5 s simulated).
FAST, HEARTBEAT_SPEEDUP = 20.0, 10.0
TOLERANCE = 0.25  # s of vehicle time: a 50 Hz telemetry bracket each side plus a poll
RTL, GUIDED = 6, 4
OUT = 40.0  # m north of home where each failsafe finds the vehicle
BACK_RADIUS = 2.0  # m: "back at home"
# shared by all three flights: a quick RTL (short hover over home, then land)
PARAMS = {"RTL_ALT": 15, "RTL_LOIT_TIME": 1, "DISARM_DELAY": 2}

pytestmark = [pytest.mark.timeout(60)]


class GroundStationHeartbeat:
    """A GCS HEARTBEAT from the monitor every ``period`` wall seconds until :meth:`stop`."""

    def __init__(self, monitor, target: int, period: float = 0.02):
        self.monitor, self.target, self.period = monitor, target, period
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="gcs-heartbeat", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            self.monitor.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            if self._stop.wait(self.period):
                return

    def stop(self) -> float:
        """Send the last heartbeat; returns the vehicle's clock when it took it, s.

        A command goes out right behind it: the vehicle reads both in one poll and
        answers in that poll, so the ATTITUDE just before the COMMAND_ACK dates the
        heartbeat on the vehicle's clock, with no wall-clock latency in the figure.
        """
        self._stop.set()
        self._thread.join(timeout=5)
        mon = self.monitor
        since = mon.mark()
        mon.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        mon.mav.command_long_send(self.target, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                  M.MAVLINK_MSG_ID_SYSTEM_TIME, 0, 0, 0, 0, 0, 0)
        ack = mon.wait_record("COMMAND_ACK", lambda m: m.command == M.MAV_CMD_REQUEST_MESSAGE,
                              timeout=5, since=since)
        return vehicle_time(mon, ack.index)


def start(start_autopilot, tmp_path, speedup=FAST, **params):
    """A helicopter, ATTITUDE at 50 Hz and position at 20 Hz, ready to arm."""
    param_file = tmp_path / "failsafe.param"
    param_file.write_text("".join(f"{k},{v}\n" for k, v in {**PARAMS, **params}.items()))
    ap = start_autopilot("heli", speedup=speedup, seed=5, args=["--params", str(param_file)])
    mon = ap.monitor
    for msg_id, hz in ((M.MAVLINK_MSG_ID_ATTITUDE, 50.0), (M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 20.0)):
        ack = mon.command(ap.sysid, M.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)
        assert ack.result == M.MAV_RESULT_ACCEPTED
    wait_ready(mon)
    return ap


def take_off_and_fly_out(ap, north: float = OUT) -> tuple[float, float]:
    """GUIDED, arm, take off to 10 m, then a GUIDED target ``north`` m north of home;
    returns home (latitude, longitude) as the vehicle set it at arming."""
    mon = ap.monitor
    assert mon.command(ap.sysid, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                       GUIDED).result == M.MAV_RESULT_ACCEPTED
    assert mon.command(ap.sysid, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    since = mon.mark()  # home is set at arming: the HOME_POSITION from now on tells it
    assert mon.command(ap.sysid, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10.0).result == \
        M.MAV_RESULT_ACCEPTED
    home = mon.wait_for("HOME_POSITION", timeout=10, since=since, what="HOME_POSITION after arming")
    mon.wait_for("GLOBAL_POSITION_INT", lambda m: m.relative_alt >= 9500, timeout=20, since=since,
                 what="the helicopter at 10 m")
    mon.mav.set_position_target_local_ned_send(
        0, ap.sysid, 1, M.MAV_FRAME_LOCAL_NED, 0b110111111000, north, 0.0, -10.0,
        0, 0, 0, 0, 0, 0, 0, 0)
    return home.latitude / 1e7, home.longitude / 1e7


def distance_home(msg, home) -> float:
    return distance_m(msg.lat / 1e7, msg.lon / 1e7, *home)


def vehicle_time(mon, index: int) -> float:
    """The vehicle's clock (s) when it sent record ``index``: ``time_boot_ms`` of the
    last ATTITUDE before it (the vehicle sends in order; this link does not reorder)."""
    before = [r.msg for r in mon.records("ATTITUDE", since=max(0, index - 2000)) if r.index < index]
    assert before, f"no ATTITUDE before record {index}"
    return before[-1].time_boot_ms / 1000.0


def failsafe_rtl(ap, pattern: str, since: int, timeout: float = 20.0):
    """Wait for the failsafe's STATUSTEXT and the RTL it causes; returns (record, vehicle time)."""
    mon = ap.monitor
    text = mon.wait_record("STATUSTEXT", lambda m: re.search(pattern, m.text), timeout=timeout,
                           since=since, what=f"STATUSTEXT /{pattern}/")
    mon.wait_for("HEARTBEAT", lambda m: m.get_srcSystem() == ap.sysid and m.custom_mode == RTL,
                 timeout=5, since=text.index, what="RTL in the HEARTBEAT")
    return text, vehicle_time(mon, text.index)


def comes_home_and_lands(ap, home, since: int) -> float:
    """RTL brings the vehicle back over home and down; returns where it landed, m from home."""
    mon = ap.monitor
    mon.wait_for("GLOBAL_POSITION_INT", lambda m: distance_home(m, home) < BACK_RADIUS, timeout=20,
                 since=since, what=f"the vehicle back within {BACK_RADIUS} m of home")
    down = mon.wait_record("EXTENDED_SYS_STATE",
                           lambda m: m.landed_state == M.MAV_LANDED_STATE_ON_GROUND,
                           timeout=20, since=since, what="the vehicle landed")
    landed = distance_home(mon.wait_for("GLOBAL_POSITION_INT", timeout=5, since=down.index), home)
    assert landed < BACK_RADIUS
    return landed


def fly_out(ap, home) -> None:
    ap.monitor.wait_for("GLOBAL_POSITION_INT", lambda m: distance_home(m, home) > OUT - 5, timeout=20,
                        what=f"the helicopter {OUT - 5:g} m out")


def test_gcs_heartbeat_loss_rtl_on_time(start_autopilot, tmp_path, capsys):
    timeout = 5.0
    ap = start(start_autopilot, tmp_path, HEARTBEAT_SPEEDUP, FS_GCS_ENABLE=1,
               FS_GCS_TIMEOUT=timeout)
    mon = ap.monitor
    beat = GroundStationHeartbeat(mon, ap.sysid)
    try:
        home = take_off_and_fly_out(ap)
        fly_out(ap, home)
        assert not any("Failsafe" in t for t in mon.statustexts())  # heard all along
    finally:
        since = mon.mark()
        heard = beat.stop()
    text, acted = failsafe_rtl(ap, r"GCS Failsafe: no heartbeat", since)
    delay = acted - heard
    silent = float(re.search(r"for ([\d.]+) s", text.msg.text).group(1))
    assert timeout <= silent <= timeout + 0.1  # the vehicle's own count
    assert timeout - TOLERANCE <= delay <= timeout + TOLERANCE
    landed = comes_home_and_lands(ap, home, text.index)
    with capsys.disabled():
        print(f"\n[failsafe flight] GCS loss, FS_GCS_TIMEOUT {timeout:g} s: RTL {delay:.2f} s after "
              f"the last heartbeat ('{text.msg.text}'), landed {landed:.1f} m from home")


def test_battery_low_voltage_rtl_on_time(start_autopilot, tmp_path, capsys):
    timer = 3
    ap = start(start_autopilot, tmp_path, BATT_LOW_TIMER=timer)
    mon = ap.monitor
    home = take_off_and_fly_out(ap)
    fly_out(ap, home)
    volts = mon.wait_for("SYS_STATUS", timeout=5).voltage_battery / 1000.0
    threshold = round(volts + 2.0, 1)  # 2 V above: more than any sag the load can undo
    since = mon.mark()
    mon.mav.param_set_send(ap.sysid, 1, b"BATT_LOW_VOLT", threshold, M.MAV_PARAM_TYPE_REAL32)
    echo = mon.wait_record("PARAM_VALUE", lambda m: m.param_id == "BATT_LOW_VOLT", since=since)
    assert echo.msg.param_value == pytest.approx(threshold)
    low_from = vehicle_time(mon, echo.index)
    text, acted = failsafe_rtl(ap, r"Battery Failsafe: .* below BATT_LOW_VOLT", since)
    delay = acted - low_from
    assert timer - TOLERANCE <= delay <= timer + TOLERANCE
    status = mon.wait_for("SYS_STATUS", timeout=5, since=text.index)
    assert not status.onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_BATTERY
    landed = comes_home_and_lands(ap, home, text.index)
    with capsys.disabled():
        print(f"\n[failsafe flight] battery {volts:.1f} V, BATT_LOW_VOLT {threshold:.1f} V, "
              f"BATT_LOW_TIMER {timer} s: RTL {delay:.2f} s after the change, landed "
              f"{landed:.1f} m from home")


def test_geofence_breach_rtl_on_time_and_back_inside(start_autopilot, tmp_path, capsys):
    radius = 30.0
    ap = start(start_autopilot, tmp_path, FENCE_ENABLE=1, FENCE_TYPE=3, FENCE_RADIUS=radius,
               FENCE_ALT_MAX=50)
    mon = ap.monitor
    since = mon.mark()
    home = take_off_and_fly_out(ap, north=80.0)
    text, acted = failsafe_rtl(ap, r"Fence Breach: circle", since)
    # the crossing, interpolated on the vehicle's own position stream
    track = [(m.time_boot_ms / 1000.0, distance_home(m, home))
             for m in mon.messages("GLOBAL_POSITION_INT", since) if m.get_srcSystem() == ap.sysid]
    k = next(i for i, (_, d) in enumerate(track) if d > radius)
    (t0, d0), (t1, d1) = track[k - 1], track[k]
    crossed = t0 + (t1 - t0) * (radius - d0) / (d1 - d0)
    delay = acted - crossed
    assert -TOLERANCE <= delay <= TOLERANCE
    mon.wait_text(r"Fence breach cleared", timeout=20, since=text.index)
    mon.wait_for("GLOBAL_POSITION_INT", lambda m: distance_home(m, home) < radius - 2.0,
                 timeout=5, since=text.index, what="the vehicle back inside the fence")
    landed = comes_home_and_lands(ap, home, text.index)
    with capsys.disabled():
        print(f"\n[failsafe flight] fence radius {radius:g} m: RTL {delay:+.2f} s from the crossing "
              f"('{text.msg.text}'), back inside, landed {landed:.1f} m from home")
