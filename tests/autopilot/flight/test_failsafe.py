"""Failsafes on the simulated vehicle (lockstep): GCS heartbeat loss, low battery, geofence.

Each test measures when the failsafe acted (simulated seconds) and prints it (``-s``).
"""

import pytest

from autopilot.flight.failsafe import FAILSAFE_BATTERY, FAILSAFE_FENCE, FAILSAFE_GCS, GEOFENCE_BIT
from autopilot.mavlink.heartbeat import build_heartbeat
from autopilot.mavlink.wire import mavlink
from autopilot.runner import Runner, RunnerConfig

pytestmark = pytest.mark.timeout(120)

HELI_RTL, HELI_LAND, HELI_GUIDED, HELI_LOITER = 6, 9, 4, 5
PLANE_RTL, PLANE_LOITER, PLANE_FBWA = 11, 12, 5


def hovering(**params) -> Runner:
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, seed=3))
    fc = runner.flight
    for name, value in params.items():
        fc.params.set(name, value, persist=False)
    assert runner.run_until(lambda r: fc.nav.health.ok and fc.home_set, timeout=10.0)
    assert fc.set_mode(HELI_GUIDED).ok and fc.arm().ok and fc.takeoff(10.0).ok
    assert runner.run_until(lambda r: not fc.mode.taking_off, timeout=30.0)
    assert fc.set_mode(HELI_LOITER).ok
    return runner


def texts(runner, start=0.0):
    return [t for when, _, t in runner.messages if when >= start]


def run_with_heartbeats(runner, seconds, period=1.0):
    """Fly ``seconds`` with a GCS heartbeat every ``period`` (as the endpoint would report)."""
    fc = runner.flight
    end = runner.time + seconds
    while runner.time < end - 1e-9:
        fc.gcs_heartbeat(runner.time)
        runner.run_for(period)


@pytest.mark.parametrize("action, mode", [(1, HELI_RTL), (5, HELI_LAND)])
def test_heli_gcs_heartbeat_loss(action, mode, capsys):
    runner = hovering(FS_GCS_ENABLE=action, FS_GCS_TIMEOUT=3.0)
    fc = runner.flight
    run_with_heartbeats(runner, 4.0)
    assert fc.mode.mode_number == HELI_LOITER and not fc.failsafe.active
    last = runner.time - 1.0
    assert runner.run_until(lambda r: fc.mode.mode_number == mode, timeout=10.0)
    delay = runner.time - last
    assert 3.0 <= delay <= 3.2
    assert fc.failsafe.active & FAILSAFE_GCS
    hb = build_heartbeat(fc.status())
    assert hb.system_status == mavlink.MAV_STATE_CRITICAL
    assert any(t.startswith("GCS Failsafe: no heartbeat") for t in texts(runner))
    fc.gcs_heartbeat(runner.time)
    assert not fc.failsafe.active and "GCS Failsafe Cleared" in texts(runner)
    with capsys.disabled():
        print(f"\n[failsafe] heli FS_GCS_ENABLE={action} timeout 3 s: acted {delay:.2f} s after "
              f"the last heartbeat -> {fc.mode.name}")


def test_heli_gcs_failsafe_needs_a_gcs_first_and_is_off_by_default():
    runner = hovering()
    fc = runner.flight
    run_with_heartbeats(runner, 2.0)
    runner.run_for(15.0)  # FS_GCS_ENABLE 0 (ArduCopter's default): nothing happens
    assert fc.mode.mode_number == HELI_LOITER
    fc.params.set("FS_GCS_ENABLE", 1, persist=False)
    fresh = hovering(FS_GCS_ENABLE=1)  # enabled but no GCS ever heard: nothing happens
    fresh.run_for(10.0)
    assert fresh.flight.mode.mode_number == HELI_LOITER


def test_heli_battery_low_mah_rtl(capsys):
    runner = hovering(BATT_LOW_MAH=9500.0)  # 10 000 mAh pack: 500 mAh of flight
    fc = runner.flight
    start = runner.time
    assert runner.run_until(lambda r: fc.failsafe.active & FAILSAFE_BATTERY, timeout=300.0)
    runner.run_for(0.1)
    assert fc.mode.mode_number == HELI_RTL
    left = fc.params.get("BATT_CAPACITY") - fc.battery.consumed_mah
    assert 9400.0 < left < 9500.0
    status = fc.status()
    assert not status.sensors_healthy & (1 << 25)  # SYS_STATUS battery unhealthy
    assert any(t.startswith("Battery Failsafe") for t in texts(runner, start))
    with capsys.disabled():
        print(f"\n[failsafe] heli BATT_LOW_MAH 9500: RTL after {runner.time - start:.1f} s of hover "
              f"({fc.battery.consumed_mah:.0f} mAh used, {fc.battery.current:.1f} A)")


