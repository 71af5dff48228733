"""The seed paper's comparison: the table, the plots, and the acceptance on the full scenarios.

The quick test flies a shortened staircase (the mechanism: identical runs, table, plots);
the slow ones fly the shipped 300 s scenarios and hold the issue's claims that the
numbers support (the table and `bench/paper.py` report every claim, held or not).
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
    (robust, preview, tuned, kalman), design = paper_controllers()
    return dict(robust=robust, preview=preview, tuned=tuned, kalman=kalman, design=design)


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
    paths = comparison_figures(cmp, tmp_path)
    assert {p.name for p in paths} == {f"{k}_{c}.png" for k in ("tracking", "error", "effort")
                                       for c in ("calm", "disturbed")}
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_paper_staircase_acceptance(designs, capsys):
    s = load_scenario("paper_staircase")
    cmp = compare(s, (DefaultLoop(), designs["robust"], designs["preview"]))
    with capsys.disabled():
        print("\n" + format_table(cmp))
        for claim, holds, numbers in acceptance(cmp):
            print(f"  [{'yes' if holds else 'NO '}] {claim}: {numbers}")
    rob = cmp.row("statespace", True).figures
    assert rob["max_error"] < 10.0                       # the paper: < 20 m
    assert rob["max_elevator"] <= 0.6 and rob["saturated_time"] == 0.0
    assert rob["max_error"] < cmp.row("default", True).figures["max_error"]
    assert np.isfinite(rob["recovery_time"])
    # without disturbance the preview controller tracks the staircase better (as the paper reports)
    calm_rob, calm_prev = cmp.row("statespace", False).figures, cmp.row("preview", False).figures
    assert calm_prev["max_error"] < calm_rob["max_error"] and calm_prev["rms_error"] < calm_rob["rms_error"]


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
