"""Excitation signals, SID_* checks, and SYSTEMID / aux-184 excitations flown on the simulator.

The logged input (SIDD.Targ, read back with pymavlink's DFReader) is compared with
each signal's defining formula (tests/autopilot/flight/sysid_reference.py, written
apart from the code: ArduPilot's chirp.cpp ported line by line, the thesis's sweep,
the doublet, the 3-2-1-1) at the exact signal time (SIDD.TimeUS − SIDS.TimeUS).
Figures are printed (run with ``-s``).
"""

import math

import numpy as np
import pytest

from autopilot.flight.excitation import (Chirp, Doublet, LinearSweep, PulseTrain, MULTISTEP_3211,
                                         SystemIdSetup, build_signal, check_setup, sid_params)
from autopilot.flight.parameters import flight_param_groups
from autopilot.interface import Outcome
from autopilot.params import ParamStore
from autopilot.runner import Runner, RunnerConfig

from tests.autopilot.flight import sysid_reference as ref
from tests.autopilot.flight.helpers import home_item, waypoint

LOITER, SYSTEMID, ALT_HOLD = 5, 25, 2
TOLERANCE = 1e-6  # of the magnitude


# ---------------------------------------------------------------- signals alone
@pytest.mark.parametrize("f0, f1, record, fade_in, fade_out", [
    (0.5, 40.0, 70.0, 15.0, 2.0),      # ArduCopter's defaults
    (0.2, 2.0, 60.0, 5.0, 2.0),        # the thesis's band
    (0.1, 5.0, 120.0, 0.0, 0.0),       # the paper's band, no fades
    (1.0, 1.0, 10.0, 1.0, 1.0),        # constant frequency (ArduPilot's is_equal branch)
])
def test_chirp_is_ardupilots_chirp(f0, f1, record, fade_in, fade_out):
    chirp = Chirp(3.0, f0, f1, record, fade_in, fade_out)
    worst = worst_f = 0.0
    for t in np.concatenate([np.linspace(-1.0, record + 1.0, 20001), [0.0, fade_in, chirp.const_freq,
                                                                        record - fade_out, record]]):
        want, w = ref.ardupilot_chirp(t, 3.0, record, f0, f1, fade_in, fade_out, 2.0 / f0)
        worst = max(worst, abs(chirp.sample(t) - want))
        if 0.0 < t <= record:
            worst_f = max(worst_f, abs(chirp.frequency(t) - w / (2 * math.pi)))
    assert chirp.const_freq == pytest.approx(2.0 / f0)
    assert worst <= 1e-12 and worst_f <= 1e-9


def test_linear_sweep_is_the_thesis_formula_with_long_first_periods():
    s = LinearSweep(1.5, 0.2, 2.0, 60.0, 5.0, 2.0)
    ts = np.linspace(0.0, 60.0, 30001)
    got = np.array([s.sample(t) for t in ts])
    want = np.array([ref.thesis_sweep(t, 1.5, 0.2, 2.0, 60.0, 5.0, 2.0) for t in ts])
    assert np.max(np.abs(got - want)) <= 1e-12
    # two 5 s periods at 0.2 Hz first, then the frequency rises linearly to 2 Hz
    assert s.const_freq == pytest.approx(10.0)
    assert s.frequency(5.0) == pytest.approx(0.2)
    assert s.frequency(35.0) == pytest.approx(0.2 + 1.8 * 25.0 / 50.0)
    assert s.frequency(60.0) == pytest.approx(2.0)


def test_doublet_and_3211_shapes():
    d = Doublet(2.0, 0.5, start=1.0)
    p = PulseTrain(1.0, 0.25, MULTISTEP_3211, start=0.5)
    for t in np.arange(0.0, 4.0, 0.001):
        assert d.sample(t) == ref.doublet(t, 2.0, 1.0, 1.0)
        assert p.sample(t) == ref.multistep_3211(t, 1.0, 2.0, 0.5)
    assert p.end == pytest.approx(0.5 + 7 * 0.25)


