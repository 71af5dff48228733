"""Monte Carlo campaigns: the same statistics in-process, chunked, looped and on Dask.

Small campaigns on a short horizon (the gust inside it) keep this quick; the 1000-run,
300 s campaigns are `bench/montecarlo.py`'s.
"""

import dataclasses

import numpy as np
import pytest

from gcs.verify.design import paper_controllers
from gcs.verify.errors import VerifyError
from gcs.verify.montecarlo import Campaign, chunks, run_dask, run_inprocess, run_loop, statistics
from gcs.verify.scenario import load_scenario

RUNS = 6


@pytest.fixture(scope="module")
def campaign():
    s = load_scenario("paper_staircase")
    s = dataclasses.replace(s, duration=8.0,
                            monte_carlo=dataclasses.replace(s.monte_carlo, gust_start=(2.0, 5.0)))
    (robust, *_), _ = paper_controllers()
    return Campaign(s, robust, RUNS, seed=11)


@pytest.fixture(scope="module")
def reference(campaign):
    return run_inprocess(campaign)


def _same(a, b):
    assert a.figures.keys() == b.figures.keys()
    for k in a.figures:
        assert np.array_equal(a.figures[k], b.figures[k], equal_nan=True), k
    assert a.statistics() == b.statistics()


@pytest.mark.timeout(120)
def test_chunked_and_looped_campaigns_give_the_same_figures(campaign, reference):
    assert reference.runs == RUNS and reference.chunks == 1
    _same(reference, run_inprocess(campaign, chunk=4))
    _same(reference, run_loop(campaign))
    other = run_inprocess(dataclasses.replace(campaign, seed=12))
    assert not np.array_equal(other.figures["rms_error"], reference.figures["rms_error"])


@pytest.mark.timeout(240)
def test_dask_local_cluster_with_two_workers_gives_the_same_statistics(campaign, reference):
    res = run_dask(campaign, workers=2, chunk=2)
    assert res.mode == "dask" and res.chunks == 3 and res.extra["workers"] == 2
    _same(reference, res)


@pytest.mark.timeout(60)
def test_an_unreachable_scheduler_is_one_clear_error(campaign):
    with pytest.raises(VerifyError, match="cannot reach the Dask scheduler tcp://127.0.0.1:9"):
        run_dask(campaign, scheduler="tcp://127.0.0.1:9", connect_timeout=2.0)


@pytest.mark.timeout(30)
def test_statistics_and_chunks():
    figs = {"x": np.array([1.0, 2.0, 3.0, np.inf]), "y": np.array([np.nan, np.nan])}
    st = statistics(figs)
    assert st["x"]["finite"] == 3 and st["x"]["nonfinite"] == 1 and st["x"]["p50"] == 2.0
    assert st["y"] == {"finite": 0, "nonfinite": 2}
    assert [list(c) for c in chunks(5, 2)] == [[0, 1], [2, 3], [4]]
    with pytest.raises(VerifyError):
        chunks(5, 0)
    with pytest.raises(VerifyError):
        Campaign(None, None, 0)
