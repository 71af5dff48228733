"""The batched simulator: the same aircraft as the emulator, and results independent of batching.

* Cross-check: the robust design exported as a ``.param`` set, committed into the
  in-process emulator's ``SSC_*`` slot (the path a PARAM_SET takes) and flown through a
  staircase with the 1 − cosine gust, against the batched simulator flying the same
  controller on the same reference: the error figures agree — so the batch is not a
  different aircraft. The emulator runs its own flight code (TECS autothrottle, attitude
  loops, guard, 400 Hz physics) with the truth estimator and its pitot noise. The 2-DOF
  set (``SSC_FF``: the climb-rate feed-forward on the slot's shaped reference) is flown
  the same way against the batch's 2-DOF law.
* A run's figures are the same alone, in a batch, or in a different batch order.
"""

import math

import numpy as np
import pytest

from gcs.verify.batchsim import GustSpec, RunDraws, SimSetup, simulate
from gcs.verify.build import build_setup, draws
from gcs.verify.controllers import DefaultLoop
from gcs.verify.design import paper_controllers, read_design
from gcs.verify.loops import PlaneLoopParams
from gcs.verify.reference import staircase_reference
from gcs.verify.scenario import load_scenario

LEVELS, START, HOLD, GUST_AT = (120.0,), 10.0, 30.0, 25.0
DURATION = START + HOLD * len(LEVELS)
GUST_LENGTH = 120.0 * 25.0 / 172.0


def _batch_figures(ctrl):
    ref = staircase_reference(DURATION, 0.01, 100.0, LEVELS, START, HOLD, PlaneLoopParams().tecs, extra=10.0)
    setup = SimSetup(duration=DURATION, reference=ref, gust=GustSpec(length=GUST_LENGTH, speed=25.0))
    from sim.fixedwing import FixedWingParams

    d = RunDraws([FixedWingParams()], np.array([GUST_AT]), np.array([10.0]), [np.random.SeedSequence(0)])
    return {k: float(v[0]) for k, v in simulate(setup, ctrl, d).figures.items()}