# ---------------------------------------------------------------- SID_* checks
def _heli_store():
    return ParamStore(flight_param_groups("heli"))


def _setup(**kw):
    base = dict(axis=8, magnitude=20.0, f_start_hz=0.5, f_stop_hz=4.0, t_fade_in=2.0, t_rec=15.0,
                t_fade_out=1.0, type=0, abort_ang=0.0, abort_alt=10.0)
    base.update(kw)
    return SystemIdSetup(**base)


@pytest.mark.parametrize("change, words", [
    (dict(axis=0), "SID_AXIS is 0"),
    (dict(axis=21), "SID_AXIS 21 is not an axis of this heli"),
    (dict(f_start_hz=4.0, f_stop_hz=4.0), "SID_F_START_HZ 4 must be below SID_F_STOP_HZ 4"),
    (dict(f_start_hz=5.0, f_stop_hz=2.0), "SID_F_START_HZ 5 must be below SID_F_STOP_HZ 2"),
    (dict(t_rec=0.0), "SID_T_REC 0 s must be positive"),
    (dict(t_rec=-1.0), "SID_T_REC"),
    (dict(t_fade_in=-1.0), "SID_T_FADE_IN -1 s must not be negative"),
    (dict(t_rec=3.0), "SID_T_REC 3 s must exceed the 4 s dwell"),
    (dict(t_fade_in=10.0, t_fade_out=10.0), "SID_T_FADE_IN + SID_T_FADE_OUT"),
    (dict(magnitude=0.0), "SID_MAGNITUDE 0 must be positive"),
    (dict(magnitude=500.0), "SID_MAGNITUDE 500 deg/s beyond the limit 120 deg/s of axis 8 (Rate Pitch) "
                            "set by ATC_RATE_P_MAX"),
    (dict(axis=2, magnitude=30.0), "set by ANGLE_MAX"),
    (dict(axis=11, magnitude=0.9), "set by H_CYC_MAX"),
    (dict(axis=13, magnitude=0.6), "SID_MAGNITUDE 0.6 beyond the limit"),
    (dict(f_stop_hz=40.0), "SID_F_STOP_HZ 40 above 25 Hz"),
    (dict(type=2, t_rec=2.0, t_fade_in=1.0), "SID_T_REC 2 s too short: the doublet needs 4 s"),
    (dict(type=3, t_rec=2.0, t_fade_in=1.0), "too short: the 3-2-1-1 needs"),
])
def test_inconsistent_setups_are_refused_naming_the_parameter(change, words):
    problem = check_setup(_setup(**change), "heli", _heli_store(), 100.0)
    assert problem is not None and words in problem, problem


def test_consistent_setup_is_accepted_for_every_type():
    for kind in range(4):
        assert check_setup(_setup(type=kind), "heli", _heli_store(), 100.0) is None
        signal = build_signal(_setup(type=kind))
        assert signal.duration == 15.0


def test_sid_axis_values_are_per_vehicle():
    heli = {s.name: s for s in sid_params("heli")}
    plane = {s.name: s for s in sid_params("plane")}
    assert set(heli["SID_AXIS"].values) == {0, *range(1, 14)}
    assert set(plane["SID_AXIS"].values) == {0, 20, 21, 22, 23}
    assert heli["SID_AXIS"].check(14) is not None  # ArduPilot's position axes are not offered


# ---------------------------------------------------------------- flown: helicopter
def _hover(tmp_path, seed=3, wind=""):
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, seed=seed, wind=wind,
                                 log_dir=str(tmp_path)))
    fc = runner.flight
    assert runner.run_until(lambda r: fc.nav.health.ok and fc.home_set, timeout=10.0)
    assert fc.set_mode(4).ok and fc.arm().ok and fc.takeoff(10.0).ok
    assert runner.run_until(lambda r: not fc.mode.taking_off, timeout=30.0)
    assert fc.set_mode(LOITER).ok
    runner.run_for(3.0)
    return runner


def _set_sid(runner, **values):
    for name, value in values.items():
        runner.params.set(f"SID_{name.upper()}", value, persist=False)


