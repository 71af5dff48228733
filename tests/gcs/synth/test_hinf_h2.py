import numpy as np
import control as ct
import pytest

from gcs.synth import (SynthesisError, h2_tracking, hinf_mixsyn, tracking_plant, verify_design)
from gcs.synth._lti import freqresp_mag, h2_norm, loop_functions

from .conftest import reduced


def test_hinf_suboptimal_design(paper, weights, hinf_design):
    r = hinf_design
    assert r.gamma == pytest.approx(1.1 * r.gamma_opt)
    assert r.hinf_norm <= r.gamma
    # python-control's own iteration on the same generalised plant
    gp = tracking_plant(paper["P0"], weights.W1, weights.W2, 0.01, rho=1.0)
    Kc, _cl, gam_ct, _rc = ct.hinfsyn(gp.P, 1, 1)
    assert r.gamma_opt == pytest.approx(gam_ct, rel=2e-2)
    # no spurious fast pole (hinfsyn's optimal controller has one near 1e8)
    assert np.abs(ct.poles(r.controller)).max() < 1e4 < np.abs(ct.poles(Kc)).max()
    # norm cross-checked: ab13dd (linfnorm) against a dense frequency sweep
    w = np.logspace(-5, 5, 20001)
    resp = np.moveaxis(ct.frequency_response(r.closed_loop, w).complex, 2, 0)
    sweep = np.max(np.linalg.svd(resp, compute_uv=False))
    assert sweep == pytest.approx(r.hinf_norm, rel=1e-3)
    assert ct.linfnorm(r.closed_loop)[0] == pytest.approx(r.hinf_norm, rel=1e-6)


def test_hinf_design_passes_the_gate(paper, hinf_design, gate_spec):
    rep = verify_design(paper["P0"], hinf_design.controller, gate_spec(),
                        reduced=reduced(hinf_design.controller))
    assert rep.passed, rep.summary()
    assert rep["franchek_sum"].value < 1 and rep["robust_stability"].value < 1


def test_gamma_below_optimum_is_refused(paper, weights, hinf_design):
    with pytest.raises(SynthesisError, match="cannot be met"):
        hinf_mixsyn(paper["P0"], weights.W1, weights.W2, 0.01, rho=1.0,
                    gamma=0.9 * hinf_design.gamma_opt)


def test_mixsyn_sign_convention(paper, weights):
    # python-control's mixsyn acts as u = K e: feedback(P K, 1) is its stable loop
    # (mixsyn's argument order is S, KS, T weights)
    K, _cl, _info = ct.mixsyn(paper["P0"], weights.W1, ct.tf([1e-2], [1]), weights.W2)
    assert np.all(ct.poles(ct.feedback(paper["P0"] * K, 1)).real < 0)


def test_h2_design_and_d11_refusal(paper, weights):
    r = h2_tracking(paper["P0"], weights.W1, weights.W2, 0.01, rho=1.0, noise=0.1)
    assert np.isfinite(r.h2_norm)
    assert r.h2_norm == pytest.approx(ct.norm(r.closed_loop, 2), rel=1e-6)
    assert r.h2_norm == pytest.approx(h2_norm(r.closed_loop), rel=1e-9)
    # a biproper W1 puts a feedthrough r -> z1: h2syn would ignore it, we refuse
    with pytest.raises(SynthesisError, match="D11"):
        h2_tracking(paper["P0"], ct.tf([1, 1], [1, 2]), weights.W2, 0.01)


def test_wrong_shapes_are_diagnosed(paper, weights):
    mimo = ct.rss(2, 2, 2)
    with pytest.raises(SynthesisError, match="SISO"):
        hinf_mixsyn(mimo, weights.W1, weights.W2)
    with pytest.raises(SynthesisError, match="improper"):
        hinf_mixsyn(paper["P0"], ct.tf([1, 0, 0], [1, 1]), weights.W2)
    with pytest.raises(SynthesisError, match="unstable"):
        hinf_mixsyn(paper["P0"], ct.tf([1], [1, -1]), weights.W2)
