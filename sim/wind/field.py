"""The wind a vehicle flies in: steady wind + discrete gusts + Dryden turbulence.

:class:`WindField` produces the 6-number wind input the airframes take (NED
wind, then body-axis wind, m/s; see :func:`sim.rigid_body.air_velocity_body`):
the steady wind and earth-axis gusts go in the NED part, turbulence and
body-axis gusts in the body part.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any

import numpy as np

from sim.errors import SimConfigError
from sim.rigid_body import QW, QZ, U, W
from sim.validation import check_positive
from sim.wind.dryden import DrydenConfig, DrydenTurbulence
from sim.wind.gust import DiscreteGust, GustConfig
from sim.wind.steady import SteadyWindConfig, steady_wind_ned

__all__ = ["WindConfig", "WindField", "ned_to_body"]


@dataclass(frozen=True)
class WindConfig:
    """Everything that makes up the wind.

    Attributes
    ----------
    steady : SteadyWindConfig
    gusts : tuple of GustConfig
        Applied together; each has its own axis and start time.
    turbulence : DrydenConfig or None
        ``None`` for no turbulence.
    """

    steady: SteadyWindConfig = field(default_factory=SteadyWindConfig)
    gusts: tuple[GustConfig, ...] = ()
    turbulence: DrydenConfig | None = None

    def __post_init__(self):
        if not isinstance(self.steady, SteadyWindConfig):
            raise SimConfigError("steady", f"must be a SteadyWindConfig, got {type(self.steady).__name__}")
        if not isinstance(self.gusts, (tuple, list)):
            raise SimConfigError("gusts", "must be a tuple of GustConfig")
        for i, g in enumerate(self.gusts):
            if not isinstance(g, GustConfig):
                raise SimConfigError(f"gusts[{i}]", f"must be a GustConfig, got {type(g).__name__}")
        object.__setattr__(self, "gusts", tuple(self.gusts))
        if self.turbulence is not None and not isinstance(self.turbulence, DrydenConfig):
            raise SimConfigError("turbulence", f"must be a DrydenConfig or None, got {type(self.turbulence).__name__}")


def ned_to_body(quat: Any, vec_ned: Any) -> np.ndarray:
    """Rotate NED vectors into body axes, ``Rᵀ v``, for quaternions (..., 4) (body to NED)."""
    q = np.asarray(quat, dtype=float)
    v = np.asarray(vec_ned, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    vn, ve, vd = v[..., 0], v[..., 1], v[..., 2]
    # Columns of R (rows of Rᵀ) written out: avoids building (…, 3, 3) matrices.
    bx = (w * w + x * x - y * y - z * z) * vn + 2 * (x * y + w * z) * ve + 2 * (x * z - w * y) * vd
    by = 2 * (x * y - w * z) * vn + (w * w - x * x + y * y - z * z) * ve + 2 * (y * z + w * x) * vd
    bz = 2 * (x * z + w * y) * vn + 2 * (y * z - w * x) * ve + (w * w - x * x - y * y + z * z) * vd
    return np.stack([bx, by, bz], axis=-1)


class WindField:
    """Steady wind, gusts and turbulence composed for one vehicle or a batch.

    Parameters
    ----------
    config : WindConfig
    n : int or None
        ``None`` for one vehicle (wind of shape ``(6,)``), else the batch size
        (``(n, 6)``).
    dt : float
        Step (s) the turbulence filters are sampled at.
    seed : int, SeedSequence, Generator or None
        Turbulence seed (the only random part).

    Attributes
    ----------
    time : float
        Time of :attr:`value` (s), from 0.
    value : ndarray
        The wind input now.

    Examples
    --------
    >>> field = WindField(WindConfig(gusts=(GustConfig(start_time=1.0, length=25.0, amplitude=5.0, speed=25.0),)))
    >>> for _ in range(800):
    ...     wind = field.update(0.0025)
    >>> round(float(wind[5]), 9)   # 2 s: the gust has built up over 1 s and holds
    5.0
    """

    def __init__(self, config: WindConfig | None = None, n: int | None = None, dt: float = 0.0025, seed: Any = None):
        if n is not None and (not isinstance(n, (int, np.integer)) or n < 1):
            raise SimConfigError("n", f"must be None or a whole number >= 1, got {n!r}")
        check_positive("dt", dt)
        self.config = WindConfig() if config is None else config
        self.n = n
        self.dt = float(dt)
        self.time = 0.0
        s = self.config.steady
        self._steady = steady_wind_ned(s.speed, s.direction_from, s.down)
        self._steady_list = self._steady.tolist()
        self._gusts = [DiscreteGust(g, n) for g in self.config.gusts]
        self._needs_airspeed = any(g.speed is None for g in self.config.gusts)
        tc = self.config.turbulence
        self._turbulence = None if tc is None else DrydenTurbulence(tc, n, dt=self.dt, seed=seed)
        self.value = self._compose()

    def update(self, dt: float | None = None, state: Any = None) -> np.ndarray:
        """Advance ``dt`` (s) and return the wind input at the new time.

        ``state`` is the vehicle state now (``(nx,)``, or ``(n, nx)`` for a
        batch); it is needed only for gusts that integrate airspeed, which is
        taken relative to the steady wind (the air mass the gust is frozen in).
        """
        dt = self.dt if dt is None else dt
        if not (isinstance(dt, float) and 0.0 < dt < math.inf):  # the full check only when in doubt
            check_positive("dt", dt)
        airspeed = self._airspeed(state) if self._needs_airspeed else None
        for g in self._gusts:
            g.update(dt, airspeed)
        if self._turbulence is not None:
            self._turbulence.update(dt)
        self.time += dt
        self.value = self._compose()
        return self.value

    def _airspeed(self, state: Any):
        if state is None:
            raise SimConfigError("state", "needed for gusts that integrate airspeed (GustConfig.speed is None)")
        if self.n is None and isinstance(state, np.ndarray) and state.ndim == 1 and state.shape[0] > QZ:
            return _airspeed_one(state[:QZ + 1].tolist(), self._steady_list)
        x = np.asarray(state, dtype=float)
        expect = 1 if self.n is None else 2
        if x.ndim != expect or (self.n is not None and x.shape[0] != self.n) or x.shape[-1] <= QZ:
            raise SimConfigError("state", f"expected {'(nx,)' if self.n is None else f'({self.n}, nx)'}, got {x.shape}")
        rel = x[..., U:W + 1] - ned_to_body(x[..., QW:QZ + 1], self._steady)
        speed = np.sqrt(np.sum(rel * rel, axis=-1))
        return float(speed) if self.n is None else speed

    def _compose(self) -> np.ndarray:
        if self.n is None:
            # One vehicle, every physics step: plain floats, one array at the end.
            out = self._steady_list + ([0.0, 0.0, 0.0] if self._turbulence is None
                                       else self._turbulence.value.tolist())
            for g in self._gusts:
                out[g.index] += float(g.value)
            return np.array(out)
        shape = (self.n, 6)
        out = np.zeros(shape)
        out[..., 0:3] = self._steady
        if self._turbulence is not None:
            out[..., 3:6] = self._turbulence.value
        for g in self._gusts:
            out[..., g.index] += g.value
        return out


def _airspeed_one(x: list, wind_ned: list) -> float:
    # Plain-float path for one vehicle: |v_body − Rᵀ w_ned|, run every physics step.
    u, v, w, qw, qx, qy, qz = x[U:QZ + 1]
    wn, we, wd = wind_ned
    bx = (qw * qw + qx * qx - qy * qy - qz * qz) * wn + 2 * (qx * qy + qw * qz) * we + 2 * (qx * qz - qw * qy) * wd
    by = 2 * (qx * qy - qw * qz) * wn + (qw * qw - qx * qx + qy * qy - qz * qz) * we + 2 * (qy * qz + qw * qx) * wd
    bz = 2 * (qx * qz + qw * qy) * wn + 2 * (qy * qz - qw * qx) * we + (qw * qw - qx * qx - qy * qy + qz * qz) * wd
    return math.sqrt((u - bx) ** 2 + (v - by) ** 2 + (w - bz) ** 2)