HELI_RUNS = [  # name, SID_* values
    ("roll rate chirp", dict(axis=7, type=0, magnitude=20.0, f_start_hz=0.5, f_stop_hz=4.0, t_rec=15.0,
                             t_fade_in=2.0, t_fade_out=1.0)),
    ("pitch rate linear sweep", dict(axis=8, type=1, magnitude=20.0, f_start_hz=0.5, f_stop_hz=4.0,
                                     t_rec=15.0, t_fade_in=2.0, t_fade_out=1.0)),
    ("yaw rate chirp", dict(axis=9, type=0, magnitude=20.0, f_start_hz=0.5, f_stop_hz=4.0, t_rec=15.0,
                            t_fade_in=2.0, t_fade_out=1.0)),
    ("collective mixer sweep", dict(axis=13, type=1, magnitude=0.05, f_start_hz=0.5, f_stop_hz=4.0,
                                    t_rec=15.0, t_fade_in=2.0, t_fade_out=1.0)),
    ("pitch angle doublet", dict(axis=2, type=2, magnitude=4.0, f_start_hz=0.5, f_stop_hz=2.0, t_rec=6.0,
                                 t_fade_in=1.0, t_fade_out=2.0)),
    ("roll mixer 3-2-1-1", dict(axis=10, type=3, magnitude=0.04, f_start_hz=0.5, f_stop_hz=2.0,
                                t_rec=5.0, t_fade_in=1.0, t_fade_out=1.5)),
]


@pytest.fixture(scope="module")
def heli_runs(tmp_path_factory):
    """One flight: take off, LOITER, each of HELI_RUNS in SYSTEMID, land; the log read back."""
    runner = _hover(tmp_path_factory.mktemp("heli_logs"))
    fc = runner.flight
    results = []
    for name, values in HELI_RUNS:
        _set_sid(runner, **values)
        start_height, start_mode = fc.height_above_home(), fc.mode.mode_number
        outcome = fc.set_mode(SYSTEMID)
        lean = excursion = 0.0
        ran = runner.time
        while fc.mode.mode_number == SYSTEMID and runner.time < ran + values["t_rec"] + 5.0:
            runner.step(1)
            lean = max(lean, math.degrees(math.acos(math.cos(fc.nav.roll) * math.cos(fc.nav.pitch))))
            excursion = max(excursion, abs(fc.height_above_home() - start_height))
        results.append(dict(name=name, values=values, outcome=outcome, start_mode=start_mode,
                            end_mode=fc.mode.mode_number, result=fc.sysid.result, lean=lean,
                            excursion=excursion, duration=runner.time - ran))
        runner.run_for(3.0)
    assert fc.land().ok
    assert runner.run_until(lambda r: not fc.armed, timeout=60.0)
    runner.close()
    log = runner.logger.path
    return dict(results=results, segments=ref.sid_segments(log), log=log, runner=runner)


@pytest.mark.parametrize("index", range(len(HELI_RUNS)), ids=[n for n, _ in HELI_RUNS])
def test_heli_excitation_runs_from_hover_and_ends_in_the_previous_mode(heli_runs, index):
    r = heli_runs["results"][index]
    print(f"\n{r['name']}: {r['duration']:.2f} s in SYSTEMID, max lean {r['lean']:.1f} deg, "
          f"height excursion {r['excursion']:.2f} m")
    assert r["outcome"].ok
    assert r["result"] == "finished"
    assert r["start_mode"] == LOITER and r["end_mode"] == LOITER
    assert r["duration"] == pytest.approx(r["values"]["t_rec"], abs=0.05)
    assert r["lean"] < 20.0 and r["excursion"] < 3.0


@pytest.mark.parametrize("index", range(len(HELI_RUNS)), ids=[n for n, _ in HELI_RUNS])
def test_logged_heli_input_matches_its_defining_formula(heli_runs, index):
    values = HELI_RUNS[index][1]
    sids, sidd = heli_runs["segments"][index]
    assert (sids.Ax, sids.TR) == (values["axis"], pytest.approx(values["t_rec"]))
    worst = _check_segment(sids, sidd, values)
    print(f"\n{HELI_RUNS[index][0]}: max |SIDD.Targ - formula| = {worst:.2e} of the magnitude "
          f"over {len(sidd)} samples")