def test_heli_battery_low_volt_needs_the_timer(capsys):
    runner = hovering()
    fc = runner.flight
    volts = fc.battery.voltage
    fc.params.set("BATT_LOW_VOLT", volts + 1.0, persist=False)  # below it from now on
    fc.params.set("BATT_LOW_TIMER", 4, persist=False)
    start = runner.time
    assert runner.run_until(lambda r: fc.mode.mode_number == HELI_RTL, timeout=20.0)
    delay = runner.time - start
    assert 4.0 <= delay <= 4.2
    with capsys.disabled():
        print(f"\n[failsafe] heli BATT_LOW_VOLT {volts + 1:.1f} V, timer 4 s: RTL after {delay:.2f} s")


def test_heli_geofence_circle_breach_rtl_and_clears(capsys):
    runner = hovering(FENCE_ENABLE=1, FENCE_RADIUS=30.0, FENCE_ALT_MAX=50.0)
    fc = runner.flight
    assert fc.status().sensors_enabled & GEOFENCE_BIT and fc.status().sensors_healthy & GEOFENCE_BIT
    assert fc.set_mode(HELI_GUIDED).ok
    assert fc.set_position_target(80.0, 0.0, -10.0, None, None, None, None).ok
    start = runner.time
    assert runner.run_until(lambda r: fc.failsafe.active & FAILSAFE_FENCE, timeout=60.0)
    runner.run_for(0.1)
    breach_at = runner.time - start
    distance = fc.status().position_ned
    assert fc.mode.mode_number == HELI_RTL
    assert not fc.status().sensors_healthy & GEOFENCE_BIT
    assert any(t.startswith("Fence Breach: circle") for t in texts(runner, start))
    assert runner.run_until(lambda r: not fc.failsafe.active, timeout=60.0)
    assert "Fence breach cleared" in texts(runner, start)
    with capsys.disabled():
        print(f"\n[failsafe] heli fence radius 30 m: breach {breach_at:.1f} s after the dash at "
              f"{abs(distance[0]):.1f} m north, RTL, cleared at t+{runner.time - start:.1f} s")


def test_heli_geofence_altitude():
    runner = hovering(FENCE_ENABLE=1, FENCE_ALT_MAX=15.0)
    fc = runner.flight
    assert fc.set_mode(HELI_GUIDED).ok
    assert fc.set_position_target(0.0, 0.0, -25.0, None, None, None, None).ok
    assert runner.run_until(lambda r: fc.mode.mode_number == HELI_RTL, timeout=60.0)
    assert any("altitude" in t for t in texts(runner) if t.startswith("Fence Breach"))


def airborne_plane(**params) -> Runner:
    runner = Runner(RunnerConfig(frame="plane", links=(), lockstep=True, seed=7, airborne=True))
    fc = runner.flight
    for name, value in params.items():
        fc.params.set(name, value, persist=False)
    assert runner.run_until(lambda r: fc.nav.health.ok, timeout=10.0)
    assert fc.arm().ok
    return runner


def test_plane_gcs_short_then_long_actions(capsys):
    runner = airborne_plane(FS_GCS_ENABL=1, FS_SHORT_ACTN=2, FS_LONG_ACTN=1)
    fc = runner.flight
    assert fc.set_mode(PLANE_LOITER).ok
    run_with_heartbeats(runner, 3.0, period=0.5)
    last = runner.time - 0.5
    assert runner.run_until(lambda r: fc.mode.mode_number == PLANE_FBWA, timeout=5.0)
    short = runner.time - last
    assert runner.run_until(lambda r: fc.mode.mode_number == PLANE_RTL, timeout=10.0)
    long = runner.time - last
    assert 1.5 <= short <= 1.7 and 5.0 <= long <= 5.2
    assert fc.failsafe.active & FAILSAFE_GCS
    fc.gcs_heartbeat(runner.time)
    assert fc.mode.mode_number == PLANE_RTL  # a long failsafe's RTL stays, as ArduPlane
    with capsys.disabled():
        print(f"\n[failsafe] plane short FBWA after {short:.2f} s, long RTL after {long:.2f} s")


def test_plane_short_failsafe_restores_mode_when_link_returns():
    runner = airborne_plane(FS_GCS_ENABL=1, FS_SHORT_ACTN=1)
    fc = runner.flight
    assert fc.set_mode(PLANE_FBWA).ok
    run_with_heartbeats(runner, 2.0, period=0.5)
    assert runner.run_until(lambda r: fc.mode.mode_number == PLANE_LOITER, timeout=5.0)
    fc.gcs_heartbeat(runner.time)
    runner.run_for(0.1)
    assert fc.mode.mode_number == PLANE_FBWA and not fc.failsafe.active


def test_plane_battery_and_fence_rtl():
    runner = airborne_plane(FENCE_ENABLE=1, FENCE_RADIUS=200.0, FENCE_ALT_MAX=300.0)
    fc = runner.flight
    assert fc.set_mode(PLANE_FBWA).ok  # flies straight out from home
    assert runner.run_until(lambda r: fc.mode.mode_number == PLANE_RTL, timeout=30.0)
    assert fc.failsafe.active & FAILSAFE_FENCE
    runner2 = airborne_plane(BATT_LOW_MAH=9990.0)
    assert runner2.run_until(lambda r: r.flight.mode.mode_number == PLANE_RTL, timeout=30.0)
