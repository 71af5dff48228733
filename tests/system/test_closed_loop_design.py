"""End to end: sweep → identify → mixed H2/H∞ synthesis → upload → fly, against TECS.

The plane's altitude loop (in-process lockstep Runner, see `altitude_design`): a
closed-loop chirp on the altitude-loop input, the pitch-demand → height model and its
uncertainty from gcs.ident, the mixed H2/H∞ design with a pole region from gcs.synth,
exported through the verification gate to a ``.param`` file, read back with the
ground station's parameter-file reader and committed through the parameter store;
then a staircase of ±20 m GUIDED altitude steps every 30 s flown on the same seed by
the default TECS loop and by the synthesised controller. Acceptance: the synthesised
controller's maximum and RMS tracking errors (against the shaped reference both
loops track) are both below TECS's. The figures are printed whatever they are.

The design is the 2-DOF law: the mixed H2/H∞ feedback with the climb-rate feed-forward
``SSC_FF`` (``synthesise(..., feedforward=True)``: 1/velocity gain, the share κ leaves,
gated on the linear step and on the nonlinear plane), exported with ``SSC_FF`` in its
checksum. Against the raw staircase both loops carry the same shaping lag (the
reference itself trails the step by TECS's ``HDEM_TCONST`` and climb limit), which
dominates those figures; they are printed, not asserted. Before the feed-forward the
synthesised raw RMS was slightly worse than TECS's (5.97 vs 5.90 m): the feedback
alone lagged the shaped climb, which the feed-forward now supplies; with it (2026-12-14)
raw RMS 5.70 vs 5.90 m and raw max 20.12 vs 20.26 m, shaped max 2.29 vs 3.42 m and RMS
0.48 vs 1.08 m.
"""

import pytest

from gcs.files.param_file import read_param_file

from gcs.synth.export import export_controller

from .altitude_design import DESIGN, identify, staircase, sweep, synthesise

pytestmark = [pytest.mark.slow, pytest.mark.timeout(1800)]

SEED = 5


def test_synthesised_altitude_controller_beats_tecs_on_a_staircase(tmp_path, capsys):
    rows = sweep(seed=3)
    P0, W2hat, fr, fit = identify(rows)
    Kd, report, info = synthesise(P0, W2hat, DESIGN, feedforward=True)
    summary = report.summary()
    path = tmp_path / "altitude.param"
    # refuses (GateFailure) unless every check passed, the nonlinear 2-DOF check included
    export_controller(path, Kd, report, -DESIGN.kappa, DESIGN.kappa, ff=info["feedforward"])
    params = read_param_file(path)
    assert params["SSC_FF"] > 0 and report["nonlinear"].passed

    tecs = staircase(SEED)
    ssc = staircase(SEED, params)
    with capsys.disabled():
        print(f"\nplant P0 = {P0.num[0][0]} / {P0.den[0][0]}  (fit cost {fit.cost:.1f})")
        print(f"W2hat = {W2hat.num[0][0]} / {W2hat.den[0][0]}")
        print("design:", DESIGN)
        print("synthesis:", {k: round(v, 4) if isinstance(v, float) else v for k, v in info.items()})
        print(summary)
        for name, res in (("TECS", tecs), ("synthesised", ssc)):
            print(f"{name:>12}: max {res['max']:.2f} m, RMS {res['rms']:.3f} m (shaped reference); "
                  f"raw staircase max {res['raw_max']:.2f} m, RMS {res['raw_rms']:.3f} m")
        print("vehicle:", ssc["messages"])
        print(f"raw staircase: synthesised RMS {ssc['raw_rms']:.3f} m vs TECS {tecs['raw_rms']:.3f} m "
              f"({'better' if ssc['raw_rms'] < tecs['raw_rms'] else 'worse: the shaping lag is common to both'})")
    assert ssc["ssc_flying"], ssc["messages"]
    assert not any("reverted" in m for m in ssc["messages"])
    assert ssc["max"] < tecs["max"], (ssc, tecs)
    assert ssc["rms"] < tecs["rms"], (ssc, tecs)
