"""Seeded Monte Carlo campaigns: vectorised batches in-process, or chunks on a Dask cluster.

Run ``i`` of a campaign seeded ``s`` draws everything random from
``SeedSequence(s, spawn_key=(i,))`` (:func:`gcs.verify.build.draws`: airframe
parameters within the scenario's ranges, gust start and amplitude, the noise stream)
and the batched simulator's results do not depend on which runs share a batch, so the
same seeds give the same figures — bit for bit — whether the campaign runs as one
batch, as chunks in a loop, one run at a time, or as chunks spread over Dask workers
(``dask.distributed``: a :class:`~distributed.LocalCluster` by default, or any
scheduler address, ``tcp://host:8786``, to scale out). Each chunk is one task: a
vectorised batch on one worker.

:func:`perturbation_envelope` checks the parameter ranges against the identified
uncertainty: the closed-loop chirp flown by perturbed airframes, their pitch-demand →
height responses against the nominal model, relative to W2hat.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .batchsim import FIGURES, simulate
from .build import build_setup, draws
from .errors import VerifyError

__all__ = ["Campaign", "CampaignResult", "run_chunk", "run_inprocess", "run_dask", "run_loop",
           "statistics", "chunks", "perturbation_envelope", "PERCENTILES"]

PERCENTILES = (1, 5, 50, 95, 99)


@dataclass(frozen=True)
class Campaign:
    """``runs`` realisations of ``scenario`` flown by ``controller`` (seed: the scenario's by default)."""

    scenario: object
    controller: object
    runs: int
    seed: int | None = None
    disturbance: bool = True

    def __post_init__(self):
        if not isinstance(self.runs, (int, np.integer)) or self.runs < 1:
            raise VerifyError(f"runs must be a whole number >= 1, got {self.runs!r}")

    @property
    def root_seed(self) -> int:
        return self.scenario.monte_carlo.seed if self.seed is None else int(self.seed)


@dataclass
class CampaignResult:
    """Figures per run (in run order), how they were computed and how long it took."""

    figures: dict
    mode: str
    wall: float
    chunks: int
    extra: dict = field(default_factory=dict)

    @property
    def runs(self) -> int:
        return len(next(iter(self.figures.values())))

    def statistics(self, percentiles=PERCENTILES) -> dict:
        return statistics(self.figures, percentiles)


def chunks(runs: int, size: int) -> list[range]:
    """Run indices cut into consecutive chunks of at most ``size``."""
    if size < 1:
        raise VerifyError(f"chunk size must be >= 1, got {size}")
    return [range(a, min(a + size, runs)) for a in range(0, runs, size)]


def run_chunk(setup, scenario, controller, indices, seed, parallel=None) -> dict:
    """Fly runs ``indices`` as one batch; figures (arrays in the order of ``indices``)."""
    d = draws(scenario, list(indices), seed=seed, vary=True)
    return simulate(setup, controller, d, parallel=parallel).figures


def _merge(parts) -> dict:
    return {k: np.concatenate([p[k] for p in parts]) for k in FIGURES}


def run_inprocess(campaign: Campaign, chunk: int | None = None, parallel=None) -> CampaignResult:
    """The campaign in this process: one batch of every run (``chunk``: batches of that size)."""
    built = build_setup(campaign.scenario, campaign.disturbance)
    start = time.perf_counter()
    parts = [run_chunk(built.setup, campaign.scenario, campaign.controller, idx, campaign.root_seed, parallel)
             for idx in chunks(campaign.runs, chunk or campaign.runs)]
    wall = time.perf_counter() - start
    return CampaignResult(_merge(parts), "in-process", wall, len(parts))


def run_loop(campaign: Campaign, sample: int | None = None) -> CampaignResult:
    """A plain Python loop over runs, one vehicle at a time (``sample``: only the first runs).

    The baseline the vectorised batch is measured against; ``extra["per_run"]`` is the
    mean wall time of one run, to extrapolate a sample to the whole campaign.
    """
    built = build_setup(campaign.scenario, campaign.disturbance)
    n = campaign.runs if sample is None else min(sample, campaign.runs)
    start = time.perf_counter()
    parts = [run_chunk(built.setup, campaign.scenario, campaign.controller, [i], campaign.root_seed, False)
             for i in range(n)]
    wall = time.perf_counter() - start
    return CampaignResult(_merge(parts), "loop", wall, n, extra=dict(per_run=wall / n, sampled=n))


def _warm(setup, scenario, controller, seed):
    """Compile the kernels on a worker (one short run), so timing sees steady state."""
    import dataclasses

    short = dataclasses.replace(setup, duration=min(setup.duration, 0.5))
    run_chunk(short, scenario, controller, [0], seed, False)
    return True


def run_dask(campaign: Campaign, scheduler: str | None = None, workers: int = 2, chunk: int = 125,
             warm: bool = True, connect_timeout: float = 10.0) -> CampaignResult:
    """The campaign as Dask tasks (one per chunk); ``scheduler`` None starts a LocalCluster.

    The shared setup is scattered once to every worker; chunks are gathered in run order.
    ``warm``: compile the kernels on every worker first (not timed), as the in-process
    batch has compiled them by its second run.
    """
    from dask.distributed import Client, LocalCluster

    built = build_setup(campaign.scenario, campaign.disturbance)
    cluster = None
    try:
        if scheduler is None:
            import logging

            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR)
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout=f"{connect_timeout}s")
    except (OSError, TimeoutError) as exc:
        if cluster is not None:
            cluster.close()
        raise VerifyError(f"cannot reach the Dask scheduler {scheduler or '(local)'}: {exc}") from None
    try:
        nworkers = len(client.scheduler_info()["workers"])
        setup = client.scatter(built.setup, broadcast=True)
        seed = campaign.root_seed
        if warm:
            client.run(_warm, built.setup, campaign.scenario, campaign.controller, seed)
        start = time.perf_counter()
        futures = [client.submit(run_chunk, setup, campaign.scenario, campaign.controller, list(idx), seed,
                                 False, pure=False)
                   for idx in chunks(campaign.runs, chunk)]
        parts = client.gather(futures)
        wall = time.perf_counter() - start
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return CampaignResult(_merge(parts), "dask", wall, len(parts),
                          extra=dict(workers=nworkers, scheduler=scheduler or "LocalCluster"))


