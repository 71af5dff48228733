"""The seed paper's comparison: the table, the plots, and the acceptance on the full scenarios.

The quick test flies a shortened staircase (the mechanism: identical runs, table, plots);
the slow ones fly the shipped 300 s scenarios and hold the issue's claims that the
numbers support (the table and `bench/paper.py` report every claim, held or not).

The robust controller flies three ways: 1-DOF on the height error, 2-DOF with the
design's climb-rate feed-forward (``SSC_FF``), and the cascade — an inner climb-rate
loop (``SSC_KV``, the measured climb rate the preview controller also feeds back) with
the mixed H2/H∞ design redone on the inner-loop-closed plant. The feed-forward removes
most of the staircase's tracking lag, but under the disturbance the 1- and 2-DOF laws'
largest error is the gust's own (≈ 4.2 m, set by the feedback's disturbance rejection,
which a reference feed-forward cannot change), above the preview's (3.76 m); the
cascade's rate loop rejects the gust earlier and its largest error is below the
preview's. The issue's claims are asserted for the cascade; the other laws' figures are
`bench.paper`'s.
"""

import dataclasses

import numpy as np
import pytest

from gcs.verify.build import build_setup, draws
from gcs.verify.controllers import DefaultLoop
from gcs.verify.design import paper_controllers
from gcs.verify.montecarlo import Campaign, run_inprocess
from gcs.verify.paper import acceptance, compare, format_table
from gcs.verify.plots import comparison_figures
from gcs.verify.scenario import load_scenario


@pytest.fixture(scope="module")
def designs():
    (robust, robust2, cascade, preview, tuned, kalman), design = paper_controllers()
    return dict(robust=robust, robust2=robust2, cascade=cascade, preview=preview, tuned=tuned, kalman=kalman,
                design=design)


@pytest.mark.timeout(300)
def test_short_comparison_table_and_plots(designs, tmp_path):
    s = load_scenario("paper_staircase")
    ref = dataclasses.replace(s.reference, levels=(115.0, 100.0), start=3.0, hold=10.0)
    s = dataclasses.replace(s, duration=22.0, reference=ref, gust=dataclasses.replace(s.gust, start_time=15.0),
                            metrics=dataclasses.replace(s.metrics, recovery_window=5.0))
    cmp = compare(s, (DefaultLoop(), designs["robust"], designs["preview"]))
    assert len(cmp.rows) == 6
    table = format_table(cmp)
    assert table.count("\n") == 7 and "gust+noise" in table and "robust (mixed H2/Hinf)" in table
    calm, dist = cmp.row("statespace", False), cmp.row("statespace", True)
    assert np.isnan(calm.figures["recovery_time"]) and np.isfinite(dist.figures["recovery_time"])
    # identical runs: every controller saw the same reference
    for r in cmp.rows:
        assert np.array_equal(r.trace["reference"], cmp.rows[0].trace["reference"])
    claims = acceptance(cmp)
    assert [c for c, _, _ in claims][0].startswith("robust max |e| < 10 m")
    assert not any("2-DOF" in c for c, _, _ in claims)       # only the laws flown are claimed
    paths = comparison_figures(cmp, tmp_path)
    assert {p.name for p in paths} == {f"{k}_{c}.png" for k in ("tracking", "error", "effort")
                                       for c in ("calm", "disturbed")}
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_paper_staircase_acceptance(designs, capsys):
    """The issue's claims for the robust (cascade) law against preview on identical runs.

    Only the two laws the claims compare are flown (four 300 s flights); the 1- and 2-DOF
    laws' rows, and the default loop's, are `bench.paper`'s (its table says which claims
    each holds).
    """
    s = load_scenario("paper_staircase")
    one, two, casc = designs["robust"], designs["robust2"], designs["cascade"]
    assert one.ff == 0.0 and two.ff > 0.0 and np.array_equal(one.A, two.A)   # the same feedback
    assert one.kv == two.kv == 0.0 and casc.kv > 0.0 and casc.ff > 0.0
    cmp = compare(s, (casc, designs["preview"]))
    claims = acceptance(cmp)
    with capsys.disabled():
        print("\n" + format_table(cmp))
        for claim, holds, numbers in claims:
            print(f"  [{'yes' if holds else 'NO '}] {claim}: {numbers}")
    assert claims and all(casc.name in c for c, _, _ in claims)
    assert all(h for _, h, _ in claims), [c for c, h, _ in claims if not h]
    prev, prev_calm = cmp.row("preview", True).figures, cmp.row("preview", False).figures
    # the claims, as written: with gust and noise max |e| < 10 m (the paper: < 20 m),
    # |de| <= 0.6 rad throughout, below the preview's on the same run; calm, the preview
    # better than or close to it (close: within 1 m of max |e|)
    rob, calm = cmp.row(casc.name, True), cmp.row(casc.name, False).figures
    fig = rob.figures
    assert fig["max_error"] < 10.0 and fig["max_error"] < prev["max_error"]
    assert fig["max_elevator"] <= 0.6 and fig["saturated_time"] == 0.0
    assert np.abs(rob.trace["elevator"]).max() <= 0.6                 # the traced surface itself
    assert np.isfinite(fig["recovery_time"])
    assert prev_calm["max_error"] <= calm["max_error"] + 1.0
    # identical runs: both laws saw the same reference
    for r in cmp.rows:
        assert np.array_equal(r.trace["reference"], cmp.rows[0].trace["reference"])


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_terrain_route_clearance_nominal_and_monte_carlo(designs, capsys):
    s = load_scenario("terrain_route")
    floor = s.reference.route["clearance_m"]
    cmp = compare(s, (designs["robust"],), conditions=(True,))
    nominal = cmp.rows[0].figures
    res = run_inprocess(Campaign(s, designs["robust"], 8))
    clear = res.figures["min_clearance"]
    with capsys.disabled():
        print(f"\nnominal robust run: min clearance {nominal['min_clearance']:.1f} m (floor {floor:g} m), "
              f"max |e| {nominal['max_error']:.2f} m; 8-run Monte Carlo min clearance "
              f"{clear.min():.1f}..{clear.max():.1f} m, max |e| up to {res.figures['max_error'].max():.2f} m")
    assert nominal["min_clearance"] >= floor
    assert np.mean(clear >= floor) >= 0.99
    assert build_setup(s).min_clearance == floor and len(draws(s, range(8)).params) == 8
