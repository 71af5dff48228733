"""Numerical linearisation of an airframe about an operating point.

The quaternion is replaced by 3-2-1 Euler angles, so the linear model's states
are ``pn pe pd u v w roll pitch yaw p q r`` followed by the airframe's own
states: the coordinates the published derivative tables use.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from sim.airframe import Airframe
from sim.errors import SimConfigError
from sim.rigid_body import N_RIGID, P, QW, QZ, R
from sim.rotations import euler_rates, euler_to_quat, quat_to_euler

__all__ = ["LinearModel", "linearize", "to_euler_state", "from_euler_state", "euler_state_names"]

_EULER_RIGID = ("pn", "pe", "pd", "u", "v", "w", "roll", "pitch", "yaw", "p", "q", "r")


def euler_state_names(airframe: Airframe) -> tuple[str, ...]:
    """State names of the Euler-angle (reduced) coordinates of ``airframe``."""
    return _EULER_RIGID + tuple(airframe.state_names[N_RIGID:])


def to_euler_state(x: np.ndarray) -> np.ndarray:
    """Full state (quaternion) → reduced state (Euler angles)."""
    euler = quat_to_euler(np.ascontiguousarray(x[QW:QZ + 1]))
    return np.concatenate([x[:QW], euler, x[QZ + 1:]])


def from_euler_state(z: np.ndarray) -> np.ndarray:
    """Reduced state (Euler angles) → full state (quaternion)."""
    quat = euler_to_quat(z[6], z[7], z[8])
    return np.concatenate([z[:6], quat, z[9:]])


@dataclass(frozen=True)
class LinearModel:
    """``ż = A z + B u`` about ``(z0, u0)``; names index rows and columns."""

    A: np.ndarray
    B: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    z0: np.ndarray
    u0: np.ndarray

    def select(self, states: Sequence[str], inputs: Sequence[str] | None = None) -> "LinearModel":
        """The sub-model on ``states`` (and ``inputs``), in the order given."""
        si = [self._index(self.state_names, s, "states") for s in states]
        inputs = self.input_names if inputs is None else inputs
        ui = [self._index(self.input_names, s, "inputs") for s in inputs]
        return LinearModel(self.A[np.ix_(si, si)], self.B[np.ix_(si, ui)], tuple(states),
                           tuple(inputs), self.z0[si], self.u0[ui])

    def entry(self, row: str, col: str) -> float:
        """∂(d row/dt)/∂col, with ``col`` a state or an input name."""
        i = self._index(self.state_names, row, "row")
        if col in self.state_names:
            return float(self.A[i, self.state_names.index(col)])
        return float(self.B[i, self._index(self.input_names, col, "col")])

    @staticmethod
    def _index(names: Sequence[str], name: str, what: str) -> int:
        try:
            return list(names).index(name)
        except ValueError:
            raise SimConfigError(what, f"unknown name {name!r}; known: {', '.join(names)}") from None


def _euler_derivative(airframe: Airframe, packed: np.ndarray, z: np.ndarray, u: np.ndarray,
                      wind: np.ndarray) -> np.ndarray:
    x = from_euler_state(z)
    xdot = airframe.derivative(x, u, packed, wind)
    rates = euler_rates(z[6], z[7], x[P], x[P + 1], x[R])
    return np.concatenate([xdot[:QW], rates, xdot[QZ + 1:]])


def linearize(airframe: Airframe, params: Any, x0: np.ndarray, u0: np.ndarray,
              wind: np.ndarray | None = None, step: float = 1e-6) -> LinearModel:
    """Jacobians of the airframe's dynamics at state ``x0`` and command ``u0``.

    Central differences in the reduced (Euler-angle) coordinates with a
    perturbation of ``step`` scaled by each coordinate's magnitude.
    """
    packed = airframe.pack(params)
    wind = np.zeros(6) if wind is None else np.asarray(wind, dtype=float)
    z0 = to_euler_state(np.asarray(x0, dtype=float))
    u0 = np.asarray(u0, dtype=float)
    nz, nu = z0.size, u0.size
    a = np.empty((nz, nz))
    b = np.empty((nz, nu))
    for j in range(nz):
        h = step * max(1.0, abs(z0[j]))
        zp, zm = z0.copy(), z0.copy()
        zp[j] += h
        zm[j] -= h
        a[:, j] = (_euler_derivative(airframe, packed, zp, u0, wind)
                   - _euler_derivative(airframe, packed, zm, u0, wind)) / (2 * h)
    for j in range(nu):
        h = step * max(1.0, abs(u0[j]))
        up, um = u0.copy(), u0.copy()
        up[j] += h
        um[j] -= h
        b[:, j] = (_euler_derivative(airframe, packed, z0, up, wind)
                   - _euler_derivative(airframe, packed, z0, um, wind)) / (2 * h)
    return LinearModel(a, b, euler_state_names(airframe), airframe.input_names, z0, u0)
