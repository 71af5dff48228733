"""Controllers that do not fit the airframe, the loop or the run are refused before anything runs."""

import dataclasses
import math

import numpy as np
import pytest

from gcs.verify.batchsim import simulate
from gcs.verify.build import build_setup, draws
from gcs.verify.controllers import check_controller
from gcs.verify.design import CASCADE_FILE, height_rate_model, integrator_model, paper_controllers, read_design
from gcs.verify.errors import ControllerMismatch, VerifyError
from gcs.verify.scenario import load_scenario

pytestmark = pytest.mark.timeout(60)

LIMITS = (-math.radians(15), math.radians(15))


@pytest.fixture(scope="module")
def controllers():
    ctrls, design = paper_controllers()
    return ctrls


def _check(ctrl, **kw):
    args = dict(airframe="plane", control_dt=0.01, airspeed=25.0, pitch_limits=LIMITS)
    args.update(kw)
    check_controller(ctrl, **args)


def test_the_cached_designs_fit(controllers):
    for c in controllers:
        _check(c)
    robust, robust2 = controllers[:2]
    assert robust.order <= 9 and np.all(np.abs(np.linalg.eigvals(robust.A)) < 1)
    # the 2-DOF law: the same feedback plus the design's climb-rate feed-forward
    assert robust.ff == 0.0 and robust2.ff == pytest.approx(read_design().K_FF, rel=1e-6)
    assert np.array_equal(robust.A, robust2.A) and robust2.D == robust.D
    # the cascade: its own design on the inner-loop-closed plant, with SSC_KV and SSC_FF
    cascade = controllers[2]
    assert cascade.kv > 0 and cascade.kv == pytest.approx(read_design(packaged=CASCADE_FILE).K_KV, rel=1e-6)
    assert cascade.ff > 0 and cascade.order <= 9


@pytest.mark.parametrize("change, words", [
    (dict(airframe="heli"), "airframe 'heli'"),
    (dict(loop="roll"), "'roll' loop"),
    (dict(airspeed=60.0), "designed at 60 m/s"),
    (dict(dt=0.015), "not a multiple"),
    (dict(umin=-0.5), "exceed the pitch limits"),
    (dict(umin=0.1, umax=-0.1), "umin"),
])
def test_robust_mismatches(controllers, change, words):
    bad = dataclasses.replace(controllers[0], **change)
    with pytest.raises(ControllerMismatch) as info:
        _check(bad)
    assert words in str(info.value) and "\n" not in str(info.value)


def test_robust_dimension_stability_and_plant_mismatches(controllers):
    c = controllers[0]
    n = c.order
    for bad, words in [
        (dataclasses.replace(c, B=np.ones(n + 1)), f"B has {n + 1} entries"),
        (dataclasses.replace(c, A=np.ones((n, n + 1))), "A must be square"),
        (dataclasses.replace(c, A=np.eye(10), B=np.ones(10), C=np.ones(10)), "above the slot's 9"),
        (dataclasses.replace(c, A=1.01 * np.eye(n)), "unstable controller"),
        (dataclasses.replace(c, A=np.full((n, n), np.nan)), "finite"),
        (dataclasses.replace(controllers[1], ff=math.inf), "feed-forward gain inf must be finite"),
        (dataclasses.replace(controllers[2], kv=-0.1), "climb-rate gain -0.1 must be finite and >= 0"),
        # an inner gain far beyond the rule: the 100 Hz climb-rate loop itself is unstable
        (dataclasses.replace(controllers[2], kv=50.0), "does not stabilise"),
        # the sign flipped: the controller no longer stabilises the plant it was designed for
        (dataclasses.replace(c, C=-np.asarray(c.C), D=-c.D), "does not stabilise the plant"),
    ]:
        with pytest.raises(ControllerMismatch, match=words):
            _check(bad)


def test_preview_mismatches(controllers):
    p = controllers[3]
    with pytest.raises(ControllerMismatch, match="must equal the 0.01 s control period"):
        _check(dataclasses.replace(p, dt=0.02))
    with pytest.raises(ControllerMismatch, match="K1 must be"):
        _check(dataclasses.replace(p, K1=np.ones((1, 3))))
    with pytest.raises(ControllerMismatch, match="K2 has"):
        _check(dataclasses.replace(p, K2=np.ones(5)))
    k = controllers[5]
    with pytest.raises(ControllerMismatch, match="observer gain"):
        _check(dataclasses.replace(k, L=np.ones(2)))


def test_simulate_refuses_before_flying(controllers):
    s = load_scenario("paper_staircase")
    built = build_setup(s)
    with pytest.raises(ControllerMismatch):
        simulate(built.setup, dataclasses.replace(controllers[0], airframe="heli"), draws(s, [0]))
    with pytest.raises(VerifyError, match="one seed per run"):
        d = draws(s, [0, 1])
        simulate(built.setup, controllers[0], dataclasses.replace(d, noise_seeds=d.noise_seeds[:1]))


def test_measured_state_model_is_height_and_climb_rate():
    P0 = read_design().plant()
    m = height_rate_model(integrator_model(P0))
    # x = (h, ḣ): ḣ integrates into h, and the output is h
    assert np.allclose(m.A[0], [0.0, 1.0]) and np.allclose(m.C, [[1.0, 0.0]])
    assert abs(m.A[1, 0]) < 1e-12            # the integrator restored: height itself is not fed back