def _check_segment(sids, sidd, v, dt=0.01):
    times = [(m.TimeUS - sids.TimeUS) * 1e-6 for m in sidd]
    # the whole record, one sample per control step, from dt to T_REC
    assert len(sidd) == round(v["t_rec"] / dt)
    assert times[0] == pytest.approx(dt) and times[-1] == pytest.approx(v["t_rec"])
    worst = 0.0
    for t, m in zip(times, sidd):
        want = ref.reference(v["type"], t, v["magnitude"], v["f_start_hz"], v["f_stop_hz"], v["t_rec"],
                             v["t_fade_in"], v["t_fade_out"])
        worst = max(worst, abs(m.Targ - want) / v["magnitude"])
        assert abs(m.Time - t) < 1e-5
    assert worst <= TOLERANCE
    return worst


def test_heli_log_carries_mode_changes_and_texts(heli_runs):
    from pymavlink import DFReader

    log = DFReader.DFReader_binary(str(heli_runs["log"]))
    modes, texts = [], []
    while True:
        m = log.recv_match(type=["MODE", "MSG"])
        if m is None:
            break
        (modes.append(m.ModeNum) if m.get_type() == "MODE" else texts.append(m.Message))
    assert modes.count(SYSTEMID) == len(HELI_RUNS)
    assert sum(t.startswith("SystemID Starting") for t in texts) == len(HELI_RUNS)
    assert sum(t == "SystemID Finished" for t in texts) == len(HELI_RUNS)


# ---------------------------------------------------------------- flown: aborts, refusals
@pytest.fixture(scope="module")
def hover(tmp_path_factory):
    runner = _hover(tmp_path_factory.mktemp("abort_logs"), seed=5)
    yield runner
    runner.close()


def _run_until_idle(runner, timeout):
    fc = runner.flight
    assert runner.run_until(lambda r: not fc.sysid.active, timeout=timeout, check_every=0.01)


def test_systemid_refused_when_landed(tmp_path):
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, seed=3))
    fc = runner.flight
    runner.run_until(lambda r: fc.nav.health.ok and fc.home_set, timeout=10.0)
    _set_sid(runner, axis=8)
    result = fc.set_mode(SYSTEMID)
    assert result.outcome == Outcome.DENIED and "from a hover" in result.reason


@pytest.mark.parametrize("values, words", [
    (dict(axis=0), "SID_AXIS is 0"),
    (dict(axis=8, f_start_hz=3.0, f_stop_hz=1.0), "SID_F_START_HZ 3 must be below SID_F_STOP_HZ 1"),
    (dict(axis=8, t_rec=0.0), "SID_T_REC 0 s must be positive"),
    (dict(axis=8, magnitude=300.0), "SID_MAGNITUDE 300 deg/s beyond the limit"),
])
def test_bad_setup_refused_in_flight_before_anything_moves(hover, values, words):
    fc = hover.flight
    base = dict(axis=8, type=0, magnitude=20.0, f_start_hz=0.5, f_stop_hz=4.0, t_rec=10.0, t_fade_in=1.0,
                t_fade_out=1.0, abort_ang=0.0, abort_alt=10.0)
    base.update(values)
    _set_sid(hover, **base)
    runs = fc.sysid.run_id
    result = fc.set_mode(SYSTEMID)
    assert result.outcome == Outcome.DENIED and words in result.reason
    assert fc.mode.mode_number == LOITER and not fc.sysid.active and fc.sysid.run_id == runs
    assert any(words in text for _, _, text in fc.messages)
    hover.run_for(0.5)


