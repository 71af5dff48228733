import numpy as np
import control as ct
import pytest

from gcs.synth import (SynthesisError, check_sampling, helicopter_cascade, pid_at_crossover,
                       plane_pitch_altitude_cascade, reduce_controller)


def test_pid_hits_crossover_and_phase_margin():
    s = ct.tf("s")
    G = 20 / (s * (s / 30 + 1))              # a rate-like plant with an actuator lag
    g = pid_at_crossover(G, 5.0, 60.0, "PID", filter_ratio=1e4)
    assert g.stable
    assert g.crossover_actual == pytest.approx(5.0, rel=2e-2)
    assert g.phase_margin == pytest.approx(60.0, abs=1.0)


def test_pid_infeasible_phase_is_diagnosed():
    s = ct.tf("s")
    with pytest.raises(SynthesisError, match="cannot"):
        pid_at_crossover(1 / (s / 2 + 1) ** 4, 10.0, 60.0, "PID")


def test_helicopter_and_plane_cascades_have_margins():
    s = ct.tf("s")
    heli_rate = 30 / (s + 3) / (s / 40 + 1)            # identified-style roll-rate model
    h = helicopter_cascade(heli_rate, 8.0)
    for name in ("rate", "angle", "velocity", "position"):
        g = h.gains[name]
        assert g.stable and g.phase_margin > 30 and g.gain_margin > 2, (name, g)
    plane_pitch = 12 * (s + 1.5) / (s ** 2 + 4 * s + 12) / s * 0 + 10 / (s ** 2 + 4 * s + 12) * (s + 1.5)
    p = plane_pitch_altitude_cascade(plane_pitch, 25.0, 2.0)
    assert p.gains["pitch"].stable and p.gains["altitude"].stable
    assert p.gains["altitude"].phase_margin > 30


def test_reduction_keeps_dc_and_unstable_part():
    s = ct.tf("s")
    K = ct.ss((s + 1) / (s * (s / 100 + 1) * (s / 200 + 1)) * 2)
    r = reduce_controller(K, order=2)
    assert r.order == 2
    assert np.sum(ct.poles(r.controller).real >= -1e-9) == 1     # integrator kept
    with pytest.raises(SynthesisError, match="unstable"):
        reduce_controller(K, order=0)
    chk = check_sampling(K, 0.01)
    assert chk.max_pole_dt == pytest.approx(2.0, rel=1e-6) and not chk.passed