def _emulator_figures(params):
    from autopilot.runner import Runner, RunnerConfig
    from sim.wind import GustConfig, WindConfig, WindField
    from tests.system.altitude_design import commit_params

    runner = Runner(RunnerConfig(frame="plane", links=(), lockstep=True, airborne=True, seed=5,
                                 estimator="truth"))
    fc = runner.flight
    assert fc.arm(force=True).ok
    assert runner.run_until(lambda r: r.flight.set_mode(15).ok, 20.0)
    target = lambda h: fc.set_position_target(20000.0, 0.0, -h, None, None, None, None)  # noqa: E731
    assert target(100.0).ok
    runner.run_for(10.0)
    if params is not None:
        commit_params(runner, params)
    runner.run_for(10.0)
    assert (params is None) != fc.pilot.ssc_flying
    runner.wind = WindField(WindConfig(gusts=(GustConfig(start_time=GUST_AT, length=GUST_LENGTH, amplitude=10.0,
                                                         axis="w", shape="rise_fall", speed=25.0),)),
                            dt=runner.dt_physics, seed=0)
    errors, elevator = [], []
    steps = [(k * 0.01, 100.0 if k * 0.01 < START else LEVELS[min(int((k * 0.01 - START) // HOLD), len(LEVELS) - 1)])
             for k in range(int(round(DURATION / 0.01)))]
    for _, h_dem in steps:
        assert target(h_dem).ok
        runner.step(1)
        pilot = fc.pilot
        ref = pilot.height_ref.height if pilot.ssc_flying else pilot.last_tecs.height_demand
        errors.append(ref + runner.true_position_ned[2])
        elevator.append(abs(runner.vehicle.state[13]))
    e = np.array(errors)
    return dict(max_error=float(np.max(np.abs(e))), rms_error=float(np.sqrt(np.mean(e ** 2))),
                max_elevator=float(np.max(elevator)), messages=[m[2] for m in runner.messages])


@pytest.mark.timeout(300)
def test_batch_flies_the_emulators_aircraft(capsys):
    from gcs.synth.export import controller_params

    pd = read_design()
    from gcs.verify.design import CASCADE_FILE

    pc = read_design(packaged=CASCADE_FILE)
    (robust, robust2, cascade, *_), _ = paper_controllers()
    params = controller_params(pd.discrete(), -pd.kappa, pd.kappa)
    params2 = controller_params(pd.discrete(), -pd.kappa, pd.kappa, ff=pd.K_FF)
    params3 = controller_params(pc.discrete(), -pc.kappa, pc.kappa, ff=pc.K_FF, kv=pc.K_KV)
    assert "SSC_FF" not in params and params2["SSC_FF"] == robust2.ff > 0.0
    assert "SSC_KV" not in params2 and params3["SSC_KV"] == cascade.kv > 0.0
    results = {}
    for name, ctrl, p in (("default (TECS)", DefaultLoop(), None), ("robust via SSC_*", robust, params),
                          ("2-DOF via SSC_*", robust2, params2), ("cascade via SSC_*", cascade, params3)):
        results[name] = (_batch_figures(ctrl), _emulator_figures(p))
    with capsys.disabled():
        for name, (b, e) in results.items():
            print(f"\n{name:18s} batch: max {b['max_error']:.2f} m RMS {b['rms_error']:.3f} m max|de| "
                  f"{b['max_elevator']:.3f} | emulator: max {e['max_error']:.2f} m RMS {e['rms_error']:.3f} m "
                  f"max|de| {e['max_elevator']:.3f}")
    for name, (b, e) in results.items():
        assert not any("reverted" in m for m in e["messages"]), e["messages"]
        assert b["max_error"] == pytest.approx(e["max_error"], rel=0.15, abs=0.3), name
        assert b["rms_error"] == pytest.approx(e["rms_error"], rel=0.15, abs=0.05), name
        assert b["max_elevator"] == pytest.approx(e["max_elevator"], rel=0.15, abs=0.02), name
    # and the controllers differ by more than the batch/emulator difference
    (bt, et), (br, er), (b2, e2), _cascade = results.values()
    assert abs(bt["rms_error"] - br["rms_error"]) > abs(bt["rms_error"] - et["rms_error"])
    assert abs(br["rms_error"] - b2["rms_error"]) > max(abs(br["rms_error"] - er["rms_error"]),
                                                        abs(b2["rms_error"] - e2["rms_error"]))


@pytest.mark.timeout(120)
def test_a_run_is_the_same_alone_or_in_any_batch():
    s = load_scenario("paper_staircase")
    import dataclasses

    built = build_setup(s)
    # short: the gust inside, noise on, every run its own airframe and gust
    setup = dataclasses.replace(built.setup, duration=6.0)
    mc = dataclasses.replace(s.monte_carlo, gust_start=(1.0, 3.0))
    s = dataclasses.replace(s, monte_carlo=mc)
    (robust, robust2, cascade, _preview, _tuned, kalman), _ = paper_controllers()
    for ctrl in (robust, robust2, cascade, kalman, DefaultLoop()):
        together = simulate(setup, ctrl, draws(s, range(5))).figures
        apart = [simulate(setup, ctrl, draws(s, [i])).figures for i in (3, 0)]
        reordered = simulate(setup, ctrl, draws(s, [4, 2, 1])).figures
        for k in together:
            assert np.array_equal(together[k][[3, 0]], np.concatenate([a[k] for a in apart]), equal_nan=True), k
            assert np.array_equal(together[k][[4, 2, 1]], reordered[k], equal_nan=True), k
        assert len(set(together["rms_error"])) == 5          # the runs do differ
        assert np.all(np.isfinite(together["max_error"])) and not math.isnan(together["recovery_time"][0])
