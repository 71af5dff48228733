"""The 2-DOF reference-rate feed-forward: its gain from a model, its step, and the gate with it.

Plant: the plane's height from pitch demand as identified (``gcs/verify/data``): an
integrator (or the synthesis's −ε stand-in) behind the attitude loop's first-order lag,
``g·p / ((s + ε)(s + p))``; the velocity gain is ``g``, the feed-forward ``1/g``.
"""

import math

import numpy as np
import control as ct
import pytest

from gcs.synth import (GateSpec, SynthesisError, effort_limited_share, rate_feedforward,
                       reference_step, velocity_gain, verify_design)

pytestmark = pytest.mark.timeout(60)

G, P, EPS = 32.4, 0.9, 0.05
s = ct.tf("s")
G_R = 1 / ((3 * s + 1) * (0.5 * s + 1))


def plant(integrator=0.0, gain=G):
    return ct.tf([gain * P], np.polymul([1.0, integrator], [1.0, P]))


def test_velocity_gain_of_an_integrating_plant_and_of_its_stand_in():
    assert velocity_gain(plant()) == pytest.approx(G, rel=1e-12)
    assert velocity_gain(plant(EPS), integrator=EPS) == pytest.approx(G, rel=1e-12)
    assert rate_feedforward(ct.ss(plant(EPS)), integrator=EPS) == pytest.approx(1 / G, rel=1e-9)
    # a steady climb at the gain's inverse: the integrating plant fed 1/g climbs at 1 per second
    t = np.linspace(0, 60, 6001)
    y = np.asarray(ct.step_response(plant() * rate_feedforward(plant()), t).outputs).ravel()
    assert np.gradient(y, t)[-1] == pytest.approx(1.0, rel=1e-3)


@pytest.mark.parametrize("model, kwargs, words", [
    (ct.tf([G * P], [1.0, P]), {}, "no integrator"),
    (plant(EPS), {}, "no integrator (no pole at the origin)"),
    (plant(), dict(integrator=EPS), "no pole at s = -0.05"),
    (ct.tf([1.0], [1.0, 0.0, 0.0]), {}, "more than one integrator"),
    (ct.tf([1.0], [1.0, -0.5, 0.0]), {}, "unstable apart from the integrator"),
    (ct.tf([1.0, 0.0], [1.0, 1.0, 0.0]), {}, "a zero at the origin"),
    (plant(gain=-G), {}, "wrong sign"),
    (ct.c2d(ct.ss(plant(EPS)), 0.01), dict(integrator=EPS), "continuous"),
    (plant(), dict(integrator=math.nan), "finite"),
])
def test_models_without_a_usable_velocity_gain_are_refused(model, kwargs, words):
    with pytest.raises(SynthesisError) as info:
        rate_feedforward(model, **kwargs)
    assert words in str(info.value) and "\n" not in str(info.value)


def test_negative_gain_allowed_when_asked():
    assert velocity_gain(plant(gain=-G), positive=False) == pytest.approx(-G)


def _controller():
    # a PI-lead altitude loop for the plant (stand-in integral: slow pole), crossover ~1 rad/s
    return 0.03 * (s + 0.1) / (s + 0.002) * (s + 0.5) / (0.1 * s + 1)


def test_step_with_the_feed_forward_and_its_effort_limited_share():
    P0, K = plant(EPS), _controller()
    t = np.linspace(0, 40, 8001)
    u1, e1 = reference_step(P0, K, G_R, 20.0, t)
    F = rate_feedforward(P0, integrator=EPS)
    u2, e2 = reference_step(P0, K, G_R, 20.0, t, F)
    # the feed-forward takes the error the feedback needed to climb: a far smaller error
    assert np.max(np.abs(e2)) < 0.5 * np.max(np.abs(e1))
    assert np.max(np.abs(u2)) > np.max(np.abs(u1))
    # the share keeping the step within kappa, between the feedback's own peak and the full law's
    kappa = 0.5 * (np.max(np.abs(u1)) + np.max(np.abs(u2)))
    share = effort_limited_share(P0, K, F, G_R, 20.0, kappa, t)
    assert 0.0 < share < 1.0
    peak = np.max(np.abs(reference_step(P0, K, G_R, 20.0, t, share * F)[0]))
    assert kappa * 0.99 < peak <= kappa
    assert effort_limited_share(P0, K, F, G_R, 20.0, 10 * kappa, t) == 1.0
    assert effort_limited_share(P0, K, F, G_R, 20.0, 0.5 * np.max(np.abs(u1)), t) == 0.0
    with pytest.raises(SynthesisError, match="strictly proper"):
        reference_step(P0, K, (s + 1) / (s + 2), 20.0, t, F)
    with pytest.raises(SynthesisError, match="needs the reference dynamics"):
        reference_step(P0, K, None, 20.0, t, F)


def test_gate_checks_the_2dof_law_and_gives_the_nonlinear_hook_the_gain():
    P0, K = plant(EPS), _controller()
    F = rate_feedforward(P0, integrator=EPS)
    seen = []

    def hook(Kc, Kd, ff):
        seen.append(ff)
        return (1.0, 2.0, True)

    spec = GateSpec(dt=0.01, G_R=G_R, kappa=0.3, hbar=20.0, delta=10.0, feedforward=F,
                    nonlinear_check=hook, step_time=40.0)
    rep = verify_design(P0, K, spec)
    t = np.linspace(0, 40.0, 20001)
    u2 = reference_step(P0, K, G_R, 20.0, t, F)[0]
    assert rep["ff_peak_control"].value == pytest.approx(np.max(np.abs(u2)))
    assert rep["ff_peak_control"].passed == (np.max(np.abs(u2)) <= 0.3)
    assert rep["peak_control"].value < rep["ff_peak_control"].value
    assert rep["ff_peak_error"].value < rep["peak_error"].value
    assert seen == [F] and rep["nonlinear"].passed
    # the full inverse needs more than a kappa the feedback alone meets: the gate refuses it
    tight = GateSpec(dt=0.01, G_R=G_R, kappa=0.5 * (rep["peak_control"].value + rep["ff_peak_control"].value),
                     hbar=20.0, feedforward=F, step_time=40.0)
    rep = verify_design(P0, K, tight)
    assert rep["peak_control"].passed and not rep["ff_peak_control"].passed and not rep.passed
    with pytest.raises(SynthesisError, match="needs G_R"):
        verify_design(P0, K, GateSpec(kappa=0.3, hbar=20.0, feedforward=F))
