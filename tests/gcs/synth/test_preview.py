import numpy as np
import control as ct
import pytest

from gcs.synth import SynthesisError, discretize_plant, preview_gains, preview_gains_dare


def test_preview_gains_match_brute_force_dare(paper):
    Pd = discretize_plant(paper["P0"], 0.01)
    g = preview_gains(Pd, 600, 50.0, 10.0)
    K1, K2 = preview_gains_dare(Pd, 600, 50.0, 10.0)
    assert np.max(np.abs(g.K1 - K1)) <= 1e-9 * np.max(np.abs(K1))
    assert np.max(np.abs(g.K2 - K2)) <= 1e-9 * np.max(np.abs(K2))
    assert np.all(np.abs(g.closed_loop_poles) < 1)
    assert g.K2[0, 0] == 0.0          # u(k) cannot change e(k) of a strictly proper plant


def test_horizon_truncation(paper):
    Pd = discretize_plant(paper["P0"], 0.01)
    full = preview_gains(Pd, 600, 50.0, 10.0)
    cut = preview_gains(Pd, 600, 50.0, 10.0, tol=1e-2)
    peak = np.abs(full.K2).max()
    assert cut.horizon < 600
    assert np.all(np.abs(full.K2[0, cut.horizon:]) < 1e-2 * peak)
    np.testing.assert_array_equal(cut.K2, full.K2[:, :cut.horizon])


def test_preview_bad_input(paper):
    with pytest.raises(SynthesisError, match="discrete"):
        preview_gains(paper["P0"], 10, 1.0, 1.0)
    Pd = discretize_plant(paper["P0"], 0.01)
    with pytest.raises(SynthesisError, match="positive definite"):
        preview_gains(Pd, 10, 1.0, 0.0)
    with pytest.raises(SynthesisError, match="Np"):
        preview_gains(Pd, 0, 1.0, 1.0)
