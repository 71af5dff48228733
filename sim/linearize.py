"""Numerical linearisation of an airframe about an operating point.

The quaternion is replaced by 3-2-1 Euler angles, so the linear model's states
are ``pn pe pd u v w roll pitch yaw p q r`` followed by the airframe's own
states: the coordinates the published derivative tables use. The model is

    ż = A z + B u,    y = C z + D u

with every matrix from central differences of the nonlinear derivative and
output functions at the same perturbed points.

Outputs (``y``), by name. Every airframe offers its whole reduced state (each
state is an output with a unit row in C) and what its sensors measure:

============  =====  =========================================================
``height``    m      −pd: height above the NED origin (barometer, GPS altitude)
``vn ve vd``  m/s    NED velocity, the time derivative of position (GPS)
``ax ay az``  m/s²   specific force at the centre of mass, body axes
                     (accelerometer): v̇ + ω × v − g in body axes
============  =====  =========================================================

The plane adds the air data it is flown and linearised on:

============  =====  =========================================================
``airspeed``  m/s    |air-relative velocity| (wind included)
``alpha``     rad    angle of attack, atan2(w_r, u_r)
``beta``      rad    sideslip, asin(v_r / airspeed)
``gamma``     rad    flight-path angle over the ground, atan2(−vd, √(vn² + ve²))
============  =====  =========================================================

The helicopter's body velocities, rates and attitude are states already; it
has no air-data outputs, because at hover the airspeed is zero, where airspeed,
flow angles and flight-path angle are not differentiable.

D is computed, not assumed: with actuator and servo states in both models no
default output depends on the command directly, so their D is zero; an
:class:`Output` of the user's that reads the command (``point.u``) gets its
D column.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence, Union

import numpy as np

from sim.airframe import Airframe
from sim.errors import SimConfigError
from sim.rigid_body import GRAVITY, N_RIGID, P, PD, PN, QW, QZ, R, U, W, air_velocity_body
from sim.rotations import dcm_elements, euler_rates, euler_to_quat, quat_to_euler
from sim.validation import check_positive
from sim.vehicle import N_WIND, _as_vector  # the same shape/finite checks Vehicle makes

__all__ = [
    "LinearModel", "Output", "OutputPoint", "linearize", "available_outputs", "default_outputs",
    "to_euler_state", "from_euler_state", "euler_state_names",
]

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
class OutputPoint:
    """Everything an output may depend on, at one evaluation.

    Attributes
    ----------
    z : ndarray
        Reduced (Euler-angle) state.
    x : ndarray
        The same state with the quaternion (the airframe's own layout).
    u : ndarray
        Command.
    xdot : ndarray
        Time derivative of ``x`` at ``(x, u, wind)``.
    wind : ndarray, shape (6,)
        NED wind then body-axis wind (m/s), held at the operating point's value.
    """

    z: np.ndarray
    x: np.ndarray
    u: np.ndarray
    xdot: np.ndarray
    wind: np.ndarray


@dataclass(frozen=True)
class Output:
    """A named scalar output ``y = function(point)`` (SI units, radians)."""

    name: str
    function: Callable[[OutputPoint], float]
    description: str = ""


def _state_output(index: int, name: str) -> Output:
    return Output(name, lambda pt: pt.z[index], f"state {name}")


def _specific_force(axis: int) -> Callable[[OutputPoint], float]:
    """What an accelerometer at the centre of mass reads on body ``axis``: v̇ + ω × v − g."""
    def force(pt: OutputPoint) -> float:
        x = pt.x
        u, v, w, p, q, r = x[U], x[U + 1], x[W], x[P], x[P + 1], x[R]
        omega_cross_v = (q * w - r * v, r * u - p * w, p * v - q * u)
        down_in_body = dcm_elements(x, QW)[6 + axis]  # row 3 of body → NED
        return pt.xdot[U + axis] + omega_cross_v[axis] - GRAVITY * down_in_body
    return force


def _airspeed(pt: OutputPoint) -> float:
    return math.sqrt(sum(c * c for c in air_velocity_body(pt.x, pt.wind)))


def _alpha(pt: OutputPoint) -> float:
    ur, _, wr = air_velocity_body(pt.x, pt.wind)
    return math.atan2(wr, ur)


def _beta(pt: OutputPoint) -> float:
    vr = air_velocity_body(pt.x, pt.wind)[1]
    va = _airspeed(pt)
    return math.asin(max(-1.0, min(1.0, vr / va))) if va > 0.0 else 0.0


def _gamma(pt: OutputPoint) -> float:
    vn, ve, vd = pt.xdot[PN:PD + 1]
    return math.atan2(-vd, math.hypot(vn, ve))


_SENSED = (
    Output("height", lambda pt: -pt.x[PD], "height above the NED origin, −pd (m)"),
    Output("vn", lambda pt: pt.xdot[PN], "north velocity (m/s)"),
    Output("ve", lambda pt: pt.xdot[PN + 1], "east velocity (m/s)"),
    Output("vd", lambda pt: pt.xdot[PD], "down velocity (m/s)"),
    Output("ax", _specific_force(0), "specific force, body x (m/s²)"),
    Output("ay", _specific_force(1), "specific force, body y (m/s²)"),
    Output("az", _specific_force(2), "specific force, body z (m/s²)"),
)
_AIR_DATA = (
    Output("airspeed", _airspeed, "air-relative speed (m/s)"),
    Output("alpha", _alpha, "angle of attack (rad)"),
    Output("beta", _beta, "sideslip angle (rad)"),
    Output("gamma", _gamma, "flight-path angle over the ground (rad)"),
)
_AIRFRAME_OUTPUTS = {"plane": _SENSED + _AIR_DATA, "heli": _SENSED}


def available_outputs(airframe: Airframe) -> dict[str, Output]:
    """Every named output of ``airframe``: its reduced states, then derived ones."""
    states = euler_state_names(airframe)
    outputs = {name: _state_output(i, name) for i, name in enumerate(states)}
    for out in _AIRFRAME_OUTPUTS.get(airframe.name, _SENSED):
        outputs[out.name] = out
    return outputs


def default_outputs(airframe: Airframe) -> tuple[str, ...]:
    """The outputs :func:`linearize` gives when none are asked for: all of them."""
    return tuple(available_outputs(airframe))


OutputSpec = Union[str, Output]


def _resolve_outputs(airframe: Airframe, outputs: Sequence[OutputSpec] | None) -> list[Output]:
    known = available_outputs(airframe)
    if outputs is None:
        return list(known.values())
    if isinstance(outputs, (str, Output)):
        outputs = [outputs]
    resolved: list[Output] = []
    for item in outputs:
        if isinstance(item, Output):
            if not isinstance(item.name, str) or not item.name or not callable(item.function):
                raise SimConfigError("outputs", f"an Output needs a non-empty name and a function, got {item!r}")
            resolved.append(item)
        elif isinstance(item, str):
            if item not in known:
                raise SimConfigError("outputs", f"unknown output {item!r} for airframe {airframe.name!r}; "
                                                f"known: {', '.join(known)}")
            resolved.append(known[item])
        else:
            raise SimConfigError("outputs", f"expected an output name or an Output, got {item!r}")
    names = [out.name for out in resolved]
    for name in names:
        if names.count(name) > 1:
            raise SimConfigError("outputs", f"output {name!r} is asked for twice")
    return resolved


@dataclass(frozen=True)
class LinearModel:
    """``ż = A z + B u``, ``y = C z + D u`` about ``(z0, u0)``; names index rows and columns.

    ``y0`` holds the outputs' values at the operating point.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    z0: np.ndarray
    u0: np.ndarray
    y0: np.ndarray

    def select(self, states: Sequence[str], inputs: Sequence[str] | None = None,
               outputs: Sequence[str] | None = None) -> "LinearModel":
        """The sub-model on ``states`` (and ``inputs``, ``outputs``: all when omitted), in the order given."""
        si = [self._index(self.state_names, s, "states") for s in states]
        inputs = self.input_names if inputs is None else inputs
        ui = [self._index(self.input_names, s, "inputs") for s in inputs]
        outputs = self.output_names if outputs is None else outputs
        yi = [self._index(self.output_names, s, "outputs") for s in outputs]
        return LinearModel(self.A[np.ix_(si, si)], self.B[np.ix_(si, ui)], self.C[np.ix_(yi, si)],
                           self.D[np.ix_(yi, ui)], tuple(states), tuple(inputs), tuple(outputs),
                           self.z0[si], self.u0[ui], self.y0[yi])

    def entry(self, row: str, col: str) -> float:
        """∂(d row/dt)/∂col, with ``col`` a state or an input name."""
        i = self._index(self.state_names, row, "row")
        return self._entry(self.A, self.B, i, col)

    def output_entry(self, row: str, col: str) -> float:
        """∂(output ``row``)/∂col, with ``col`` a state or an input name: an entry of C or D."""
        i = self._index(self.output_names, row, "row")
        return self._entry(self.C, self.D, i, col)

    def _entry(self, by_state: np.ndarray, by_input: np.ndarray, i: int, col: str) -> float:
        if col in self.state_names:
            return float(by_state[i, self.state_names.index(col)])
        return float(by_input[i, self._index(self.input_names, col, "col")])

    @staticmethod
    def _index(names: Sequence[str], name: str, what: str) -> int:
        try:
            return list(names).index(name)
        except ValueError:
            raise SimConfigError(what, f"unknown name {name!r}; known: {', '.join(names)}") from None


def _evaluate(airframe: Airframe, packed: np.ndarray, z: np.ndarray, u: np.ndarray, wind: np.ndarray,
              outputs: Sequence[Output]) -> tuple[np.ndarray, np.ndarray]:
    """Reduced-state derivative and output values at ``(z, u)``."""
    x = from_euler_state(z)
    xdot = airframe.derivative(x, u, packed, wind)
    rates = euler_rates(z[6], z[7], x[P], x[P + 1], x[R])
    zdot = np.concatenate([xdot[:QW], rates, xdot[QZ + 1:]])
    point = OutputPoint(z, x, u, xdot, wind)
    return zdot, np.array([_value(out, point) for out in outputs])


def _value(out: Output, point: OutputPoint) -> float:
    try:
        return float(out.function(point))
    except (TypeError, ValueError) as exc:
        raise SimConfigError("outputs", f"output {out.name!r} did not give one number: {exc}") from None


def linearize(airframe: Airframe, params: Any, x0: np.ndarray, u0: np.ndarray,
              wind: np.ndarray | None = None, step: float = 1e-6,
              outputs: Sequence[OutputSpec] | None = None) -> LinearModel:
    """Jacobians of the airframe's dynamics and outputs at state ``x0`` and command ``u0``.

    Central differences in the reduced (Euler-angle) coordinates with a
    perturbation of ``step`` scaled by each coordinate's magnitude. ``outputs``
    are names from :func:`available_outputs` or :class:`Output` records (all the
    airframe's named outputs when omitted).

    Raises
    ------
    SimConfigError
        naming ``x0``, ``u0``, ``wind`` or ``step`` when malformed, or ``outputs``
        for an unknown or repeated name or an output not finite at the point.
    """
    packed = airframe.pack(params)
    x0 = _as_vector("x0", x0, airframe.n_states)
    u0 = _as_vector("u0", u0, airframe.n_inputs)
    wind = np.zeros(N_WIND) if wind is None else _as_vector("wind", wind, N_WIND)
    check_positive("step", step)
    chosen = _resolve_outputs(airframe, outputs)
    z0 = to_euler_state(x0)

    def evaluate(z=z0, u=u0):
        return _evaluate(airframe, packed, z, u, wind, chosen)

    _, y0 = evaluate()
    for out, value in zip(chosen, y0):
        if not math.isfinite(value):
            raise SimConfigError("outputs", f"output {out.name!r} is {value} at the operating point")
    nz, nu, ny = z0.size, u0.size, len(chosen)
    a, c = np.empty((nz, nz)), np.empty((ny, nz))
    b, d = np.empty((nz, nu)), np.empty((ny, nu))
    for base, jac_f, jac_y, perturb in ((z0, a, c, lambda v: evaluate(z=v)),
                                        (u0, b, d, lambda v: evaluate(u=v))):
        for j in range(base.size):
            plus, minus = base.copy(), base.copy()
            plus[j] += step * max(1.0, abs(base[j]))
            minus[j] -= step * max(1.0, abs(base[j]))
            width = plus[j] - minus[j]  # the step actually taken, after rounding
            (fp, yp), (fm, ym) = perturb(plus), perturb(minus)
            jac_f[:, j] = (fp - fm) / width
            jac_y[:, j] = (yp - ym) / width
    return LinearModel(a, b, c, d, euler_state_names(airframe), airframe.input_names,
                       tuple(out.name for out in chosen), z0, u0, y0)
