"""Trim (steady flight) and resting states of the fixed-wing airframe.

:func:`trim_level` finds wings-level, constant-speed flight along a straight
flight path; :func:`trim_turn` a level coordinated turn; :func:`ground_state`
the vehicle at rest on its gear. All work in still air.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import root

from sim.errors import SimConfigError
from sim.fixedwing.model import (
    DELTA_A, DELTA_E, DELTA_R, DELTA_T, IN_AILERON, IN_ELEVATOR, IN_RUDDER, IN_THROTTLE,
    N_INPUTS, N_STATES, derivative,
)
from sim.fixedwing.params import FixedWingParams, pack
from sim.rigid_body import GRAVITY, N_RIGID, P, PD, PE, PN, Q, QW, QZ, R, U, V, W
from sim.rotations import euler_to_quat, quat_to_dcm
from sim.validation import check_finite, check_positive

__all__ = ["Trim", "trim_level", "trim_turn", "ground_state", "TRIM_TOLERANCE"]

TRIM_TOLERANCE = 1.0e-6  # largest acceptable acceleration residual (SI units)
_NO_WIND = np.zeros(6)
# Derivative entries that must vanish in steady flight: body accelerations,
# angular accelerations and actuator rates (position and attitude move on).
_STEADY = np.r_[U:W + 1, P:R + 1, N_RIGID:N_STATES]


@dataclass(frozen=True)
class Trim:
    """A steady flight condition.

    Attributes
    ----------
    state : ndarray, shape (17,)
        Full state (actuators at their commanded positions).
    command : ndarray, shape (4,)
        ``elevator aileron rudder`` (rad) and ``throttle`` (0..1).
    airspeed, alpha, beta : float
        m/s and rad.
    roll, pitch, heading : float
        3-2-1 Euler angles (rad).
    flight_path : float
        Climb angle γ (rad, up positive).
    turn_rate : float
        Heading rate (rad/s, right positive).
    residual : float
        Largest |acceleration| left in the steady entries of ``f(x, u)``.
    """

    state: np.ndarray
    command: np.ndarray
    airspeed: float
    alpha: float
    beta: float
    roll: float
    pitch: float
    heading: float
    flight_path: float
    turn_rate: float
    residual: float


def _state(north, east, altitude, roll, pitch, heading, alpha, beta, airspeed,
           rates, command):
    x = np.zeros(N_STATES)
    x[PN], x[PE], x[PD] = north, east, -altitude
    x[U] = airspeed * math.cos(alpha) * math.cos(beta)
    x[V] = airspeed * math.sin(beta)
    x[W] = airspeed * math.sin(alpha) * math.cos(beta)
    x[QW:QZ + 1] = euler_to_quat(roll, pitch, heading)
    x[P:R + 1] = rates
    x[DELTA_E], x[DELTA_A], x[DELTA_R], x[DELTA_T] = (
        command[IN_ELEVATOR], command[IN_AILERON], command[IN_RUDDER], command[IN_THROTTLE])
    return x


def _check_inputs(airspeed, altitude, heading):
    check_positive("airspeed", airspeed)
    check_finite("altitude", altitude)
    check_finite("heading", heading)


def _guess(params: FixedWingParams, airspeed: float, load: float):
    """Linear-aerodynamics estimate of α, δe for lift = ``load`` × weight."""
    qbar_s = 0.5 * params.rho * airspeed ** 2 * params.wing_area
    cl = load * params.mass * GRAVITY / qbar_s
    alpha = (cl - params.c_l_0) / params.c_l_alpha
    delta_e = -(params.c_m_0 + params.c_m_alpha * alpha) / params.c_m_delta_e
    return alpha, delta_e


def _finish(params, packed, x, u, airspeed, alpha, beta, roll, pitch, heading, gamma, turn_rate):
    # Judged by the residual: hybr may report "no further progress" at machine precision.
    residual = float(np.max(np.abs(derivative(x, u, packed, _NO_WIND)[_STEADY])))
    if not np.isfinite(residual) or residual > TRIM_TOLERANCE:
        raise SimConfigError("airspeed", f"no trim found at {airspeed!r} m/s (residual {residual:.3g})")
    limits = {IN_ELEVATOR: params.max_elevator, IN_AILERON: params.max_aileron,
              IN_RUDDER: params.max_rudder}
    for i, lim in limits.items():
        if abs(u[i]) > lim:
            raise SimConfigError("airspeed", f"trim at {airspeed!r} m/s needs a deflection of "
                                 f"{u[i]:.3f} rad, beyond ±{lim} rad")
    if not 0.0 <= u[IN_THROTTLE] <= 1.0:
        raise SimConfigError("airspeed", f"trim at {airspeed!r} m/s needs throttle "
                             f"{u[IN_THROTTLE]:.3f}, beyond 0..1")
    return Trim(x, u, float(airspeed), float(alpha), float(beta), float(roll), float(pitch),
                float(heading), float(gamma), float(turn_rate), residual)


def trim_level(params: FixedWingParams | None = None, airspeed: float = 25.0,
               altitude: float = 100.0, heading: float = 0.0, flight_path: float = 0.0,
               north: float = 0.0, east: float = 0.0) -> Trim:
    """Wings-level steady flight at ``airspeed`` along a straight path.

    Unknowns α, δe and δt make u̇, ẇ, q̇ vanish with β = 0, roll = 0,
    δa = δr = 0 and pitch = α + ``flight_path``.

    Parameters
    ----------
    params : FixedWingParams, optional
        Default: the Aerosonde set.
    airspeed : float
        m/s.
    altitude : float
        m above the NED origin (``pd = -altitude``).
    heading : float
        rad from north.
    flight_path : float
        Climb angle γ (rad).
    north, east : float
        Position (m).

    Returns
    -------
    Trim

    Raises
    ------
    SimConfigError
        for bad arguments or parameters, or if no trim exists within the
        actuator limits (named ``airspeed``).
    """
    params = FixedWingParams() if params is None else params
    packed = pack(params)
    _check_inputs(airspeed, altitude, heading)
    check_finite("flight_path", flight_path)

    def build(z):
        alpha, delta_e, throttle = z
        u = np.array([delta_e, 0.0, 0.0, throttle])
        x = _state(north, east, altitude, 0.0, alpha + flight_path, heading, alpha, 0.0,
                   airspeed, (0.0, 0.0, 0.0), u)
        return x, u

    def residual(z):
        x, u = build(z)
        xdot = derivative(x, u, packed, _NO_WIND)
        return [xdot[U], xdot[W], xdot[Q]]

    alpha0, de0 = _guess(params, airspeed, math.cos(flight_path))
    sol = root(residual, [alpha0, de0, 0.5], method="hybr", options={"xtol": 1e-13})
    x, u = build(sol.x)
    return _finish(params, packed, x, u, airspeed, sol.x[0], 0.0, 0.0, sol.x[0] + flight_path,
                   heading, flight_path, 0.0)


def trim_turn(params: FixedWingParams | None = None, airspeed: float = 25.0,
              turn_rate: float = 0.1, altitude: float = 100.0, heading: float = 0.0,
              north: float = 0.0, east: float = 0.0) -> Trim:
    """Level coordinated turn at ``airspeed`` and heading rate ``turn_rate`` (rad/s, right positive).

    Unknowns α, β, roll, pitch, δe, δa, δr, δt make the body accelerations and
    angular accelerations vanish with no climb and zero aerodynamic side force
    (coordinated: the lateral specific force is zero).

    Returns
    -------
    Trim
        ``state`` is the condition at ``heading``; attitude and position move on.

    Raises
    ------
    SimConfigError
        for bad arguments or if no trim exists within the actuator limits.
    """
    params = FixedWingParams() if params is None else params
    packed = pack(params)
    _check_inputs(airspeed, altitude, heading)
    check_finite("turn_rate", turn_rate)

    def build(z):
        alpha, beta, roll, pitch, de, da, dr, dt = z
        u = np.array([de, da, dr, dt])
        rates = turn_rate * np.array([-math.sin(pitch), math.sin(roll) * math.cos(pitch),
                                      math.cos(roll) * math.cos(pitch)])
        x = _state(north, east, altitude, roll, pitch, heading, alpha, beta, airspeed, rates, u)
        return x, u

    def residual(z):
        x, u = build(z)
        xdot = derivative(x, u, packed, _NO_WIND)
        rot = quat_to_dcm(x[QW:QZ + 1])
        # Lateral specific force = v̇ − (p w − r u) − g_y; zero when coordinated.
        side = xdot[V] - (x[P] * x[W] - x[R] * x[U]) - rot[2, 1] * GRAVITY
        return [xdot[U], xdot[V], xdot[W], xdot[P], xdot[Q], xdot[R], xdot[PD], side]

    roll0 = math.atan(airspeed * turn_rate / GRAVITY)
    alpha0, de0 = _guess(params, airspeed, 1.0 / math.cos(roll0))
    z0 = [alpha0, 0.0, roll0, alpha0, de0, 0.0, 0.0, 0.5]
    sol = root(residual, z0, method="hybr", options={"xtol": 1e-13})
    x, u = build(sol.x)
    alpha, beta, roll, pitch = sol.x[:4]
    return _finish(params, packed, x, u, airspeed, alpha, beta, roll, pitch, heading, 0.0,
                   turn_rate)


def ground_state(params: FixedWingParams | None = None, heading: float = 0.0,
                 north: float = 0.0, east: float = 0.0) -> np.ndarray:
    """The vehicle at rest on its gear: throttle 0, surfaces neutral, no motion.

    Height and pitch are solved so the gear springs carry the weight with no
    pitching moment.

    Returns
    -------
    ndarray, shape (17,)
    """
    params = FixedWingParams() if params is None else params
    packed = pack(params)
    check_finite("heading", heading)
    u = np.zeros(N_INPUTS)

    def build(z):
        x = np.zeros(N_STATES)
        x[PN], x[PE], x[PD] = north, east, z[0]
        x[QW:QZ + 1] = euler_to_quat(0.0, z[1], heading)
        return x

    def residual(z):
        xdot = derivative(build(z), u, packed, _NO_WIND)
        return [xdot[W], xdot[Q]]

    # Start from every wheel pressed in by a third of the weight.
    sag = params.mass * GRAVITY / (3.0 * params.gear_stiffness)
    z0 = [-params.ground_altitude - params.gear_z + sag, 0.0]
    sol = root(residual, z0, method="hybr", options={"xtol": 1e-13})
    x = build(sol.x)
    # Judged by the residual: hybr may report "no further progress" at machine precision.
    if not np.max(np.abs(derivative(x, u, packed, _NO_WIND)[_STEADY])) <= TRIM_TOLERANCE:
        raise SimConfigError("gear_stiffness", "no resting state found on the gear")
    return x
