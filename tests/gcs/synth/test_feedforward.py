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


# ------------------------------------------------------------------ the cascade (SSC_KV)
def test_rate_loop_gain_follows_its_rule_and_the_weight_carries_over():
    from gcs.synth.cascade import inner_plant, inner_sensitivity, inner_weight, rate_loop_gain

    P0 = plant(EPS)
    W2hat = ct.tf([6.78, 13.1], [1.0, 40.9])          # the identified weight's shape
    rl = rate_loop_gain(P0, W2hat, integrator=EPS)
    # the attitude-loop pole binds: crossover at |p|, phase margin and ‖W2hat T_in‖ with room
    assert rl.binding == "bandwidth" and rl.bandwidth == pytest.approx(P, rel=1e-9)
    assert rl.crossover == pytest.approx(P, rel=1e-3) and rl.phase_margin >= 60 and rl.robust <= 0.5
    # |KV jω P0(jω)| = 1 at ω = p
    assert rl.kv * abs(complex(ct.evalfr(P0, 1j * P))) * P == pytest.approx(1.0, rel=1e-3)
    # a tighter robustness demand gives a smaller gain, the rule named
    tight = rate_loop_gain(P0, W2hat, integrator=EPS, robust_max=0.1)
    assert tight.kv < rl.kv and tight.binding == "robust stability"
    Pin, S = inner_plant(P0, rl.kv), inner_sensitivity(P0, rl.kv)
    w = np.geomspace(1e-3, 1e2, 50)
    np.testing.assert_allclose(np.abs([complex(ct.evalfr(Pin, 1j * x)) for x in w]),
                               np.abs([complex(ct.evalfr(P0 * S, 1j * x)) for x in w]), rtol=1e-9)
    # the velocity gain of P_in is g / (1 + KV g): the feed-forward on P_in is 1/g + KV
    slow = float(np.min(np.abs(ct.poles(Pin))))
    assert rate_feedforward(Pin, integrator=slow) == pytest.approx(1 / G + rl.kv, rel=2e-2)
    W = inner_weight(W2hat, P0, rl.kv)
    np.testing.assert_allclose([abs(complex(ct.evalfr(W, 1j * x))) for x in w],
                               [abs(complex(ct.evalfr(W2hat * S, 1j * x))) for x in w], rtol=1e-6)
    with pytest.raises(SynthesisError, match="strictly proper"):
        rate_loop_gain(ct.tf([1.0, 0.0], [1.0, 1.0]))
    with pytest.raises(SynthesisError, match="KV must be finite"):
        inner_plant(P0, -1.0)


def test_the_gate_judges_the_whole_cascade_law():
    from gcs.synth.cascade import inner_plant, rate_loop_gain

    P0 = plant(EPS)
    kv = rate_loop_gain(P0, integrator=EPS).kv
    K = ct.tf([0.02, 0.002], [1.0, 0.001])
    base = dict(dt=0.01, G_R=G_R, kappa=0.26, hbar=20.0, delta=10.0, W2hat=ct.tf([0.3], [1.0]))
    outer = verify_design(inner_plant(P0, kv), K, GateSpec(**base))
    whole = verify_design(P0, K, GateSpec(rate_feedback=kv, **base))
    # the same closed loop (stable, same poles), but the margins are at the plant input,
    # and the step's control includes the rate loop's reference term KV·ṙ at the plant input
    assert whole["stable"].value == pytest.approx(outer["stable"].value, rel=1e-6)
    assert whole["phase_margin"].value != pytest.approx(outer["phase_margin"].value, rel=1e-3)
    t = np.linspace(0, 60, 6001)
    u_in, _e = reference_step(inner_plant(P0, kv), K, G_R, 20.0, t)
    assert whole["peak_control"].value != pytest.approx(float(np.max(np.abs(u_in))), rel=1e-3)
    with pytest.raises(SynthesisError, match="rate_feedback needs G_R"):
        verify_design(P0, K, GateSpec(rate_feedback=kv, dt=0.01))
