"""Excitation signals, SID_* checks, and SYSTEMID / aux-184 excitations flown on the simulator.

The logged input (SIDD.Targ, read back with pymavlink's DFReader) is compared with
each signal's defining formula (tests/autopilot/flight/sysid_reference.py, written
apart from the code: ArduPilot's chirp.cpp ported line by line, the thesis's sweep,
the doublet, the 3-2-1-1) at the exact signal time (SIDD.TimeUS − SIDS.TimeUS).
The plane flies its mixer, altitude-reference, pitch-angle and roll-rate inputs from
level flight; helicopter and plane aborts on the attitude and height limits are
checked to fade the injected input out (a raised cosine, step by step) and to recover.
Figures are printed (run with ``-s``).
"""

import math

import numpy as np
import pytest

from autopilot.flight.excitation import (Chirp, Doublet, LinearSweep, PulseTrain, MULTISTEP_3211,
                                         SystemIdSetup, build_signal, check_setup, sid_params)
from autopilot.flight.parameters import flight_param_groups
from autopilot.flight.sysid import ABORT_FADE_TIME
from autopilot.interface import Outcome
from autopilot.params import ParamStore
from autopilot.runner import Runner, RunnerConfig

from tests.autopilot.flight import sysid_reference as ref
from tests.autopilot.flight.helpers import home_item, waypoint

pytestmark = pytest.mark.timeout(180)  # the module fixtures fly minutes of simulated time in lockstep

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
    assert set(plane["SID_AXIS"].values) == {0, *range(20, 29)}
    assert heli["SID_AXIS"].check(14) is not None  # ArduPilot's position axes are not offered


def _plane_store(**values):
    store = ParamStore(flight_param_groups("plane"))
    for name, value in values.items():
        store.set(name, value, persist=False)
    return store


@pytest.mark.parametrize("change, params, words", [
    (dict(axis=24, magnitude=50.0), {}, "SID_MAGNITUDE 50 deg beyond the limit 45 deg of axis 24 (Input Roll Angle) "
                                        "set by ROLL_LIMIT_DEG"),
    (dict(axis=25, magnitude=21.0), {}, "limit 20 deg of axis 25 (Input Pitch Angle) set by PTCH_LIM_MAX_DEG"),
    (dict(axis=25, magnitude=16.0), dict(PTCH_LIM_MIN_DEG=-15.0), "limit 15 deg of axis 25 (Input Pitch Angle) "
                                                                  "set by PTCH_LIM_MIN_DEG"),
    (dict(axis=26, magnitude=80.0), {}, "limit 75 deg/s of axis 26 (Rate Roll) set by RLL2SRV_RMAX"),
    (dict(axis=27, magnitude=40.0), dict(PTCH2SRV_RMAX_DN=30.0), "limit 30 deg/s of axis 27 (Rate Pitch) set by "
                                                                 "PTCH2SRV_RMAX_DN"),
    (dict(axis=28, magnitude=100.0), {}, "limit 95.493 deg/s of axis 28 (Rate Yaw) set by SURF_RUD_MAX / "
                                         "YAW2SRV_DAMP"),
    (dict(axis=28, magnitude=1.0), dict(YAW2SRV_DAMP=0.0), "set by YAW2SRV_DAMP 0 (the yaw damper is off)"),
    (dict(axis=21, magnitude=1.5), {}, "limit 1 of axis 21 (Mixer Elevator) set by the full surface travel"),
    (dict(axis=13), {}, "SID_AXIS 13 is not an axis of this plane"),
])
def test_plane_magnitude_limits_name_the_loop_limit(change, params, words):
    problem = check_setup(_setup(**change), "plane", _plane_store(**params), 100.0)
    assert problem is not None and words in problem, problem


def test_plane_angle_and_rate_axes_accept_magnitudes_within_the_limits():
    for axis, magnitude in ((24, 45.0), (25, 20.0), (26, 75.0), (27, 45.0), (28, 95.0)):
        assert check_setup(_setup(axis=axis, magnitude=magnitude), "plane", _plane_store(), 100.0) is None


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


