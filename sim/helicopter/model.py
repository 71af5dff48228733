"""Compiled equations of motion of the helicopter.

State: the 13 rigid-body states of :mod:`sim.rigid_body`, then the rotor
tip-path-plane flapping ``a_s`` (aft) and ``b_s`` (right) in rad, the yaw-gyro
feedback state ``r_fb``, then the four servos' positions (stick units) and
rates (1/s) in the order lat, lon, col, ped. Command: the four servo commands
in stick units −1…1.

Forces and moments are built so that the Jacobian at hover reproduces the
parameter set's stability derivatives exactly:

* main-rotor thrust ``T = k_θ(θ_col − θ_0) − m·Zw·w_a`` (tangent of a
  blade-element/momentum rotor at hover, see :func:`sim.helicopter.params.derived`)
  along the tip-path-plane normal ``(−sin a_s cos b_s, sin b_s, −cos a_s cos b_s)``,
  which gives ``Xas = −T/m`` and ``Ybs = +T/m``;
* rotor drag ``m·Xu·u_a``, ``m·Yv·v_a`` plus quadratic fuselage drag (zero slope at hover);
* hub and speed-stability moments ``Ixx(Lbs b_s + Las a_s + Lv v_a + Lu u_a)`` and
  ``Iyy(Mas a_s + Mbs b_s + Mu u_a + Mv v_a)``;
* yaw ``Izz(Nv v_a + Nr r) + arm·T_tr − Q_mr`` with tail thrust
  ``T_tr = k_tr(θ_tr − θ_tr0)``, ``k_tr = Nped·Izz/arm``, and rotor torque
  ``Q_mr = (κ|T_θ|^1.5/√(2ρA) + P_0)/Ω`` with ``T_θ = k_θ(θ_col − θ_0)`` the
  thrust the collective sets (so collective changes kick the yaw, heave
  velocity does not: the table's ``Nw`` is zero). The tail thrust also pushes the body to
  the left, which is what sets the ≈2.6° hover roll trim. ``Nv`` and ``Nr`` act
  as pure moments so that ``Yv`` stays the table's value;
* yaw gyro: ``θ_tr = tail_max·δped − g·(k_r r + k_fb r_fb)``, ``ṙ_fb = r − w_o r_fb``;
* flapping ``ȧ_s = −q − a_s/τ + Abs b_s + Alat δlat + Alon δlon`` and
  ``ḃ_s = −p − b_s/τ + Bas a_s + Blat δlat + Blon δlon`` on servo positions;
* servos ``δ̈ = ωn²(clip(u) − δ) − 2ζωn δ̇``; the linkage (what the rotor sees)
  is clipped to ±1 as a mechanical end-stop.

Aerodynamic terms use the air-relative body velocity, so wind acts on them.

Ground contact: four skid points at body ``(±gear_x, ±gear_y, gear_z)``. The
ground plane is where those points are when the vehicle stands level at
``pd = 0`` (``pd > 0`` is below ground; height above ground is ``−pd``). A
penetrating point gets a vertical spring-damper force N (never pulling) and a
friction ``−μN·tanh(c_t s/(μN))`` against its horizontal slip speed s: viscous
at small slip, Coulomb when sliding. Being stateless it cannot stick, so a
parked vehicle with an unbalanced rotor torque creeps slowly in yaw (about
1°/s at zero stick); balance it with pedal or keep the rotor thrust low.
Ground effect is not modelled; neither are rotor-speed dynamics (Ω is constant).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.helicopter.params import (
    I_ABS, I_ALAT, I_ALON, I_AREA_X, I_AREA_Y, I_AREA_Z, I_BAS, I_BLAT, I_BLON, I_COL_MAX,
    I_COL_MIN, I_GEAR_X, I_GEAR_Y, I_GEAR_Z, I_GROUND_C, I_GROUND_K, I_GROUND_MU, I_GYRO_FB,
    I_GYRO_RATE, I_GYRO_WASHOUT, I_INDUCED, I_IXX, I_IXZ, I_IYY, I_IZZ, I_LAS, I_LBS, I_LU,
    I_LV, I_MAS, I_MASS, I_MBS, I_MU, I_MV, I_NR, I_NV, I_PROFILE, I_RHO,
    I_ROTOR_SPEED, I_SERVO_WN, I_SERVO_ZETA, I_FRICTION_C, I_TAIL_ARM, I_TAIL_HEIGHT, I_TAIL_MAX,
    I_TAIL_SLOPE, I_TAIL_ZERO, I_TAU, I_THETA0, I_THRUST_SLOPE, I_XU, I_YAW_GYRO, I_YV, I_ZR,
    I_ZW,
)
from sim.rigid_body import (
    N_RIGID, P, PD, Q, QW, QZ, R, RIGID_STATE_NAMES, U, V, W, air_velocity_body,
    rigid_body_derivative,
)
from sim.integrate import rk4_into
from sim.rotations import quat_to_dcm

__all__ = [
    "A_S", "B_S", "R_FB", "SERVO_POS", "SERVO_RATE", "N_SERVOS", "N_STATES",
    "LAT", "LON", "COL", "PED", "N_INPUTS", "STICK_LIMIT",
    "SERVO_LAT", "SERVO_LON", "SERVO_COL", "SERVO_PED",
    "STATE_NAMES", "INPUT_NAMES", "derivative", "derivative_into", "servo_positions",
]

# Airframe states after the rigid body.
A_S = N_RIGID          # longitudinal flapping (rad, + aft)
B_S = N_RIGID + 1      # lateral flapping (rad, + right)
R_FB = N_RIGID + 2     # yaw-gyro feedback state (rad/s, a leaky integral of r)
N_SERVOS = 4
SERVO_POS = N_RIGID + 3             # first servo position (stick units)
SERVO_RATE = SERVO_POS + N_SERVOS   # first servo rate (1/s)
N_STATES = SERVO_RATE + N_SERVOS

# Inputs, and the servo channel of each (same order).
LAT, LON, COL, PED = 0, 1, 2, 3
N_INPUTS = 4
SERVO_LAT, SERVO_LON, SERVO_COL, SERVO_PED = (SERVO_POS + LAT, SERVO_POS + LON,
                                              SERVO_POS + COL, SERVO_POS + PED)
STICK_LIMIT = 1.0

INPUT_NAMES = ("lat", "lon", "col", "ped")
STATE_NAMES = (RIGID_STATE_NAMES + ("a_s", "b_s", "r_fb")
               + tuple(f"servo_{n}" for n in INPUT_NAMES)
               + tuple(f"servo_{n}_rate" for n in INPUT_NAMES))


@njit(cache=True)
def _clip(value, limit):
    return min(limit, max(-limit, value))


@njit(cache=True)
def servo_positions(x):
    """Linkage positions (stick units, clipped to ±1) of the four servos in ``x``."""
    out = np.empty(N_SERVOS)
    for k in range(N_SERVOS):
        out[k] = _clip(x[SERVO_POS + k], STICK_LIMIT)
    return out


@njit(cache=True)
def _ground_contact(x, p, force, moment):
    """Add the skid contact forces and moments (body axes) to ``force``/``moment``."""
    gx, gy, gz = p[I_GEAR_X], p[I_GEAR_Y], p[I_GEAR_Z]
    # No point can reach the ground while the CG is higher than this; the
    # rotation is only built past this test, so flight pays nothing for contact.
    if x[PD] + math.sqrt(gx * gx + gy * gy + gz * gz) - gz <= 0.0:
        return
    rot = quat_to_dcm(x[QW:QZ + 1])
    k = 0.25 * p[I_GROUND_K]
    c = 0.25 * p[I_GROUND_C]
    mu, ct = p[I_GROUND_MU], 0.25 * p[I_FRICTION_C]
    u, v, w = x[U], x[V], x[W]
    pr, qr, rr = x[P], x[Q], x[R]
    for i in range(4):
        rx = gx if i < 2 else -gx
        ry = gy if i % 2 == 0 else -gy
        rz = gz
        depth = x[PD] + rot[2, 0] * rx + rot[2, 1] * ry + rot[2, 2] * rz - gz
        if depth <= 0.0:
            continue
        # Inertial velocity of the contact point, body then NED.
        bx = u + qr * rz - rr * ry
        by = v + rr * rx - pr * rz
        bz = w + pr * ry - qr * rx
        vn = rot[0, 0] * bx + rot[0, 1] * by + rot[0, 2] * bz
        ve = rot[1, 0] * bx + rot[1, 1] * by + rot[1, 2] * bz
        vd = rot[2, 0] * bx + rot[2, 1] * by + rot[2, 2] * bz
        normal = max(0.0, k * depth + c * vd)  # the ground pushes, never pulls
        speed = math.sqrt(vn * vn + ve * ve)
        # Viscous slope ct at small slip, saturating smoothly at the Coulomb
        # limit μN: the slope does not grow with the normal force, so the
        # step-size limit does not depend on how hard the rotor pushes down.
        limit = mu * normal
        if limit <= 0.0:
            gain = 0.0
        elif speed * ct > 1e-9 * limit:
            gain = limit * math.tanh(ct * speed / limit) / speed
        else:
            gain = ct
        fn = -gain * vn
        fe = -gain * ve
        fd = -normal
        fbx = rot[0, 0] * fn + rot[1, 0] * fe + rot[2, 0] * fd
        fby = rot[0, 1] * fn + rot[1, 1] * fe + rot[2, 1] * fd
        fbz = rot[0, 2] * fn + rot[1, 2] * fe + rot[2, 2] * fd
        force[0] += fbx
        force[1] += fby
        force[2] += fbz
        moment[0] += ry * fbz - rz * fby
        moment[1] += rz * fbx - rx * fbz
        moment[2] += rx * fby - ry * fbx


@njit(cache=True)
def derivative_into(x, u, p, wind, out):
    """Time derivative of the helicopter state.

    Parameters
    ----------
    x : ndarray (N_STATES,)
        State (see the module docstring).
    u : ndarray (4,)
        Servo commands ``[lat, lon, col, ped]`` in stick units; clipped to ±1.
    p : ndarray
        ``sim.helicopter.params.pack(params)``.
    wind : ndarray (6,)
        NED wind then body-axis wind (m/s).

    out : ndarray (N_STATES,)
        Written with d/dt of every state; nothing is returned.
    """
    wn, zeta = p[I_SERVO_WN], p[I_SERVO_ZETA]
    for k in range(N_SERVOS):
        pos, rate = x[SERVO_POS + k], x[SERVO_RATE + k]
        out[SERVO_POS + k] = rate
        out[SERVO_RATE + k] = wn * wn * (_clip(u[k], STICK_LIMIT) - pos) - 2.0 * zeta * wn * rate
    d_lat = _clip(x[SERVO_LAT], STICK_LIMIT)
    d_lon = _clip(x[SERVO_LON], STICK_LIMIT)
    d_col = _clip(x[SERVO_COL], STICK_LIMIT)
    d_ped = _clip(x[SERVO_PED], STICK_LIMIT)

    m = p[I_MASS]
    ixx, iyy, izz = p[I_IXX], p[I_IYY], p[I_IZZ]
    rho = p[I_RHO]
    air = air_velocity_body(x, wind)
    ua, va, wa = air[0], air[1], air[2]
    pr, qr, rr = x[P], x[Q], x[R]
    a_s, b_s, r_fb = x[A_S], x[B_S], x[R_FB]

    # Main rotor: thrust along the tip-path-plane normal.
    theta_col = (0.5 * (p[I_COL_MAX] + p[I_COL_MIN])
                 + 0.5 * (p[I_COL_MAX] - p[I_COL_MIN]) * d_col)
    thrust = p[I_THRUST_SLOPE] * (theta_col - p[I_THETA0]) - m * p[I_ZW] * wa
    sa, ca = math.sin(a_s), math.cos(a_s)
    sb, cb = math.sin(b_s), math.cos(b_s)
    # Rotor torque from the thrust the collective asks for: the table has no yaw
    # response to heave velocity (Nw = 0), only to collective.
    blade_thrust = p[I_THRUST_SLOPE] * (theta_col - p[I_THETA0])
    torque = (p[I_INDUCED] * abs(blade_thrust) * math.sqrt(abs(blade_thrust))
              + p[I_PROFILE]) / p[I_ROTOR_SPEED]

    # Tail rotor, with the gyro taking pitch off in proportion to yaw rate.
    theta_tr = (p[I_TAIL_MAX] * d_ped
                - p[I_YAW_GYRO] * (p[I_GYRO_RATE] * rr + p[I_GYRO_FB] * r_fb))
    tail = p[I_TAIL_SLOPE] * (theta_tr - p[I_TAIL_ZERO])  # N, pushing the tail left

    force = np.empty(3)
    moment = np.empty(3)
    q_dyn = 0.5 * rho
    force[0] = (-thrust * sa * cb + m * p[I_XU] * ua
                - q_dyn * p[I_AREA_X] * abs(ua) * ua)
    force[1] = (thrust * sb + m * p[I_YV] * va - tail
                - q_dyn * p[I_AREA_Y] * abs(va) * va)
    force[2] = (-thrust * ca * cb + m * p[I_ZR] * rr
                - q_dyn * p[I_AREA_Z] * abs(wa) * wa)
    moment[0] = (ixx * (p[I_LBS] * b_s + p[I_LAS] * a_s + p[I_LV] * va + p[I_LU] * ua)
                 - p[I_TAIL_HEIGHT] * tail)
    moment[1] = iyy * (p[I_MAS] * a_s + p[I_MBS] * b_s + p[I_MU] * ua + p[I_MV] * va)
    moment[2] = izz * (p[I_NV] * va + p[I_NR] * rr) + p[I_TAIL_ARM] * tail - torque

    _ground_contact(x, p, force, moment)
    rigid_body_derivative(x, force, moment, m, ixx, iyy, izz, p[I_IXZ], out)

    tau = p[I_TAU]
    out[A_S] = -qr - a_s / tau + p[I_ABS] * b_s + p[I_ALAT] * d_lat + p[I_ALON] * d_lon
    out[B_S] = -pr - b_s / tau + p[I_BAS] * a_s + p[I_BLAT] * d_lat + p[I_BLON] * d_lon
    out[R_FB] = rr - p[I_GYRO_WASHOUT] * r_fb


@njit(cache=True)
def derivative(x, u, p, wind):
    """Time derivative of the state (allocating form of :func:`derivative_into`)."""
    out = np.empty(N_STATES)
    derivative_into(x, u, p, wind, out)
    return out


@njit(cache=True)
def advance(x, u, p, winds, dt, work):
    """RK4 steps of ``dt`` on ``x`` in place, one per row of ``winds`` (``work``: (5, nx)).

    The derivative is called by name, not passed in: a call from Python then types
    plain arrays only (handing a compiled function over costs more than a step), and
    the compiled code is cached on disk rather than compiled in every process.
    """
    for k in range(winds.shape[0]):
        rk4_into(derivative_into, x, u, p, winds[k], dt, work, x)