def _start(hover, **values):
    base = dict(axis=8, type=0, magnitude=20.0, f_start_hz=0.5, f_stop_hz=4.0, t_rec=15.0, t_fade_in=1.0,
                t_fade_out=1.0, abort_ang=0.0, abort_alt=10.0)
    base.update(values)
    _set_sid(hover, **base)
    assert hover.flight.set_mode(SYSTEMID).ok


def _recovered(hover, previous):
    fc = hover.flight
    hover.run_for(5.0)
    lean = math.degrees(math.acos(math.cos(fc.nav.roll) * math.cos(fc.nav.pitch)))
    assert fc.mode.mode_number == previous and fc.armed and not fc.landed
    assert lean < 5.0 and abs(fc.height_above_home() - 10.0) < 3.0
    return lean


def test_lean_limit_aborts_fades_and_recovers(hover):
    fc = hover.flight
    _start(hover, axis=2, magnitude=20.0, f_start_hz=0.3, f_stop_hz=1.0, abort_ang=8.0)
    t0 = hover.time
    _run_until_idle(hover, 20.0)
    assert fc.sysid.result.startswith("aborted: lean")
    assert hover.time - t0 < 10.0
    print(f"\nlean abort after {hover.time - t0:.2f} s: {fc.sysid.result}")
    _recovered(hover, LOITER)


def test_altitude_limit_aborts_and_recovers(hover):
    fc = hover.flight
    _start(hover, axis=13, magnitude=0.25, f_start_hz=0.2, f_stop_hz=1.0, t_rec=20.0, abort_alt=0.5)
    _run_until_idle(hover, 25.0)
    assert "height change" in fc.sysid.result and "SID_ABORT_ALT 0.5" in fc.sysid.result
    _recovered(hover, LOITER)


def test_mode_change_aborts_at_once(hover):
    fc = hover.flight
    _start(hover)
    hover.run_for(3.0)
    assert fc.set_mode(ALT_HOLD).ok
    assert not fc.sysid.active and fc.sysid.result == "aborted: mode change"
    assert any("SystemID aborted: mode change" in text for _, _, text in fc.messages)
    _recovered(hover, ALT_HOLD)
    assert fc.set_mode(LOITER).ok


def test_aux_switch_starts_and_stops_with_fade_back_to_the_previous_mode(hover):
    fc = hover.flight
    _set_sid(hover, axis=7, type=0, magnitude=20.0, f_start_hz=0.5, f_stop_hz=4.0, t_rec=15.0)
    assert fc.aux_function(184, 2).ok
    assert fc.mode.mode_number == SYSTEMID and fc.sysid.active
    hover.run_for(4.0)
    assert fc.aux_function(184, 0).ok
    assert fc.sysid.active  # fading out
    hover.run_for(0.6)
    assert not fc.sysid.active and fc.sysid.result == "aborted: stopped by aux switch"
    hover.run_for(0.1)
    assert fc.mode.mode_number == LOITER
    assert fc.aux_function(999, 2).outcome == Outcome.UNSUPPORTED


# ---------------------------------------------------------------- flown: plane
def _airborne(tmp_path, seed=7):
    runner = Runner(RunnerConfig(frame="plane", links=(), lockstep=True, seed=seed, airborne=True,
                                 log_dir=str(tmp_path)))
    fc = runner.flight
    assert runner.run_until(lambda r: fc.nav.health.ok, timeout=10.0)
    assert fc.arm().ok
    runner.run_for(3.0)
    return runner


PLANE_ELEVATOR = dict(axis=21, type=0, magnitude=0.1, f_start_hz=0.3, f_stop_hz=3.0, t_rec=20.0,
                      t_fade_in=2.0, t_fade_out=1.0, abort_ang=0.0, abort_alt=30.0)


