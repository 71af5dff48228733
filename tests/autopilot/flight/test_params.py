"""Flight parameters: registry rules, ArduPilot-like names, out-of-range values refused."""

import pytest

from autopilot.flight import FlightController, flight_param_groups
from autopilot.params import ParamError, ParamStore

pytestmark = pytest.mark.timeout(120)


@pytest.mark.parametrize("vehicle", ["heli", "plane"])
def test_registry_builds_with_names_within_16_characters(vehicle):
    store = ParamStore(flight_param_groups(vehicle))
    assert len(store) > 50
    assert all(len(spec.name) <= 16 for spec in store.specs)
    assert all(spec.description for spec in store.specs)


def test_expected_names():
    heli = ParamStore(flight_param_groups("heli"))
    for name in ("ATC_RAT_RLL_P", "ATC_RAT_PIT_IMAX", "ATC_ANG_YAW_P", "PSC_POSXY_P", "PSC_VELZ_I",
                 "WPNAV_SPEED", "WPNAV_RADIUS", "LAND_SPEED", "RTL_ALT", "ANGLE_MAX", "H_COL_HOVER",
                 "AHRS_RP_P", "INAV_TC_XY", "ARMING_CHECK", "DISARM_DELAY", "BATT_CAPACITY"):
        assert name in heli, name
    plane = ParamStore(flight_param_groups("plane"))
    for name in ("TECS_CLMB_MAX", "TECS_SPDWEIGHT", "NAVL1_PERIOD", "RLL2SRV_P", "PTCH2SRV_TCONST",
                 "WP_RADIUS", "WP_LOITER_RAD", "RTL_ALTITUDE", "TKOFF_ALT", "AIRSPEED_CRUISE"):
        assert name in plane, name


@pytest.mark.parametrize("name, value", [
    ("ATC_ANG_RLL_P", 100.0), ("WPNAV_SPEED", -1.0), ("ANGLE_MAX", float("nan")),
    ("ARMING_CHECK", 0.5), ("DISARM_DELAY", 1000), ("COMPASS_USE", 3),
])
def test_out_of_range_values_refused(name, value):
    store = ParamStore(flight_param_groups("heli"))
    before = store.get(name)
    with pytest.raises(ParamError) as err:
        store.set(name, value, persist=False)
    assert name in str(err.value)
    assert store.get(name) == before


def test_parameter_change_takes_effect_in_flight_code():
    store = ParamStore(flight_param_groups("heli"))
    fc = FlightController("heli", store)
    assert fc.pilot.track.params.speed == store.get("WPNAV_SPEED")
    store.set("WPNAV_SPEED", 8.0, persist=False)
    assert fc.pilot.track.params.speed == 8.0


def test_param_file_round_trip(tmp_path):
    from autopilot.runner import Runner, RunnerConfig

    path = tmp_path / "heli.param"
    path.write_text("WPNAV_SPEED 7\n# comment\nNOT_A_PARAM,3\n")
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, params_path=str(path)))
    assert runner.params.get("WPNAV_SPEED") == 7.0
    assert any("NOT_A_PARAM" in w for w in runner.warnings)
    runner.params.set("WPNAV_RADIUS", 3.5)
    assert "WPNAV_RADIUS,3.5" in path.read_text()
