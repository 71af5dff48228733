"""Arming checks and mode changes: refusals carry reasons, set_mode is the only switch."""

import math

import pytest

from autopilot.flight import FlightController, flight_param_groups
from autopilot.interface import MissionItem, Outcome
from autopilot.params import ParamStore

from tests.autopilot.flight.helpers import frames

pytestmark = pytest.mark.timeout(120)


def make(vehicle="heli"):
    store = ParamStore(flight_param_groups(vehicle))
    return FlightController(vehicle, store)


def test_healthy_vehicle_arms_and_sets_home():
    fc = make()
    frames(fc, 3.0)
    assert fc.nav.health.ok, fc.nav.health.reason
    assert fc.home_set
    result = fc.arm()
    assert result.ok, result.reason
    assert fc.armed and fc.status().armed


def test_arming_refused_without_gps_fix():
    fc = make()
    frames(fc, 3.0, gps_fix=1, gps_valid=False)
    result = fc.arm()
    assert result.outcome == Outcome.FAILED
    assert "GPS" in result.reason and "fix" in result.reason
    assert not fc.armed
    assert any("PreArm" in text for _, _, text in fc.messages)


def test_arming_refused_with_unhealthy_estimator():
    fc = make()
    frames(fc, 3.0)
    nan3 = (math.nan, math.nan, math.nan)
    frames(fc, 1.0, gyro=nan3, accel=nan3)
    assert not fc.nav.health.attitude
    result = fc.arm()
    assert result.outcome == Outcome.FAILED
    assert "Estimator not healthy" in result.reason and "IMU" in result.reason


def test_arming_refused_while_aligning():
    fc = make()
    frames(fc, 0.5)
    result = fc.arm()
    assert not result.ok and "aligning" in result.reason


def test_force_arm_skips_checks():
    fc = make()
    frames(fc, 0.5, gps_fix=0, gps_valid=False)
    assert fc.arm(force=True).ok


def test_arming_refused_in_a_mode_that_does_not_allow_it():
    fc = make()
    frames(fc, 3.0)
    assert fc.set_mode(9).ok  # LAND
    result = fc.arm()
    assert not result.ok and result.reason == "PreArm: Mode not armable: LAND"


@pytest.mark.parametrize("number, outcome, words", [
    (42, Outcome.UNSUPPORTED, "unknown mode 42"),
    (25, Outcome.DENIED, "enter SYSTEMID from a hover"),
    (23, Outcome.DENIED, "Set FOLL_ENABLE = 1"),
    (3, Outcome.DENIED, "no mission loaded"),
    (6, Outcome.DENIED, "landed"),
])
def test_set_mode_refusals_name_the_reason(number, outcome, words):
    fc = make()
    frames(fc, 3.0)
    result = fc.set_mode(number)
    assert result.outcome == outcome
    assert words in result.reason
    assert fc.mode.mode_number == 0
    assert any("refused" in text for _, _, text in fc.messages)


def test_position_modes_refused_without_position_estimate():
    fc = make()
    frames(fc, 3.0, gps_fix=1, gps_valid=False)
    result = fc.set_mode(5)
    assert result.outcome == Outcome.TEMPORARILY_REJECTED
    assert "LOITER needs a position estimate" in result.reason
    assert fc.set_mode(2).ok  # ALT_HOLD needs no GPS


def test_mode_changes_are_logged_with_reason():
    fc = make()
    frames(fc, 3.0)
    assert fc.set_mode(5).ok
    assert fc.status().mode_number == 5 and fc.status().guided_enabled
    assert any("STABILIZE -> LOITER" in text for _, _, text in fc.messages)
    assert fc.set_mode(5).reason.startswith("already")


def test_plane_mode_numbers():
    fc = make("plane")
    frames(fc, 3.0)
    assert fc.mode.name == "MANUAL"
    assert fc.set_mode(5).ok and fc.mode.name == "FBWA"
    assert fc.set_mode(12).ok and fc.mode.name == "LOITER"
    assert fc.set_mode(15).ok and fc.mode.name == "GUIDED"
    assert fc.set_mode(1).outcome == Outcome.UNSUPPORTED  # CIRCLE is not implemented


def test_auto_disarm_after_disarm_delay_when_idle_on_ground():
    fc = make()
    frames(fc, 3.0)
    assert fc.set_mode(4).ok and fc.arm().ok
    frames(fc, 9.0)
    assert fc.armed
    frames(fc, 1.5)
    assert not fc.armed
    assert any("auto disarm" in text for _, _, text in fc.messages)


def test_disarm_refused_in_flight_without_force():
    fc = make()
    frames(fc, 3.0)
    fc.arm()
    fc.land_detector.force(False, fc.nav)
    assert fc.disarm().outcome == Outcome.DENIED
    assert fc.disarm(force=True).ok


def test_takeoff_needs_arming_and_switches_to_guided():
    fc = make()
    frames(fc, 3.0)
    assert fc.takeoff(10.0).outcome == Outcome.TEMPORARILY_REJECTED
    fc.arm()
    assert fc.takeoff(float("nan")).outcome == Outcome.DENIED
    result = fc.takeoff(10.0)
    assert result.ok, result.reason
    assert fc.mode.name == "GUIDED"


def test_set_position_target_only_in_guided():
    fc = make()
    frames(fc, 3.0)
    result = fc.set_position_target(1.0, 0.0, -5.0, None, None, None, None)
    assert result.outcome == Outcome.TEMPORARILY_REJECTED and "GUIDED" in result.reason


def test_bad_mission_refused():
    fc = make()
    frames(fc, 3.0)
    bad = [MissionItem(16), MissionItem(16, lat_deg=float("nan"))]
    assert fc.set_mission(bad).outcome == Outcome.DENIED
    jump = [MissionItem(16), MissionItem(177, param1=9, param2=1)]
    assert "DO_JUMP" in fc.set_mission(jump).reason
