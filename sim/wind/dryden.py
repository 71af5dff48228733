"""MIL-F-8785C Dryden turbulence: filters, scale lengths and a seeded generator.

Turbulence is white noise shaped by the Dryden filters (``V`` airspeed,
``L`` scale length, ``σ`` intensity; ``s`` the Laplace variable)::

    H_u(s) = σ_u √(2 L_u / (π V)) / (1 + (L_u/V) s)
    H_v(s) = σ_v √(L_v / (π V)) (1 + √3 (L_v/V) s) / (1 + (L_v/V) s)²
    H_w(s) = the same as H_v with L_w, σ_w

Normalisation: ``Φ(ω) = |H(jω)|²`` is the one-sided PSD per rad/s, so that
``∫₀^∞ Φ dω = σ²``. That holds when the driving noise has autocorrelation
``π δ(τ)``, the intensity used here.

Discretisation is exact: each filter is written in state space and sampled
with Van Loan's method (``Ad = e^{A T}``, ``Qd = ∫₀^T e^{Aτ} B q Bᵀ e^{Aᵀτ} dτ``),
so the sampled sequence has exactly the continuous process's autocovariance at
every lag, whatever the step. The state starts in its stationary distribution,
so records need no burn-in.

The three components are body-axis velocities (the small-aircraft
simplification of Beard & McLain) and go into the body part of the wind input.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
from numba import njit

from sim.errors import SimConfigError
from sim.validation import bounded, check_finite, check_positive, validate_params

__all__ = [
    "FOOT",
    "KNOT",
    "W20_PRESETS",
    "BEARD_MCLAIN_PRESETS",
    "PRESET_NAMES",
    "low_altitude_turbulence",
    "DrydenConfig",
    "dryden_psd",
    "dryden_state_space",
    "discretize_white_noise",
    "DrydenTurbulence",
]

FOOT = 0.3048  # m
KNOT = 1852.0 / 3600.0  # m/s

# Wind speed at 20 ft for MIL-F-8785C low-altitude intensities (m/s).
W20_PRESETS = {"light": 15.0 * KNOT, "moderate": 30.0 * KNOT, "severe": 45.0 * KNOT}

# Beard & McLain's low-altitude presets: (σ_u, σ_v, σ_w, L_u, L_v, L_w), SI.
BEARD_MCLAIN_PRESETS = {
    "beard_mclain_light": (1.06, 1.06, 0.7, 200.0, 200.0, 50.0),
    "beard_mclain_moderate": (2.12, 2.12, 1.4, 200.0, 200.0, 50.0),
}
PRESET_NAMES = tuple(W20_PRESETS) + tuple(BEARD_MCLAIN_PRESETS)

_NOISE_INTENSITY = math.pi  # makes |H|² the one-sided PSD per rad/s (module docstring)
_LOW_ALT_MAX = 1000.0 * FOOT
_LOW_ALT_MIN = 10.0 * FOOT


def low_altitude_turbulence(altitude: float, w20: float) -> tuple[float, float, float, float, float, float]:
    """MIL-F-8785C low-altitude intensities and scale lengths.

    With ``h`` in feet (clamped below at 10 ft, where the model stops)::

        L_w = h,  L_u = L_v = h / (0.177 + 0.000823 h)^1.2
        σ_w = 0.1 W20,  σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4

    Parameters
    ----------
    altitude : float
        Height above ground (m), at most 1000 ft (304.8 m).
    w20 : float
        Wind speed at 20 ft (m/s), >= 0; see :data:`W20_PRESETS`.

    Returns
    -------
    sigma_u, sigma_v, sigma_w, length_u, length_v, length_w : float
        m/s and m.

    Raises
    ------
    SimConfigError
        if ``altitude`` is outside the low-altitude band or a value is not finite.
    """
    check_finite("altitude", altitude)
    check_finite("w20", w20)
    if altitude > _LOW_ALT_MAX:
        raise SimConfigError("altitude", f"low-altitude model holds up to {_LOW_ALT_MAX} m, got {altitude!r}; "
                             "give sigma and length explicitly above that")
    if altitude < 0.0:
        raise SimConfigError("altitude", f"must be >= 0, got {altitude!r}")
    if w20 < 0.0:
        raise SimConfigError("w20", f"must be >= 0, got {w20!r}")
    h_ft = max(altitude, _LOW_ALT_MIN) / FOOT
    base = 0.177 + 0.000823 * h_ft
    length_w = h_ft * FOOT
    length_uv = h_ft / base**1.2 * FOOT
    sigma_w = 0.1 * w20
    sigma_uv = sigma_w / base**0.4
    return sigma_uv, sigma_uv, sigma_w, length_uv, length_uv, length_w


@dataclass(frozen=True)
class DrydenConfig:
    """Dryden intensities, scale lengths and the airspeed the filters use.

    Attributes
    ----------
    sigma_u, sigma_v, sigma_w : float
        RMS turbulence along body x, y, z (m/s), >= 0.
    length_u, length_v, length_w : float
        Scale lengths (m), > 0.
    airspeed : float
        Airspeed ``V`` in the filters (m/s), > 0. The frozen-turbulence model
        breaks down near hover; use the vehicle's typical forward speed, or a
        floor of a few m/s.
    """

    sigma_u: float = bounded(1.06, 0.0, 50.0)
    sigma_v: float = bounded(1.06, 0.0, 50.0)
    sigma_w: float = bounded(0.7, 0.0, 50.0)
    length_u: float = bounded(200.0, 0.0, 1.0e5)
    length_v: float = bounded(200.0, 0.0, 1.0e5)
    length_w: float = bounded(50.0, 0.0, 1.0e5)
    airspeed: float = bounded(25.0, 0.0, 1000.0)

    def __post_init__(self):
        validate_params(self)
        for name in ("length_u", "length_v", "length_w", "airspeed"):
            check_positive(name, getattr(self, name))

    @classmethod
    def from_preset(cls, name: str, airspeed: float = 25.0, altitude: float | None = None) -> "DrydenConfig":
        """Config for a preset in :data:`PRESET_NAMES`.

        ``"light"``, ``"moderate"`` and ``"severe"`` are the MIL-F-8785C
        low-altitude model and need ``altitude`` (m above ground);
        ``"beard_mclain_light"`` and ``"beard_mclain_moderate"`` are fixed sets.

        Raises
        ------
        SimConfigError
            naming ``preset`` for an unknown name, ``altitude`` when it is missing.
        """
        if name in BEARD_MCLAIN_PRESETS:
            values = BEARD_MCLAIN_PRESETS[name]
        elif name in W20_PRESETS:
            if altitude is None:
                raise SimConfigError("altitude", f"preset {name!r} needs the altitude above ground")
            values = low_altitude_turbulence(altitude, W20_PRESETS[name])
        else:
            raise SimConfigError("preset", f"unknown Dryden preset {name!r}; known: {PRESET_NAMES}")
        su, sv, sw, lu, lv, lw = values
        return cls(sigma_u=su, sigma_v=sv, sigma_w=sw, length_u=lu, length_v=lv, length_w=lw, airspeed=airspeed)

    @classmethod
    def from_low_altitude(cls, altitude: float, w20: float, airspeed: float = 25.0) -> "DrydenConfig":
        """Config from the MIL-F-8785C low-altitude formulas at ``altitude`` (m) and ``w20`` (m/s)."""
        su, sv, sw, lu, lv, lw = low_altitude_turbulence(altitude, w20)
        return cls(sigma_u=su, sigma_v=sv, sigma_w=sw, length_u=lu, length_v=lv, length_w=lw, airspeed=airspeed)


def dryden_psd(omega: Any, sigma: float, length: float, airspeed: float, axis: str) -> np.ndarray:
    """One-sided Dryden PSD ``|H(jω)|²`` ((m/s)² per rad/s) at ``omega`` (rad/s).

    ``axis`` is ``"u"`` (longitudinal form) or ``"v"``/``"w"`` (lateral/vertical form).
    """
    x2 = (length * np.asarray(omega, dtype=float) / airspeed) ** 2
    if axis == "u":
        return sigma**2 * 2.0 * length / (math.pi * airspeed) / (1.0 + x2)
    if axis in ("v", "w"):
        return sigma**2 * length / (math.pi * airspeed) * (1.0 + 3.0 * x2) / (1.0 + x2) ** 2
    raise SimConfigError("axis", f"must be 'u', 'v' or 'w', got {axis!r}")


def dryden_state_space(sigma: float, length: float, airspeed: float, axis: str):
    """State-space ``(A, B, C)`` of a Dryden filter, driven by noise of intensity π.

    ``u`` is first order; ``v`` and ``w`` are in controllable canonical form with
    the double pole at ``−V/L``.
    """
    tau = length / airspeed
    if axis == "u":
        gain = sigma * math.sqrt(2.0 * tau / math.pi)
        return np.array([[-1.0 / tau]]), np.array([[1.0]]), np.array([[gain / tau]])
    if axis in ("v", "w"):
        gain = sigma * math.sqrt(tau / math.pi)
        a = np.array([[0.0, 1.0], [-1.0 / tau**2, -2.0 / tau]])
        return a, np.array([[0.0], [1.0]]), np.array([[gain / tau**2, gain * math.sqrt(3.0) / tau]])
    raise SimConfigError("axis", f"must be 'u', 'v' or 'w', got {axis!r}")


def discretize_white_noise(a: np.ndarray, b: np.ndarray, intensity: float, dt: float):
    """Exact sampling of ``ẋ = A x + B w`` (``w`` white, intensity ``q``) at step ``dt``.

    Van Loan's method. ``a`` may carry leading batch axes.

    Returns
    -------
    ad : ndarray
        Transition matrix ``e^{A dt}``.
    qd : ndarray
        Covariance of the noise added over one step.
    """
    a = np.asarray(a, dtype=float)
    m = a.shape[-1]
    g = intensity * (b @ np.swapaxes(b, -1, -2))
    big = np.zeros(a.shape[:-2] + (2 * m, 2 * m))
    big[..., :m, :m] = -a
    big[..., :m, m:] = g
    big[..., m:, m:] = np.swapaxes(a, -1, -2)
    e = scipy.linalg.expm(big * dt)
    ad = np.swapaxes(e[..., m:, m:], -1, -2)
    qd = ad @ e[..., :m, m:]
    return ad, 0.5 * (qd + np.swapaxes(qd, -1, -2))


class DrydenTurbulence:
    """Seeded Dryden turbulence for one vehicle or ``n`` vehicles.

    Parameters
    ----------
    config : DrydenConfig
    n : int or None
        ``None`` for one vehicle (values of shape ``(3,)``), else the batch
        size (``(n, 3)``).
    dt : float
        Step (s) the filters are sampled at; :meth:`update` re-samples them if
        called with another step.
    seed : int, SeedSequence, Generator or None
        Each vehicle draws from its own child stream, so vehicle ``i`` of a
        batch sees the same turbulence whatever ``n`` is, and vehicle 0 the
        same as a single vehicle with that seed.

    Attributes
    ----------
    time : float
        Time of :attr:`value` (s), from 0.
    value : ndarray
        Body-axis turbulence ``(u, v, w)`` (m/s) now.
    """

    _CHUNK = 256  # noise drawn in blocks: one generator call per block, not per step

    def __init__(self, config: DrydenConfig, n: int | None = None, dt: float = 0.0025, seed: Any = None):
        if n is not None and (not isinstance(n, (int, np.integer)) or n < 1):
            raise SimConfigError("n", f"must be None or a whole number >= 1, got {n!r}")
        check_positive("dt", dt)
        self.config = config
        self.n = n
        count = 1 if n is None else int(n)
        self._rngs = np.random.default_rng(seed).spawn(count)
        self.time = 0.0
        self.dt = float(dt)
        self._airspeed = np.full(count, float(config.airspeed))
        self._build()
        # Stationary start: x0 ~ N(0, P∞) from each vehicle's own stream.
        z0 = np.stack([rng.standard_normal(5) for rng in self._rngs])
        self._x = np.einsum("nij,nj->ni", self._p_chol, z0)
        self._buf = np.empty((count, 0, 5))
        self._pos = 0
        self.value = self._output()

    @property
    def airspeed(self) -> np.ndarray:
        """Airspeed per vehicle used by the filters (m/s)."""
        return self._airspeed.copy()

    def set_airspeed(self, airspeed: Any) -> None:
        """Re-sample the filters for a new airspeed (m/s; scalar or one per vehicle).

        The filter states are kept, so the output stays continuous; statistics
        follow the new airspeed after a few ``L/V``.
        """
        v = np.broadcast_to(np.asarray(airspeed, dtype=float), self._airspeed.shape).copy()
        if not np.all(np.isfinite(v)) or np.any(v <= 0.0):
            raise SimConfigError("airspeed", f"must be finite and > 0, got {airspeed!r}")
        self._airspeed = v
        self._build()

    def update(self, dt: float | None = None) -> np.ndarray:
        """Advance one step (``dt`` s, default the constructor's) and return the new value."""
        if dt is not None and dt != self.dt:
            check_positive("dt", dt)
            self.dt = float(dt)
            self._build()
        if self._pos >= self._buf.shape[1]:
            self._refill(self._CHUNK)
        z = self._buf[:, self._pos, :]
        self._pos += 1
        x = self._x
        self._x = (self._ad @ x[:, :, None])[:, :, 0] + (self._ld @ z[:, :, None])[:, :, 0]
        self.time += self.dt
        self.value = self._output()
        return self.value

    def record(self, steps: int) -> np.ndarray:
        """Advance ``steps`` steps at once; returns the values after each step.

        Same noise stream and result as ``steps`` calls of :meth:`update` (to
        rounding), in a compiled loop, for long records. Shape ``(steps, 3)`` or
        ``(steps, n, 3)``.
        """
        if not isinstance(steps, (int, np.integer)) or steps < 0:
            raise SimConfigError("steps", f"must be a whole number >= 0, got {steps!r}")
        need = steps - (self._buf.shape[1] - self._pos)
        if need > 0:
            self._refill(need)
        z = np.ascontiguousarray(self._buf[:, self._pos:self._pos + steps, :])
        self._pos += steps
        xs = _propagate(self._ad, self._ld, self._x, z)  # (n, steps, 5)
        if steps:
            self._x = xs[:, -1, :].copy()
        self.time += steps * self.dt
        out = np.einsum("nij,nkj->kni", self._c, xs)
        self.value = self._output()
        return out[:, 0, :] if self.n is None else out

    def _refill(self, at_least: int) -> None:
        blocks = -(-at_least // self._CHUNK)
        fresh = np.stack([rng.standard_normal((blocks * self._CHUNK, 5)) for rng in self._rngs])
        self._buf = np.concatenate([self._buf[:, self._pos:, :], fresh], axis=1)
        self._pos = 0

    def _output(self) -> np.ndarray:
        y = (self._c @ self._x[:, :, None])[:, :, 0]
        return y[0] if self.n is None else y

    def _build(self) -> None:
        """Assemble the 5-state block-diagonal sampled model for every vehicle."""
        cfg = self.config
        count = self._airspeed.shape[0]
        ad = np.zeros((count, 5, 5))
        ld = np.zeros((count, 5, 5))
        pc = np.zeros((count, 5, 5))
        c = np.zeros((count, 3, 5))
        blocks = (("u", cfg.sigma_u, cfg.length_u, slice(0, 1)),
                  ("v", cfg.sigma_v, cfg.length_v, slice(1, 3)),
                  ("w", cfg.sigma_w, cfg.length_w, slice(3, 5)))
        for i, v in enumerate(self._airspeed):
            for row, (axis, sigma, length, sl) in enumerate(blocks):
                a, b, cc = dryden_state_space(sigma, length, float(v), axis)
                a_d, q_d = discretize_white_noise(a, b, _NOISE_INTENSITY, self.dt)
                ad[i, sl, sl] = a_d
                ld[i, sl, sl] = _matrix_sqrt(q_d)
                pc[i, sl, sl] = _matrix_sqrt(_stationary_covariance(length / float(v), axis))
                c[i, row, sl] = cc[0]
        self._ad, self._ld, self._p_chol, self._c = ad, ld, pc, c


def _stationary_covariance(tau: float, axis: str) -> np.ndarray:
    # Closed-form solutions of A P + P Aᵀ + q B Bᵀ = 0 for the two filter forms:
    # first order q τ/2; critically damped second order diag(q τ³/4, q τ/4).
    q = _NOISE_INTENSITY
    if axis == "u":
        return np.array([[q * tau / 2.0]])
    return np.diag([q * tau**3 / 4.0, q * tau / 4.0])


def _matrix_sqrt(cov: np.ndarray) -> np.ndarray:
    """Lower-triangular factor of a covariance; eigen-decomposition if nearly singular."""
    try:
        return np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        w, v = np.linalg.eigh(cov)
        return v * np.sqrt(np.clip(w, 0.0, None))


@njit(cache=True)
def _propagate(ad, ld, x0, z):
    n, steps, m = z.shape
    out = np.empty((n, steps, m))
    for i in range(n):
        x = x0[i].copy()
        for k in range(steps):
            xn = np.empty(m)
            for r in range(m):
                acc = 0.0
                for j in range(m):
                    acc += ad[i, r, j] * x[j] + ld[i, r, j] * z[i, k, j]
                xn[r] = acc
            x = xn
            out[i, k, :] = x
    return out
