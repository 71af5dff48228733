"""From a scenario to what the batched simulator flies: the shared setup and per-run draws.

:func:`build_setup` turns a :class:`~gcs.verify.scenario.Scenario` into a
:class:`~gcs.verify.batchsim.SimSetup` (reference on its grid, gust, noise, actuator
limits, the terrain under the track) with or without the disturbance.
:func:`draws` gives the per-run realisations: for run ``i`` of a campaign seeded ``s``
everything random comes from ``SeedSequence(s, spawn_key=(i,))`` — parameter
perturbations, gust start and amplitude, then the noise stream — so a run is the same
whichever batch, chunk or worker flies it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .batchsim import GustSpec, RunDraws, SimSetup
from .reference import route_reference, staircase_reference
from .scenario import Scenario, route_from

__all__ = ["Built", "build_setup", "draws", "run_seed"]


@dataclass(frozen=True)
class Built:
    """A setup and what the report needs about it (route, terrain, clearance floor)."""

    setup: SimSetup
    scenario: Scenario
    disturbance: bool
    terrain: Any = None
    trajectory: Any = None
    min_clearance: float | None = None


def build_setup(scenario: Scenario, disturbance: bool = True, preview_room: float = 10.0) -> Built:
    """The setup of ``scenario`` (``disturbance=False``: calm air, perfect altitude measurement).

    ``preview_room``: seconds of reference beyond the end, for a preview window.
    """
    loops = scenario.loop_params()
    dt = scenario.control_dt
    ref_spec = scenario.reference
    terrain = trajectory = floor = terrain_fn = None
    altitude = scenario.initial_altitude
    if ref_spec.kind == "staircase":
        reference = staircase_reference(scenario.duration, dt, altitude, ref_spec.levels, ref_spec.start,
                                        ref_spec.hold, loops.tecs, extra=preview_room)
        if ref_spec.shaping == "none":
            # an unshaped step has no finite climb rate: nothing to feed forward
            reference = dataclasses.replace(reference, shaped=reference.demand.copy(),
                                            rate=np.zeros(reference.demand.size))
    else:
        terrain, trajectory, spec = route_from(scenario)
        floor = spec.clearance_m
        reference = route_reference(trajectory.distance, trajectory.altitude, scenario.airspeed * dt)
        altitude = float(trajectory.altitude[0])
        d, tn, te = trajectory.distance, trajectory.north, trajectory.east

        def terrain_fn(north, east):
            # the longitudinal study flies the route's profile: the vehicle is on the track at
            # the distance it has flown (lateral guidance is not part of it)
            s = np.asarray(north, float)
            return terrain.height(np.interp(s, d, tn), np.interp(s, d, te))

    gust = noise_std = None
    if disturbance and scenario.gust is not None:
        g = scenario.gust
        gust = GustSpec(length=g.length, speed=scenario.airspeed, shape=g.shape, axis=g.axis)
    if disturbance and scenario.noise is not None:
        noise_std = scenario.noise.std
    m = scenario.metrics
    setup = SimSetup(duration=scenario.duration, reference=reference, airspeed=scenario.airspeed,
                     altitude=altitude, control_dt=dt, substeps=scenario.substeps, loops=loops,
                     noise_std=noise_std or 0.0, gust=gust, terrain=terrain_fn,
                     recovery_band=m.recovery_band, recovery_window=m.recovery_window,
                     saturation_margin=m.saturation_margin)
    return Built(setup, scenario, disturbance, terrain, trajectory, floor)


def run_seed(seed: int, index: int) -> np.random.SeedSequence:
    """The seed of run ``index`` of a campaign seeded ``seed`` (independent of chunking)."""
    return np.random.SeedSequence(int(seed), spawn_key=(int(index),))


def draws(scenario: Scenario, indices, seed: int | None = None, vary: bool = True) -> RunDraws:
    """Realisations of runs ``indices``.

    ``vary=False``: the nominal airframe and the scenario's gust for every run (only the
    noise streams differ by run). ``vary=True``: also the Monte Carlo's variations —
    each listed airframe parameter scaled by a uniform factor in ``1 ± half-range``,
    gust start and amplitude uniform in their intervals.
    """
    mc = scenario.monte_carlo
    seed = mc.seed if seed is None else seed
    base = scenario.airframe_params()
    names = sorted(mc.parameters)
    params, starts, amps, noise = [], [], [], []
    g = scenario.gust
    for i in indices:
        ss_params, ss_gust, ss_noise = run_seed(seed, i).spawn(3)
        p = base
        if vary and names:
            u = np.random.default_rng(ss_params).uniform(-1.0, 1.0, len(names))
            p = dataclasses.replace(base, **{k: getattr(base, k) * (1.0 + mc.parameters[k] * x)
                                             for k, x in zip(names, u)})
        params.append(p)
        start = g.start_time if g is not None else math.inf
        amp = g.amplitude if g is not None else 0.0
        if vary and g is not None:
            rg = np.random.default_rng(ss_gust)
            a, b = rg.uniform(0.0, 1.0, 2)
            if mc.gust_start is not None:
                start = mc.gust_start[0] + a * (mc.gust_start[1] - mc.gust_start[0])
            if mc.gust_amplitude is not None:
                amp = mc.gust_amplitude[0] + b * (mc.gust_amplitude[1] - mc.gust_amplitude[0])
        starts.append(start)
        amps.append(amp)
        noise.append(ss_noise)
    return RunDraws(params, np.array(starts, float), np.array(amps, float), noise)
