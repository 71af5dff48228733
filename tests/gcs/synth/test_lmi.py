import numpy as np
import control as ct
import pytest

from gcs.synth import (Disc, HalfPlane, PoleRegion, Sector, SynthesisError, mixed_h2hinf,
                       mixed_plant, verify_design)
from gcs.synth._lti import loop_functions
from gcs.synth.lmi import closed_loop_matrices

from .conftest import reduced


def test_mixed_design_region_norms_and_h2_gain(paper, weights, hinf_design, mixed_design, region):
    m = mixed_design
    # verified independently of the solver: poles, H∞ by ab13dd, H2 by python-control
    A, Bi, Ci, Di, B2, C2, D2 = closed_loop_matrices(m.mplant, m.controller)
    poles = np.linalg.eigvals(A)
    assert np.all(region.contains(poles, tol=1e-6))
    assert ct.linfnorm(ct.ss(A, Bi, Ci, Di))[0] <= hinf_design.gamma * (1 + 1e-3)
    h2_mixed = ct.norm(ct.ss(A, B2, C2, D2), 2)
    assert h2_mixed == pytest.approx(m.h2_norm, rel=1e-6)
    assert m.h2_norm <= m.h2_bound
    # the pure H∞ design at the same γ bound: higher H2 norm, poles outside the disc
    A, Bi, Ci, Di, B2, C2, D2 = closed_loop_matrices(m.mplant, hinf_design.controller)
    h2_hinf = ct.norm(ct.ss(A, B2, C2, D2), 2)
    assert h2_mixed < h2_hinf
    assert not np.all(region.contains(np.linalg.eigvals(A)))
    # the real loop (plant + controller) too
    assert np.all(region.contains(ct.poles(loop_functions(paper["P0"], m.controller)["T"]), 1e-6))


def test_mixed_design_passes_the_gate(paper, mixed_design, region, gate_spec):
    rep = verify_design(paper["P0"], mixed_design.controller, gate_spec(region),
                        reduced=reduced(mixed_design.controller))
    assert rep.passed, rep.summary()


@pytest.fixture(scope="module")
def mp(paper, weights):
    return mixed_plant(paper["P0"], weights.W1, weights.W2, 0.01, rho=1.0, h2_noise=0.1)


def test_region_excluding_a_weight_pole_is_diagnosed(mp, hinf_design):
    # W1's boost pole at -0.0033 is a fixed mode: Re < -0.01 cannot be reached
    with pytest.raises(SynthesisError, match="weight W1 has poles"):
        mixed_h2hinf(mp, hinf_design.gamma, PoleRegion((HalfPlane(0.01),)))


def test_unreachable_damping_is_diagnosed(mp, hinf_design):
    region = PoleRegion((HalfPlane(0.002), Disc(100.0), Sector(np.arccos(0.3))))
    with pytest.raises(SynthesisError, match="cannot be met with the region"):
        mixed_h2hinf(mp, hinf_design.gamma, region)


def test_gamma_too_small_is_diagnosed(mp, hinf_design):
    with pytest.raises(SynthesisError, match="cannot be met"):
        mixed_h2hinf(mp, 0.5 * hinf_design.gamma_opt, PoleRegion((Disc(100.0),)))