def _abort_and_fade(runner, injected, timeout):
    """Step until the run aborts, then through its fade-out.

    Returns [(time since the abort, signal time, injected value)], one per control step
    from the abort's step to the first step without input; `injected()` reads the value
    the controllers are given (in the axis unit).
    """
    fc = runner.flight
    end = runner.time + timeout
    while fc.sysid.active and not fc.sysid.result and runner.time < end:
        runner.step(1)
    assert fc.sysid.result.startswith("aborted"), fc.sysid.result
    aborted = fc.time
    fade = [(0.0, fc.sysid.time, injected())]
    while fc.sysid.active and runner.time < end:
        runner.step(1)
        fade.append((fc.time - aborted, fc.sysid.time, injected()))
    assert not fc.sysid.active
    return fade


def _check_fade(fade, v, dt=0.01):
    """The input after an abort is the signal times a raised cosine falling to zero over
    ABORT_FADE_TIME, one step at a time, never a step to zero; returns the largest change
    between steps (of the magnitude)."""
    a = v["magnitude"]
    assert len(fade) == round(ABORT_FADE_TIME / dt) + 1
    assert fade[-1][0] == pytest.approx(ABORT_FADE_TIME) and fade[-1][2] == 0.0
    for elapsed, t, value in fade[:-1]:
        window = 0.5 + 0.5 * math.cos(math.pi * elapsed / ABORT_FADE_TIME)
        want = window * ref.reference(v["type"], t, a, v["f_start_hz"], v["f_stop_hz"], v["t_rec"],
                                      v["t_fade_in"], v["t_fade_out"])
        assert abs(value - want) <= TOLERANCE * a, (elapsed, value, want)
    values = [value for _, _, value in fade]
    assert abs(values[-2]) <= 1e-3 * a  # almost nothing left when the input stops
    biggest = max(abs(b - c) for b, c in zip(values, values[1:])) / a
    assert biggest < 0.1
    return biggest


def test_lean_limit_aborts_fades_and_recovers(hover):
    fc = hover.flight
    values = dict(axis=2, type=0, magnitude=20.0, f_start_hz=0.3, f_stop_hz=1.0, t_rec=15.0, t_fade_in=1.0,
                  t_fade_out=1.0, abort_ang=8.0)
    _start(hover, **values)
    t0 = hover.time
    fade = _abort_and_fade(hover, lambda: fc.sysid.sample, 20.0)
    assert fc.sysid.result.startswith("aborted: lean")
    assert hover.time - t0 < 10.0
    step = _check_fade(fade, values)
    print(f"\nlean abort after {hover.time - t0:.2f} s: {fc.sysid.result}; faded out over {fade[-1][0]:.2f} s, "
          f"largest change per step {step:.3f} of the magnitude")
    _recovered(hover, LOITER)


