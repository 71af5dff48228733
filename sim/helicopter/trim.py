"""Trim of the helicopter: steady hover and steady flight at a body velocity.

Unknowns are roll, pitch, the four servo positions and the flapping angles;
the equations are zero body accelerations (translational, rotational,
flapping). Servos sit at their commands and the gyro state at its steady
value, so the whole state derivative (apart from position and, in a turn,
heading) is zero.

``FLIGHT_CONDITIONS`` holds the thesis' Table 4.1 trim points (measured on
the real BabyLion). :func:`trim_flight` trims *this* model at those body
velocities; its trim attitude and controls differ from the measured ones
(the truth model is derived from physics, and the real aircraft's sticks
carry mechanical trim offsets), which is expected.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from sim.errors import SimConfigError, SimError
from sim.helicopter.model import (
    A_S, B_S, COL, N_INPUTS, N_STATES, PED, R_FB, SERVO_POS, SERVO_RATE, STICK_LIMIT, derivative,
)
from sim.helicopter.params import HelicopterParams, collective_pitch, derived, pack, tail_pitch
from sim.rigid_body import P, PD, PE, PN, Q, QW, QZ, R, U, V, W
from sim.rotations import euler_to_quat

__all__ = ["FlightCondition", "FLIGHT_CONDITIONS", "TrimResult", "TrimError",
           "trim_hover", "trim_flight", "TRIM_TOLERANCE"]

TRIM_TOLERANCE = 1e-6  # largest acceptable residual acceleration (SI units)

# Derivative entries that must vanish in trim: everything but position and attitude.
_RESIDUAL_ROWS = np.array([U, V, W, P, Q, R, A_S, B_S])
_CHECK_ROWS = np.concatenate([_RESIDUAL_ROWS, [R_FB], np.arange(SERVO_POS, N_STATES)])


@dataclass(frozen=True)
class FlightCondition:
    """One measured trim point of Table 4.1 (body axes, SI units, sticks −1…1)."""

    name: str
    velocity_body: tuple[float, float, float]
    rates_body: tuple[float, float, float]
    roll: float
    pitch: float
    command: tuple[float, float, float, float]


def _row(name, u0, v0, w0, p0, q0, r0, phi0, theta0, lat0, lon0, col0, ped0):
    return FlightCondition(name, (u0, v0, w0), (p0, q0, r0), phi0, theta0, (lat0, lon0, col0, ped0))


FLIGHT_CONDITIONS: dict[str, FlightCondition] = {c.name: c for c in (
    _row("hover", 0.0330, -0.0350, 0.0840, -0.0004, -0.0002, -0.0008, 0.0630, -0.005,
         -0.0070, 0.0190, -0.2879, 0.0030),
    _row("forward", 1.0500, -0.2700, 0.3720, -0.0031, 0.0021, 0.0005, 0.0450, -0.1250,
         0.0025, 0.0678, -0.2762, 0.0065),
    _row("backward", -0.9367, -0.0875, 0.1200, 0.0021, 0.0034, -0.0009, 0.0710, -0.0844,
         -0.0121, 0.0221, -0.2810, 0.0005),
    _row("heave", 0.1619, -0.2006, -1.1220, 0.0101, 0.0020, 0.0045, 0.0880, -0.0204,
         0.0367, 0.0227, -0.3275, 0.0007),
    _row("sideslip", 0.1976, 1.3044, -0.3056, -0.0093, -0.0003, -0.0164, 0.0962, 0.0087,
         0.0127, 0.0310, -0.2234, -0.0037),
)}


class TrimError(SimError):
    """The trim solver found no steady state inside the control limits."""


@dataclass(frozen=True)
class TrimResult:
    """A trimmed operating point.

    Attributes
    ----------
    state : ndarray (N_STATES,)
        Full state (quaternion attitude, servos at their commands).
    command : ndarray (4,)
        Servo commands ``[lat, lon, col, ped]`` (stick units).
    residual : float
        Largest remaining state acceleration (SI units).
    roll, pitch : float
        Trim Euler angles (rad).
    collective_pitch, tail_pitch : float
        Main- and tail-rotor blade pitch at trim (rad).
    condition : str
        Name of the flight condition (``"custom"`` for a velocity).
    """

    state: np.ndarray
    command: np.ndarray
    residual: float
    roll: float
    pitch: float
    collective_pitch: float
    tail_pitch: float
    condition: str


def _vector(name: str, value, size: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise SimConfigError(name, f"expected {size} finite numbers, got {value!r}")
    return arr


def _state(z, velocity, position, yaw, turn_rate, washout):
    roll, pitch = z[0], z[1]
    x = np.zeros(N_STATES)
    x[PN], x[PE], x[PD] = position
    x[U], x[V], x[W] = velocity
    x[QW:QZ + 1] = euler_to_quat(roll, pitch, yaw)
    # Body rates of a steady turn at yaw rate turn_rate (zero in straight flight).
    x[P] = -turn_rate * np.sin(pitch)
    x[Q] = turn_rate * np.sin(roll) * np.cos(pitch)
    x[R] = turn_rate * np.cos(roll) * np.cos(pitch)
    x[R_FB] = x[R] / washout if washout > 0.0 else 0.0
    x[SERVO_POS:SERVO_POS + N_INPUTS] = z[2:6]
    x[SERVO_RATE:SERVO_RATE + N_INPUTS] = 0.0
    x[A_S], x[B_S] = z[6], z[7]
    return x


def trim_flight(params: HelicopterParams | None = None, velocity_body=None, *,
                condition: str | None = None, position=(0.0, 0.0, -10.0), yaw: float = 0.0,
                turn_rate: float = 0.0, wind=None, tol: float = TRIM_TOLERANCE) -> TrimResult:
    """Trim at a body-axis velocity, or at a named Table 4.1 condition.

    Parameters
    ----------
    params : HelicopterParams, optional
        Default parameter set if omitted.
    velocity_body : sequence of 3 floats, optional
        Body-axis ground velocity ``(u, v, w)`` (m/s).
    condition : str, optional
        A key of ``FLIGHT_CONDITIONS``; its body velocity is used. Give either
        this or ``velocity_body``.
    position : sequence of 3 floats
        NED position of the trim state (m); default 10 m up, clear of the ground.
    yaw : float
        Heading of the trim state (rad).
    turn_rate : float
        Steady yaw rate (rad/s) for a turning trim; 0 for straight flight.
    wind : sequence of 6 floats, optional
        Wind (NED then body, m/s) the trim is computed in.
    tol : float
        Largest acceptable residual acceleration.

    Returns
    -------
    TrimResult

    Raises
    ------
    SimConfigError
        for invalid parameters or arguments.
    TrimError
        if no trim within the stick limits reaches ``tol``.
    """
    params = HelicopterParams() if params is None else params
    packed = pack(params)
    if (condition is None) == (velocity_body is None):
        raise SimConfigError("condition", "give exactly one of velocity_body or condition")
    if condition is not None:
        if condition not in FLIGHT_CONDITIONS:
            raise SimConfigError("condition", f"unknown {condition!r}; known: {', '.join(FLIGHT_CONDITIONS)}")
        velocity = np.array(FLIGHT_CONDITIONS[condition].velocity_body)
    else:
        velocity = _vector("velocity_body", velocity_body, 3)
        condition = "custom"
    position = _vector("position", position, 3)
    yaw = float(_vector("yaw", [yaw], 1)[0])
    turn_rate = float(_vector("turn_rate", [turn_rate], 1)[0])
    wind = np.zeros(6) if wind is None else _vector("wind", wind, 6)
    if turn_rate != 0.0 and params.gyro_washout == 0.0 and params.yaw_gyro != 0.0:
        raise SimConfigError("gyro_washout", "a turning trim needs gyro_washout > 0 (the gyro state would grow)")

    d = derived(params)
    mid = 0.5 * (params.collective_max + params.collective_min)
    half = 0.5 * (params.collective_max - params.collective_min)
    z0 = np.zeros(8)
    z0[2 + COL] = np.clip((d.hover_collective - mid) / half, -STICK_LIMIT, STICK_LIMIT)
    z0[2 + PED] = np.clip(d.hover_tail_pitch / params.tail_pitch_max, -STICK_LIMIT, STICK_LIMIT)
    washout = params.gyro_washout

    def residual(z):
        x = _state(z, velocity, position, yaw, turn_rate, washout)
        return derivative(x, z[2:6], packed, wind)[_RESIDUAL_ROWS]

    sol = least_squares(residual, z0, method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14)
    z = sol.x
    command = z[2:6].copy()
    if np.any(np.abs(command) > STICK_LIMIT):
        raise TrimError(f"trim at {condition} needs sticks {command.round(3).tolist()} beyond ±{STICK_LIMIT}")
    x = _state(z, velocity, position, yaw, turn_rate, washout)
    res = float(np.max(np.abs(derivative(x, command, packed, wind)[_CHECK_ROWS])))
    if not res < tol:
        raise TrimError(f"trim at {condition} did not converge: residual {res:.3g} > {tol:.3g}")
    return TrimResult(state=x, command=command, residual=res, roll=float(z[0]), pitch=float(z[1]),
                      collective_pitch=collective_pitch(params, command[COL]),
                      tail_pitch=tail_pitch(params, command[PED]), condition=condition)


def trim_hover(params: HelicopterParams | None = None, *, position=(0.0, 0.0, -10.0),
               yaw: float = 0.0, wind=None, tol: float = TRIM_TOLERANCE) -> TrimResult:
    """Trim in hover (zero ground velocity); see :func:`trim_flight`."""
    result = trim_flight(params, velocity_body=(0.0, 0.0, 0.0), position=position, yaw=yaw,
                         wind=wind, tol=tol)
    return dataclasses.replace(result, condition="hover")
