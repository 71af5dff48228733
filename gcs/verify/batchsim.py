"""Batched closed-loop simulation of the plane's longitudinal loop.

N vehicles of the full nonlinear fixed-wing model (``sim.fixedwing`` stepped by
``sim.vehicle.Batch``: numba RK4 over the batch, 400 Hz physics, first-order
rate-limited actuators with their travel limits) fly the same reference, each with its
own parameter set, gust and measurement-noise realisation. Per 100 Hz control period:

1. signals from the true state (attitude, rates, climb rate, airspeed through the
   wind, the longitudinal acceleration for TECS's speed filter) — an ideal estimator —
   except the height, which every controller reads through the scenario's measurement
   noise;
2. the controller under test gives the pitch demand (from the measured height, the
   reference and, for a 2-DOF ``SSC_*`` law, the reference's climb rate) and TECS's
   autothrottle the throttle (the default loop: TECS both);
3. the emulator's attitude loops (vectorised, :mod:`gcs.verify.loops`) hold the wings
   level and fly the pitch demand;
4. four physics steps, with the gust evaluated at each.

Figures (:data:`FIGURES`) are accumulated on the fly per run, so a 1000-run, 300 s
batch holds no time histories; the runs listed in ``trace`` also keep a full trace
(for the plots). Nothing here depends on the batch size: a run's figures are the same
alone or among a thousand others (the basis of chunking a campaign).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from numba import njit, prange

from sim.airframe import get_airframe
from sim.integrate import rk4_into
from sim.rigid_body import QW
from sim.rotations import dcm_elements
from sim.fixedwing import FixedWingParams, initial_state
from sim.vehicle import PARALLEL_MIN, Batch

from .controllers import DefaultLoop, check_controller
from .errors import VerifyError
from .loops import BatchAttitude, PlaneLoopParams, clip
from .reference import Reference

__all__ = ["GustSpec", "SimSetup", "RunDraws", "SimResult", "simulate", "signals", "FIGURES",
           "NOISE_BLOCK"]

NOISE_BLOCK = 512       # noise samples drawn per run at a time (a constant: results do not depend on n)
FIGURES = ("max_error", "rms_error", "max_elevator", "saturated_time", "recovery_time",
           "pitch_limited_time", "min_clearance")


@dataclass(frozen=True)
class GustSpec:
    """A 1 − cosine gust on body axis ``axis`` penetrated at the fixed ``speed`` (m/s)."""

    length: float
    speed: float
    shape: str = "rise_fall"
    axis: str = "w"


@dataclass(frozen=True)
class SimSetup:
    """What every run of a batch shares.

    ``noise_std``: 1σ (m) of the white altitude-measurement noise per control sample;
    ``terrain``: ``height(north, east)`` for the clearance figure (None: not measured);
    ``recovery_band``/``recovery_window``: the recovery time after the gust is the time
    from the gust's start until |e| is back inside the band for good, looked at over
    the window (inf: not back by its end); ``saturation_margin``: |δe| within this of
    the travel limit counts as saturated.
    """

    duration: float
    reference: Reference
    airspeed: float = 25.0
    altitude: float = 100.0
    control_dt: float = 0.01
    substeps: int = 4
    loops: PlaneLoopParams = field(default_factory=PlaneLoopParams)
    noise_std: float = 0.0
    gust: GustSpec | None = None
    terrain: Callable[[Any, Any], Any] | None = None
    recovery_band: float = 2.0
    recovery_window: float = 15.0
    saturation_margin: float = 1e-3


@dataclass(frozen=True)
class RunDraws:
    """Per-run realisations (length n): parameter sets, gust start/amplitude, noise seeds."""

    params: Sequence[FixedWingParams]
    gust_start: np.ndarray
    gust_amplitude: np.ndarray
    noise_seeds: Sequence[np.random.SeedSequence]

    @property
    def n(self) -> int:
        return len(self.params)

    def subset(self, idx) -> "RunDraws":
        idx = list(idx)
        return RunDraws([self.params[i] for i in idx], np.asarray(self.gust_start)[idx],
                        np.asarray(self.gust_amplitude)[idx], [self.noise_seeds[i] for i in idx])


@dataclass
class SimResult:
    """Figures per run (arrays of length n, keyed by :data:`FIGURES`) and the traces kept."""

    figures: dict
    traces: dict


def signals(states: np.ndarray, wind_body: np.ndarray | None = None) -> dict:
    """Attitude, rates, height, climb rate, NED velocity and airspeed of each row of ``states``."""
    u, v, w = states[:, 3], states[:, 4], states[:, 5]
    # the simulator's own rotation, on the columns (one row per vehicle, elementwise)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = dcm_elements(states.T, QW)
    if wind_body is None:
        ur, vr, wr = u, v, w
    else:
        ur, vr, wr = u - wind_body[:, 0], v - wind_body[:, 1], w - wind_body[:, 2]
    return dict(
        roll=np.arctan2(r21, r22), pitch=-np.arcsin(clip(r20, -1.0, 1.0)),
        p=states[:, 10], q=states[:, 11], r=states[:, 12],
        h=-states[:, 2], north=states[:, 0], east=states[:, 1],
        vn=r00 * u + r01 * v + r02 * w, ve=r10 * u + r11 * v + r12 * w,
        vd=r20 * u + r21 * v + r22 * w, climb=-(r20 * u + r21 * v + r22 * w),
        airspeed=np.sqrt(ur * ur + vr * vr + wr * wr), r00=r00, r10=r10, r20=r20)


def _gust_value(shape, x, length, amplitude):
    if shape == "rise_fall":
        inside = (x > 0.0) & (x <= 2.0 * length)
        return np.where(inside, 0.5 * amplitude * (1.0 - np.cos(np.pi * np.minimum(x, 2.0 * length) / length)), 0.0)
    ramp = 0.5 * amplitude * (1.0 - np.cos(np.pi * clip(x, 0.0, length) / length))
    return np.where(x <= 0.0, 0.0, np.where(x > length, amplitude, ramp))


@njit
def _advance(deriv, xs, us, ps, winds, dt):
    """Every vehicle through ``winds.shape[0]`` RK4 steps (one wind row each), one compiled call.

    One dispatch per control period instead of one per physics step (dispatching with a
    compiled derivative costs ~40 µs, more than a small batch's step); vehicles are
    independent, so the order of the loops does not change any result.
    """
    work = np.empty((5, xs.shape[1]))
    for i in range(xs.shape[0]):
        for k in range(winds.shape[0]):
            rk4_into(deriv, xs[i], us[i], ps[i], winds[k, i], dt, work, xs[i])


@njit(parallel=True)
def _advance_parallel(deriv, xs, us, ps, winds, dt):
    """:func:`_advance` with the vehicles shared among the cores (identical results)."""
    for i in prange(xs.shape[0]):
        work = np.empty((5, xs.shape[1]))
        for k in range(winds.shape[0]):
            rk4_into(deriv, xs[i], us[i], ps[i], winds[k, i], dt, work, xs[i])


_AXES = {"u": 3, "v": 4, "w": 5}     # body axes (the airspeed signal reads them directly)


def simulate(setup: SimSetup, controller, draws: RunDraws, trace: Sequence[int] = (),
             parallel: bool | None = None) -> SimResult:
    """Fly ``draws.n`` runs of ``setup`` with ``controller``; figures per run and traces.

    Raises
    ------
    ControllerMismatch
        if the controller does not fit (checked before anything runs).
    VerifyError
        for inconsistent draws.
    """
    n = draws.n
    if n < 1:
        raise VerifyError("a batch needs at least one run")
    for name in ("gust_start", "gust_amplitude"):
        if np.asarray(getattr(draws, name)).shape != (n,):
            raise VerifyError(f"draws.{name} must have one value per run ({n})")
    if len(draws.noise_seeds) != n:
        raise VerifyError(f"draws.noise_seeds must have one seed per run ({n})")
    dt = setup.control_dt
    loops = setup.loops
    tecs = loops.tecs
    pitch_limits = (math.radians(tecs.pitch_min), math.radians(tecs.pitch_max))
    check_controller(controller, "plane", dt, setup.airspeed, pitch_limits)
    steps = int(round(setup.duration / dt))
    airframe = get_airframe("plane")
    states = np.stack([initial_state(p, airspeed=setup.airspeed, altitude=setup.altitude) for p in draws.params])
    batch = Batch(airframe, n, params=list(draws.params), states=states, dt=dt / setup.substeps,
                  parallel=parallel)
    sig = signals(batch.states)
    trim_pitch, trim_elevator, trim_throttle = sig["pitch"].copy(), states[:, 13].copy(), states[:, 16].copy()
    elev_limit = np.array([p.max_elevator for p in draws.params])
    ref = setup.reference
    # the staircase is read by time; a route by the distance flown (the track runs north from 0)
    coord = lambda s, t: s["north"] if ref.coordinate == "distance" else np.full(n, t)  # noqa: E731

    attitude = BatchAttitude(loops, n)
    attitude.preload(trim_elevator, sig["airspeed"])
    runtime = controller.runtime(n, loops, ref, dt, trim_pitch, trim_throttle)
    gens = [np.random.default_rng(s) for s in draws.noise_seeds]
    noise = np.zeros((n, NOISE_BLOCK))

    def noise_at(k):
        if setup.noise_std <= 0.0:
            return 0.0
        j = k % NOISE_BLOCK
        if j == 0:
            for i, g in enumerate(gens):
                noise[i] = g.standard_normal(NOISE_BLOCK)
        return setup.noise_std * noise[:, j]

    gust = setup.gust
    g_start = np.asarray(draws.gust_start, float)
    g_amp = np.asarray(draws.gust_amplitude, float)
    winds = np.zeros((setup.substeps, n, 6))
    wind = winds[-1]
    use_parallel = n >= PARALLEL_MIN if parallel is None else bool(parallel)
    advance = _advance_parallel if use_parallel else _advance
    deriv, dt_phys = airframe.derivative_into, dt / setup.substeps
    sub_index = np.arange(1, setup.substeps + 1)      # wind at the end of each physics step, as the runner
    axis = _AXES[gust.axis] if gust is not None else 5
    # figures
    max_e = np.zeros(n)
    sum_e2 = np.zeros(n)
    max_de = np.zeros(n)
    pitch_limited = np.zeros(n)
    sat_time = np.zeros(n)
    last_out = np.full(n, -np.inf)
    min_clear = np.full(n, np.inf)
    traces = {i: {k: np.empty(steps) for k in ("t", "demand", "reference", "height", "error",
                                                "elevator", "pitch_demand", "throttle", "clearance")}
              for i in trace if 0 <= i < n}
    v_prev = None
    h_meas = sig["h"] + noise_at(0)
    c0 = coord(sig, 0.0)
    _, shaped0 = ref.at(c0)
    # the along-track speed reads a route's slope as a climb rate (the track runs north)
    runtime.start(sig, h_meas, trim_pitch, trim_throttle, shaped0 - h_meas, ref.climb_rate(c0, sig["vn"]))
    p_lo, p_hi = runtime.limits[0] + 1e-6, runtime.limits[1] - 1e-6
    for k in range(steps):
        t = k * dt
        if k:
            h_meas = sig["h"] + noise_at(k)
        v_now = np.stack([sig["vn"], sig["ve"], sig["vd"]])
        a = np.zeros_like(v_now) if v_prev is None else (v_now - v_prev) / dt
        v_prev = v_now
        accel_x = sig["r00"] * a[0] + sig["r10"] * a[1] + sig["r20"] * a[2]
        c = coord(sig, t)
        demand, shaped = ref.at(c)
        pitch_dem, throttle = runtime.step(k, sig, h_meas, accel_x, demand, shaped, c, dt,
                                           ref.climb_rate(c, sig["vn"]))
        de, da, dr = attitude.update(sig, np.zeros(n), pitch_dem, dt)
        # figures at the state of this control instant
        e = shaped - sig["h"]
        ae = np.abs(e)
        np.maximum(max_e, ae, out=max_e)
        sum_e2 += e * e
        de_now = np.abs(batch.states[:, 13])
        np.maximum(max_de, de_now, out=max_de)
        pitch_limited += np.where((pitch_dem <= p_lo) | (pitch_dem >= p_hi), dt, 0.0)
        sat_time += np.where(de_now >= elev_limit - setup.saturation_margin, dt, 0.0)
        if gust is not None:
            inside = (t >= g_start) & (t <= g_start + setup.recovery_window)
            last_out = np.where(inside & (ae > setup.recovery_band), t, last_out)
        clearance = None
        if setup.terrain is not None:
            clearance = sig["h"] - setup.terrain(sig["north"], sig["east"])
            np.minimum(min_clear, clearance, out=min_clear)
        for i, tr in traces.items():
            tr["t"][k], tr["demand"][k], tr["reference"][k] = t, demand[i], shaped[i]
            tr["height"][k], tr["error"][k], tr["elevator"][k] = sig["h"][i], e[i], batch.states[i, 13]
            tr["pitch_demand"][k], tr["throttle"][k] = pitch_dem[i], throttle[i]
            tr["clearance"][k] = np.nan if clearance is None else clearance[i]
        commands = np.ascontiguousarray(np.column_stack([de, da, dr, throttle]))
        if gust is not None:
            ts = t + dt_phys * sub_index
            winds[:, :, axis] = _gust_value(gust.shape, gust.speed * (ts[:, None] - g_start[None, :]),
                                            gust.length, g_amp[None, :])
        advance(deriv, batch.states, commands, batch.packed, winds, dt_phys)
        batch.time += dt
        sig = signals(batch.states, wind[:, 3:6] if gust is not None else None)
        if not np.all(np.isfinite(batch.states)):
            bad = int(np.nonzero(~np.all(np.isfinite(batch.states), axis=1))[0][0])
            raise VerifyError(f"run {bad} of the batch diverged at t = {t:.2f} s ({controller.name})")
    if gust is not None:
        rec = np.where(last_out < g_start, 0.0, last_out + dt - g_start)
        rec = np.where(last_out >= g_start + setup.recovery_window - dt, np.inf, rec)
        rec = np.where(g_start >= steps * dt, np.nan, rec)          # the gust came after the end
    else:
        rec = np.full(n, np.nan)
    figures = dict(max_error=max_e, rms_error=np.sqrt(sum_e2 / max(steps, 1)), max_elevator=max_de,
                   saturated_time=sat_time, recovery_time=rec,
                   pitch_limited_time=pitch_limited,
                   min_clearance=min_clear if setup.terrain is not None else np.full(n, np.nan))
    return SimResult(figures=figures, traces=traces)