@pytest.fixture(scope="module")
def plane_runs(tmp_path_factory):
    runner = _airborne(tmp_path_factory.mktemp("plane_logs"))
    fc = runner.flight
    out = {}
    # elevator chirp from level flight: AUTO on a straight leg at the start height
    home = fc.home
    assert fc.set_mission([home_item(home), waypoint(home, 8000.0, 0.0, fc.height_above_home())]).ok
    assert fc.set_mode(10).ok
    runner.run_for(10.0)
    _set_sid(runner, **PLANE_ELEVATOR)
    mode, h0 = fc.mode.mode_number, fc.height_above_home()
    out["elevator_start"] = fc.aux_function(184, 2)
    pitch = []
    while fc.sysid.active and runner.time < 60.0:
        runner.step(1)
        pitch.append(fc.nav.pitch)
    out.update(elevator_mode=(mode, fc.mode.mode_number), elevator_result=fc.sysid.result,
               elevator_pitch=np.degrees(np.array(pitch)), elevator_dh=fc.height_above_home() - h0)
    # altitude-reference sweep in LOITER (TECS flies the height)
    assert fc.set_mode(12).ok
    runner.run_for(40.0)  # onto the circle
    _set_sid(runner, axis=23, type=1, magnitude=5.0, f_start_hz=0.05, f_stop_hz=0.3, t_rec=60.0,
             t_fade_in=5.0, t_fade_out=2.0)
    out["altitude_start"] = fc.aux_function(184, 2)
    heights = []
    while fc.sysid.active and runner.time < 200.0:
        runner.step(1)
        heights.append(fc.height_above_home())
    out.update(altitude_result=fc.sysid.result, heights=np.array(heights), altitude_mode=fc.mode.mode_number)
    # a mode change stops a plane excitation at once
    _set_sid(runner, **PLANE_ELEVATOR)
    assert fc.aux_function(184, 2).ok
    runner.run_for(2.0)
    assert fc.set_mode(11).ok
    out["mode_change_result"] = fc.sysid.result
    runner.close()
    out["segments"] = ref.sid_segments(runner.logger.path)
    out["runner"] = runner
    return out


def test_plane_elevator_sweep_from_level_flight(plane_runs):
    r = plane_runs
    p = r["elevator_pitch"]
    print(f"\nplane elevator chirp: pitch {p.min():.1f}..{p.max():.1f} deg, height change "
          f"{r['elevator_dh']:+.1f} m")
    assert r["elevator_start"].ok
    assert r["elevator_result"] == "finished"
    assert r["elevator_mode"] == (10, 10)  # AUTO before and after
    assert np.ptp(p) > 2.0 and np.max(np.abs(p)) < 20.0
    assert abs(r["elevator_dh"]) < 10.0
    worst = _check_segment(r["segments"][0][0], r["segments"][0][1], PLANE_ELEVATOR)
    print(f"plane elevator: max |SIDD.Targ - ArduPilot chirp| = {worst:.2e} of the magnitude")


def test_plane_altitude_reference_sweep_moves_the_height(plane_runs):
    r = plane_runs
    h = r["heights"]
    print(f"\nplane altitude-reference sweep ±5 m: height {h.min():.1f}..{h.max():.1f} m")
    assert r["altitude_start"].ok and r["altitude_result"] == "finished" and r["altitude_mode"] == 12
    assert np.ptp(h) > 4.0
    sids, sidd = r["segments"][1]
    assert sids.Ax == 23 and max(abs(m.Targ) for m in sidd) == pytest.approx(5.0, rel=0.02)


def test_plane_mode_change_aborts(plane_runs):
    assert plane_runs["mode_change_result"] == "aborted: mode change"


def test_plane_refusals_name_the_reason(tmp_path):
    runner = _airborne(tmp_path)
    fc = runner.flight
    _set_sid(runner, **dict(PLANE_ELEVATOR, f_start_hz=3.0, f_stop_hz=0.3))
    result = fc.aux_function(184, 2)
    assert result.outcome == Outcome.DENIED and "SID_F_START_HZ 3 must be below SID_F_STOP_HZ 0.3" in result.reason
    _set_sid(runner, **dict(PLANE_ELEVATOR, axis=23))
    result = fc.aux_function(184, 2)  # FBWA has no height loop
    assert result.outcome == Outcome.DENIED and "SID_AXIS 23" in result.reason and "LOITER" in result.reason
    assert not fc.sysid.active
    runner.close()
