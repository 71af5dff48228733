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
"""

import pytest

from gcs.files.param_file import read_param_file

from .altitude_design import DESIGN, controller_file, identify, staircase, sweep, synthesise

pytestmark = [pytest.mark.slow, pytest.mark.timeout(1800)]

SEED = 5


def test_synthesised_altitude_controller_beats_tecs_on_a_staircase(tmp_path, capsys):
    rows = sweep(seed=3)
    P0, W2hat, fr, fit = identify(rows)
    Kd, report, info = synthesise(P0, W2hat, DESIGN)
    summary = report.summary()
    path = tmp_path / "altitude.param"
    controller_file(path, Kd, report)      # refuses (GateFailure) unless every check passed
    params = read_param_file(path)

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
    assert ssc["ssc_flying"], ssc["messages"]
    assert not any("reverted" in m for m in ssc["messages"])
    assert ssc["max"] < tecs["max"], (ssc, tecs)
    assert ssc["rms"] < tecs["rms"], (ssc, tecs)