def test_altitude_limit_aborts_and_recovers(hover):
    fc = hover.flight
    values = dict(axis=13, type=0, magnitude=0.25, f_start_hz=0.2, f_stop_hz=1.0, t_rec=20.0, t_fade_in=1.0,
                  t_fade_out=1.0, abort_alt=0.5)
    _start(hover, **values)
    fade = _abort_and_fade(hover, lambda: fc.sysid.sample, 25.0)
    assert "height change" in fc.sysid.result and "SID_ABORT_ALT 0.5" in fc.sysid.result
    _check_fade(fade, values)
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
PLANE_LOOP_RUNS = [  # name, SID_* values: the attitude loops' inputs, from level flight in AUTO
    ("pitch angle chirp", dict(PLANE_ELEVATOR, axis=25, magnitude=5.0)),
    ("roll rate linear sweep", dict(PLANE_ELEVATOR, axis=26, type=1, magnitude=20.0, f_start_hz=0.4,
                                    f_stop_hz=2.5, t_rec=15.0)),
]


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
    # the attitude loops' inputs, on the same straight leg
    out["loop_runs"] = []
    for name, values in PLANE_LOOP_RUNS:
        runner.run_for(5.0)
        _set_sid(runner, **values)
        mode, h0 = fc.mode.mode_number, fc.height_above_home()
        start = fc.aux_function(184, 2)
        attitude, offsets = [], []
        while fc.sysid.active and runner.time < 200.0:
            runner.step(1)
            attitude.append((fc.nav.roll, fc.nav.pitch, *fc.nav.rates))
            offsets.append((*fc.pilot.attitude.angle_offset, *fc.pilot.attitude.rate_offset))
        runner.run_for(0.1)
        out["loop_runs"].append(dict(name=name, start=start, modes=(mode, fc.mode.mode_number),
                                     result=fc.sysid.result, dh=fc.height_above_home() - h0,
                                     attitude=np.degrees(np.array(attitude)), offsets=np.degrees(np.array(offsets)),
                                     after=(*fc.pilot.attitude.angle_offset, *fc.pilot.attitude.rate_offset)))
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
    sids, sidd = r["segments"][1 + len(PLANE_LOOP_RUNS)]
    assert sids.Ax == 23 and max(abs(m.Targ) for m in sidd) == pytest.approx(5.0, rel=0.02)


@pytest.mark.parametrize("index", range(len(PLANE_LOOP_RUNS)), ids=[n for n, _ in PLANE_LOOP_RUNS])
def test_plane_attitude_loop_inputs_from_level_flight(plane_runs, index):
    """Pitch-angle and roll-rate inputs reach the attitude loops and end back in AUTO."""
    r, (name, values) = plane_runs["loop_runs"][index], PLANE_LOOP_RUNS[index]
    roll, pitch, p, q, _ = r["attitude"].T
    column = {25: 1, 26: 2}[values["axis"]]  # angle_offset (bank, pitch), rate_offset (p, q, r), deg
    injected = r["offsets"][:, column]
    others = np.delete(r["offsets"], column, axis=1)
    print(f"\nplane {name}: roll {roll.min():.1f}..{roll.max():.1f} deg, pitch {pitch.min():.1f}.."
          f"{pitch.max():.1f} deg, p {np.ptp(p):.0f} deg/s, q {np.ptp(q):.0f} deg/s peak to peak, height "
          f"change {r['dh']:+.1f} m")
    assert r["start"].ok and r["result"] == "finished"
    assert r["modes"] == (10, 10)  # AUTO before and after
    assert np.max(np.abs(injected)) == pytest.approx(values["magnitude"], rel=0.02) and not others.any()
    assert r["after"] == (0.0,) * 5  # cleared at the end
    if values["axis"] == 25:
        assert np.ptp(pitch) > values["magnitude"] and np.ptp(roll) < 3.0
    else:
        assert np.ptp(p) > values["magnitude"] and np.max(np.abs(roll)) < 30.0
    assert abs(r["dh"]) < 10.0
    sids, sidd = plane_runs["segments"][1 + index]
    assert sids.Ax == values["axis"]
    worst = _check_segment(sids, sidd, values)
    print(f"plane {name}: max |SIDD.Targ - formula| = {worst:.2e} of the magnitude over {len(sidd)} samples")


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


# ---------------------------------------------------------------- flown: plane aborts
@pytest.fixture(scope="module")
def cruise(tmp_path_factory):
    """A plane in AUTO on a long straight leg at its start height (level flight)."""
    runner = _airborne(tmp_path_factory.mktemp("plane_abort_logs"), seed=9)
    fc = runner.flight
    assert fc.set_mission([home_item(fc.home), waypoint(fc.home, 8000.0, 0.0, fc.height_above_home())]).ok
    assert fc.set_mode(10).ok
    runner.run_for(10.0)
    yield runner
    runner.close()


