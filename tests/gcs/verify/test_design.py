"""The cached design file, and redoing the design from the identification flight."""

import json

import numpy as np
import pytest

from gcs.verify.design import (PAPER_DESIGN, design_paper, identify, read_design, sweep_batch,
                               write_design)
from gcs.verify.errors import VerifyError


def _freq(sys, w):
    return np.array([complex(sys(np.exp(1j * x * sys.dt))) if sys.dt else complex(sys(1j * x)) for x in w])


@pytest.mark.timeout(60)
def test_design_file_round_trip_and_strict_reading(tmp_path):
    pd = read_design()
    assert pd.design["w3_corner"] == PAPER_DESIGN.w3_corner and "PASS" in pd.gate and "FAIL" not in pd.gate
    assert pd.K_FF == pytest.approx(pd.info["feedforward_share"] * pd.info["feedforward_inverse"])
    assert 0 < pd.info["feedforward_share"] <= 1
    path = tmp_path / "d.json"
    write_design(path, pd)
    assert read_design(path) == pd
    doc = json.loads(path.read_text())
    doc["extra"] = 1
    path.write_text(json.dumps(doc))
    with pytest.raises(VerifyError, match="'extra'.*unknown field"):
        read_design(path)
    doc.pop("extra")
    ff = doc.pop("K_FF")         # a design file from before the 2-DOF law: refused, named
    path.write_text(json.dumps(doc))
    with pytest.raises(VerifyError, match="'K_FF'.*missing"):
        read_design(path)
    doc["K_FF"] = ff
    doc["format"] = "other"
    path.write_text(json.dumps(doc))
    with pytest.raises(VerifyError, match="not a skyloop-altitude-design file"):
        read_design(path)
    with pytest.raises(VerifyError, match="cannot read"):
        read_design(tmp_path / "none.json")


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_redoing_the_design_reproduces_the_cached_one_and_the_emulators_plant(capsys):
    from tests.system.altitude_design import sweep

    cached = read_design()
    fresh = design_paper()
    w = np.geomspace(0.05, 20.0, 40)
    p_c, p_f = _freq(cached.plant(), w), _freq(fresh.plant(), w)
    assert np.max(np.abs(p_f / p_c - 1)) < 0.02
    k_c, k_f = _freq(cached.discrete(), w), _freq(fresh.discrete(), w)
    assert np.max(np.abs(k_f / k_c - 1)) < 0.05, np.max(np.abs(k_f / k_c - 1))
    # and the 2-DOF law's climb-rate feed-forward, gated on the linear step and the nonlinear plane
    assert fresh.K_FF == pytest.approx(cached.K_FF, rel=0.02) and fresh.K_FF > 0
    assert "PASS ff_peak_control" in fresh.gate and "PASS nonlinear" in fresh.gate
    # the same closed-loop chirp flown by the emulator identifies the same plant
    P_emu = identify(sweep(seed=3))[0]
    P_batch = identify(sweep_batch())[0]
    rel = np.abs(_freq(P_emu, w) / _freq(P_batch, w) - 1)
    band = (w >= 0.2) & (w <= 4.5)
    with capsys.disabled():
        print(f"\nbatch vs emulator plant over 0.2-4.5 rad/s: max relative difference {rel[band].max():.3f}")
    assert rel[band].max() < 0.1