def statistics(figures: dict, percentiles=PERCENTILES) -> dict:
    """Per figure: mean, min, max and percentiles over the finite values, and how many were not."""
    out = {}
    for name, v in figures.items():
        v = np.asarray(v, float)
        ok = v[np.isfinite(v)]
        if ok.size == 0:
            out[name] = dict(finite=0, nonfinite=int(v.size))
            continue
        s = dict(finite=int(ok.size), nonfinite=int(v.size - ok.size), mean=float(ok.mean()),
                 min=float(ok.min()), max=float(ok.max()))
        s.update({f"p{q}": float(np.percentile(ok, q)) for q in percentiles})
        out[name] = s
    return out


def perturbation_envelope(scenario, design, samples: int = 8, corners: bool = True):
    """How the Monte Carlo's airframe variations compare with the identified uncertainty.

    The closed-loop identification chirp (``design.sweep_batch``) is flown by perturbed
    airframes in one batch: each parameter at both ends of its range alone, plus
    ``samples`` random draws of the campaign. Each run's measured pitch-demand → height
    response is compared with the nominal model: ``ratio`` = max over runs and coherent
    frequencies in the identification band of |P_i/P0 − 1| / |W2hat| (≤ 1: every
    variation lies inside the multiplicative uncertainty the controller was designed for).

    Returns dict(ratio, worst_parameter, worst_frequency, runs).
    """
    import dataclasses

    from .design import BAND, DT, frequency_response, sweep_batch

    base = scenario.airframe_params()
    mc = scenario.monte_carlo
    params, labels = [], []
    if corners:
        for k, h in sorted(mc.parameters.items()):
            for sgn in (-1.0, 1.0):
                params.append(dataclasses.replace(base, **{k: getattr(base, k) * (1.0 + sgn * h)}))
                labels.append(f"{k} {'+' if sgn > 0 else '-'}{h:g}")
    d = draws(scenario, range(samples), vary=True)
    params += list(d.params)
    labels += [f"draw {i}" for i in range(samples)]
    if not params:
        raise VerifyError("the scenario's Monte Carlo varies no airframe parameter")
    P0, W2 = design.plant(), design.w2hat()
    rows = sweep_batch(params=params)
    worst = (0.0, "", math.nan)
    for label, r in zip(labels, rows):
        fr = frequency_response(r)
        w = fr.omega
        ok = fr.good(0.6) & (w >= BAND[0]) & (w <= BAND[1])
        rel = np.abs(fr.response[ok] / np.array([complex(P0(1j * x)) for x in w[ok]]) - 1.0)
        bound = np.array([abs(complex(W2(1j * x))) for x in w[ok]])
        if rel.size:
            i = int(np.argmax(rel / bound))
            if rel[i] / bound[i] > worst[0]:
                worst = (float(rel[i] / bound[i]), label, float(w[ok][i]))
    return dict(ratio=worst[0], worst_parameter=worst[1], worst_frequency=worst[2], runs=len(params),
                dt=DT)