def _plane_recovered(runner, height):
    """Back in level flight on the leg in AUTO at its height (TECS and L1 took over again)."""
    fc = runner.flight
    worst_roll = 0.0
    end = runner.time + 40.0
    while runner.time < end:
        runner.step(10)
        worst_roll = max(worst_roll, abs(math.degrees(fc.nav.roll)))
        if abs(fc.height_above_home() - height) < 3.0 and abs(fc.pilot.crosstrack_error()) < 3.0 \
                and abs(math.degrees(fc.nav.roll)) < 3.0:
            break
    else:
        raise AssertionError(f"not back on the leg: height {fc.height_above_home() - height:+.1f} m, cross-track "
                             f"{fc.pilot.crosstrack_error():.1f} m, roll {math.degrees(fc.nav.roll):.1f} deg")
    settled = runner.time
    runner.run_for(5.0)  # and stays there
    assert abs(fc.height_above_home() - height) < 2.0 and abs(math.degrees(fc.nav.roll)) < 3.0
    assert fc.mode.mode_number == 10 and fc.armed and not fc.landed and not fc.sysid.active
    assert worst_roll <= fc.params.get("ROLL_LIMIT_DEG") + 1.0  # the recovery banks within the limit
    assert fc.pilot.attitude.angle_offset == (0.0, 0.0) and fc.pilot.attitude.rate_offset == (0.0, 0.0, 0.0)
    return fc.height_above_home() - height, settled


PLANE_ABORTS = [  # name, SID_* values, the angle_offset entry injected, words of the abort reason
    ("roll limit", dict(axis=24, type=0, magnitude=30.0, f_start_hz=0.2, f_stop_hz=1.0, t_rec=20.0, t_fade_in=1.0,
                        t_fade_out=1.0, abort_ang=12.0, abort_alt=30.0), 0, ("roll", "beyond 12 deg")),
    ("height limit", dict(axis=25, type=1, magnitude=10.0, f_start_hz=0.1, f_stop_hz=0.5, t_rec=30.0,
                          t_fade_in=1.0, t_fade_out=1.0, abort_ang=0.0, abort_alt=3.0), 1,
     ("height change", "beyond SID_ABORT_ALT 3 m")),
]


@pytest.mark.parametrize("name, values, entry, words", PLANE_ABORTS, ids=[a[0] for a in PLANE_ABORTS])
def test_plane_limit_aborts_fade_and_recover(cruise, name, values, entry, words):
    """SID_ABORT_ANG and SID_ABORT_ALT: the input fades out, AUTO flies on and levels off."""
    fc = cruise.flight
    _set_sid(cruise, **values)
    height, t0 = fc.height_above_home(), cruise.time
    assert fc.aux_function(184, 2).ok
    fade = _abort_and_fade(cruise, lambda: math.degrees(fc.pilot.attitude.angle_offset[entry]), values["t_rec"])
    assert all(w in fc.sysid.result for w in words), fc.sysid.result
    assert any(f"SystemID aborted: {words[0]}" in text for _, _, text in fc.messages)
    step = _check_fade(fade, values)
    dh, settled = _plane_recovered(cruise, height)
    print(f"\nplane {name}: {fc.sysid.result} after {fade[0][1]:.2f} s; faded over {fade[-1][0]:.2f} s "
          f"(largest change per step {step:.3f} of the magnitude); level on the leg at its height "
          f"{settled - t0:.1f} s after the start, then {dh:+.1f} m from it")


def test_plane_attitude_inputs_refused_in_manual(cruise):
    fc = cruise.flight
    _set_sid(cruise, **dict(PLANE_ELEVATOR, axis=27, magnitude=10.0))
    assert fc.set_mode(0).ok
    result = fc.aux_function(184, 2)
    assert result.outcome == Outcome.DENIED and "SID_AXIS 27" in result.reason and "MANUAL" in result.reason
    assert not fc.sysid.active
    assert fc.set_mode(10).ok
