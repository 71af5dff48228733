"""Nonlinear fixed-wing dynamics (Beard & McLain) as a compiled derivative.

State: the 13 rigid-body states of :mod:`sim.rigid_body` followed by the
actual surface deflections and throttle (first-order actuators). Input: the
commanded elevator, aileron, rudder (rad) and throttle (0..1).

Aerodynamics use the air-relative body velocity (so steady wind, gusts and
turbulence enter through ``wind``): lift with the stall blend σ(α) between the
linear lift curve and a flat plate, the polynomial drag polar, pitching moment,
and the lateral coefficients with roll/yaw-rate damping. Lift and drag act in
the stability frame and are rotated to body axes. Thrust follows Beard &
McLain's first-edition propeller model, along body x, with no propeller torque.

Ground contact: three spring-damper contact points (tricycle gear) on a flat
plane at ``ground_altitude``. Each point pushes back along the ground normal
with ``k·depth + c·depth_rate`` (never pulling), and its wheel resists motion
with rolling friction along and side friction across its rolling direction,
Coulomb friction blended to viscous below ``friction_speed`` so the model is
smooth at rest. The nose wheel steers with the rudder, turning the nose the
same way as the rudder's aerodynamic yaw moment. Outside the contact band the
ground model costs one comparison.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.fixedwing import params as _pi
from sim.rigid_body import N_RIGID, PD, QW, U, V, W, P, Q, R
from sim.rigid_body import air_velocity_body, rigid_body_derivative_xyz
from sim.integrate import rk4_into
from sim.rotations import dcm_elements

__all__ = [
    "DELTA_E", "DELTA_A", "DELTA_R", "DELTA_T", "N_STATES", "ACTUATOR_STATE_NAMES",
    "IN_ELEVATOR", "IN_AILERON", "IN_RUDDER", "IN_THROTTLE", "N_INPUTS", "INPUT_NAMES",
    "derivative", "derivative_into", "aero_coefficients", "thrust", "stall_blend",
]

# Actuator states follow the rigid body.
DELTA_E, DELTA_A, DELTA_R, DELTA_T = N_RIGID, N_RIGID + 1, N_RIGID + 2, N_RIGID + 3
N_STATES = N_RIGID + 4
ACTUATOR_STATE_NAMES = ("delta_e", "delta_a", "delta_r", "delta_t")
# Command vector.
IN_ELEVATOR, IN_AILERON, IN_RUDDER, IN_THROTTLE = 0, 1, 2, 3
N_INPUTS = 4
INPUT_NAMES = ("elevator", "aileron", "rudder", "throttle")

_MIN_AIRSPEED = 1.0e-3  # below this (m/s) the flow angles are undefined: take α = β = 0


@njit(cache=True)
def _clip(x, lo, hi):
    return min(max(x, lo), hi)


@njit(cache=True)
def stall_blend(alpha, m, alpha0):
    """σ(α): ≈ 0 on the linear lift curve, → 1 beyond ``±alpha0`` (stalled)."""
    a = math.exp(-m * (alpha - alpha0))
    b = math.exp(m * (alpha + alpha0))
    return (1.0 + a + b) / ((1.0 + a) * (1.0 + b))


@njit(cache=True)
def thrust(p, airspeed, throttle):
    """Propeller thrust (N) along body x at ``airspeed`` (m/s) and ``throttle`` (0..1).

    ``½ ρ S_prop C_prop ((k_motor δt)² − Va²)``: the momentum change between the
    propeller's exit speed ``k_motor δt`` and the free stream. It turns negative
    (windmilling drag) when the exit speed is below the airspeed.
    """
    exit_speed = p[_pi.I_KMOTOR] * throttle
    return 0.5 * p[_pi.I_RHO] * p[_pi.I_SPROP] * p[_pi.I_CPROP] * (exit_speed * exit_speed - airspeed * airspeed)


@njit(cache=True)
def aero_coefficients(p, alpha):
    """Lift and drag coefficients ``(CL, CD)`` of the wing at ``alpha`` (no rate/control terms)."""
    sigma = stall_blend(alpha, p[_pi.I_STALL_M], p[_pi.I_ALPHA0])
    linear = p[_pi.I_CL0] + p[_pi.I_CLA] * alpha
    sa, ca = math.sin(alpha), math.cos(alpha)
    flat_plate = 2.0 * math.copysign(1.0, alpha) * sa * sa * ca
    cl = (1.0 - sigma) * linear + sigma * flat_plate
    aspect = p[_pi.I_B] * p[_pi.I_B] / p[_pi.I_S]
    cd = p[_pi.I_CDP] + linear * linear / (math.pi * p[_pi.I_E] * aspect)
    return cl, cd


@njit(cache=True)
def _actuator_rate(state, command, lo, hi, tau, rate):
    # First-order lag towards the command clipped to the travel, then rate-limited;
    # the target is inside the travel, so the deflection never leaves it.
    return _clip((_clip(command, lo, hi) - state) / tau, -rate, rate)


@njit(cache=True)
def _ground_contact(x, p, fx, fy, fz, mx, my, mz, delta_r):
    """``(fx, fy, fz, mx, my, mz)`` plus the gear's contact forces and moments (body axes).

    Scalars in and out, so the derivative allocates nothing per call.
    """
    gear_z = p[_pi.I_GEAR_Z]
    nose_x, main_x, main_y = p[_pi.I_NOSE_X], p[_pi.I_MAIN_X], p[_pi.I_MAIN_Y]
    ground_pd = -p[_pi.I_GROUND]
    # No contact point is farther than `reach` from the centre of mass: skip the
    # rest while the whole vehicle is clear of the ground.
    reach = math.sqrt(max(nose_x * nose_x, main_x * main_x + main_y * main_y) + gear_z * gear_z)
    if x[PD] + reach < ground_pd:
        return fx, fy, fz, mx, my, mz
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = dcm_elements(x, QW)
    k, c = p[_pi.I_GEAR_K], p[_pi.I_GEAR_C]
    mu_roll, mu_side, v_eps = p[_pi.I_MU_ROLL], p[_pi.I_MU_SIDE], p[_pi.I_V_FRICTION]
    # The pedals turn the nose wheel the way the rudder yaws the aircraft. Positive δr
    # yaws the nose left (C_nδr < 0), so the wheel turns left: a negative angle about
    # body z. (Taking +δr as +angle had the wheel fight the rudder, and on the ground
    # roll, where the wheel dominates, turned every heading correction into a veer.)
    steer = -p[_pi.I_NOSE_STEER] * delta_r
    u, v, w, pr, qr, rr = x[U], x[V], x[W], x[P], x[Q], x[R]
    for i in range(3):
        if i == 0:
            bx, by, angle = nose_x, 0.0, steer
        elif i == 1:
            bx, by, angle = main_x, main_y, 0.0
        else:
            bx, by, angle = main_x, -main_y, 0.0
        bz = gear_z
        depth = x[PD] + r20 * bx + r21 * by + r22 * bz - ground_pd
        if depth <= 0.0:
            continue
        # Velocity of the contact point: body velocity + ω × r, rotated to NED.
        vbx = u + qr * bz - rr * by
        vby = v + rr * bx - pr * bz
        vbz = w + pr * by - qr * bx
        vn = r00 * vbx + r01 * vby + r02 * vbz
        ve = r10 * vbx + r11 * vby + r12 * vbz
        vd = r20 * vbx + r21 * vby + r22 * vbz
        normal = k * depth + c * vd
        if normal <= 0.0:
            continue
        # Rolling direction: the wheel's heading (body x turned by the steering
        # angle) projected on the ground.
        ca, sa = math.cos(angle), math.sin(angle)
        fn = r00 * ca + r01 * sa
        fe = r10 * ca + r11 * sa
        norm = math.sqrt(fn * fn + fe * fe)
        if norm < 1.0e-9:  # wheel pointing straight down: no rolling direction
            fn, fe = 1.0, 0.0
        else:
            fn, fe = fn / norm, fe / norm
        v_long = vn * fn + ve * fe
        v_lat = -vn * fe + ve * fn
        f_long = -mu_roll * normal * v_long / math.sqrt(v_long * v_long + v_eps * v_eps)
        f_lat = -mu_side * normal * v_lat / math.sqrt(v_lat * v_lat + v_eps * v_eps)
        f_n = f_long * fn - f_lat * fe
        f_e = f_long * fe + f_lat * fn
        f_d = -normal
        # NED force → body axes (transpose of the rotation).
        fbx = r00 * f_n + r10 * f_e + r20 * f_d
        fby = r01 * f_n + r11 * f_e + r21 * f_d
        fbz = r02 * f_n + r12 * f_e + r22 * f_d
        fx += fbx
        fy += fby
        fz += fbz
        mx += by * fbz - bz * fby
        my += bz * fbx - bx * fbz
        mz += bx * fby - by * fbx
    return fx, fy, fz, mx, my, mz


@njit(cache=True)
def derivative_into(x, u, p, wind, out):
    """Time derivative of the fixed-wing state.

    Parameters
    ----------
    x : ndarray, shape (17,)
        ``pn pe pd u v w qw qx qy qz p q r delta_e delta_a delta_r delta_t``.
    u : ndarray, shape (4,)
        Commands ``elevator aileron rudder`` (rad) and ``throttle`` (0..1).
    p : ndarray
        Packed parameters (:func:`sim.fixedwing.params.pack`).
    wind : ndarray, shape (6,)
        NED wind then body-axis wind (m/s).

    out : ndarray (N_STATES,)
        Written with d/dt of every state; nothing is returned.
    """
    max_e, max_a, max_r = p[_pi.I_MAX_E], p[_pi.I_MAX_A], p[_pi.I_MAX_R]
    # Deflections are read through the travel limits so a state set from outside
    # cannot produce forces beyond them.
    de = _clip(x[DELTA_E], -max_e, max_e)
    da = _clip(x[DELTA_A], -max_a, max_a)
    dr = _clip(x[DELTA_R], -max_r, max_r)
    dt = _clip(x[DELTA_T], 0.0, 1.0)

    air = air_velocity_body(x, wind)
    ur, vr, wr = air[0], air[1], air[2]
    va = math.sqrt(ur * ur + vr * vr + wr * wr)
    if va > _MIN_AIRSPEED:
        alpha = math.atan2(wr, ur)
        beta = math.asin(_clip(vr / va, -1.0, 1.0))
    else:
        alpha = 0.0
        beta = 0.0
    rho, s, b, c = p[_pi.I_RHO], p[_pi.I_S], p[_pi.I_B], p[_pi.I_C]
    qbar_s = 0.5 * rho * va * va * s
    # q̄S/(2Va) for the rate terms (c q/(2Va), b p/(2Va)), written so it stays finite at Va = 0.
    qbar_s_2va = 0.25 * rho * va * s
    pr, qr, rr = x[P], x[Q], x[R]

    cl, cd = aero_coefficients(p, alpha)
    lift = qbar_s * (cl + p[_pi.I_CLDE] * de) + qbar_s_2va * p[_pi.I_CLQ] * c * qr
    drag = qbar_s * (cd + p[_pi.I_CDDE] * de) + qbar_s_2va * p[_pi.I_CDQ] * c * qr
    side = (qbar_s * (p[_pi.I_CY0] + p[_pi.I_CYB] * beta + p[_pi.I_CYDA] * da + p[_pi.I_CYDR] * dr)
            + qbar_s_2va * (p[_pi.I_CYP] * b * pr + p[_pi.I_CYR] * b * rr))
    roll = (qbar_s * b * (p[_pi.I_CL_0] + p[_pi.I_CL_B] * beta + p[_pi.I_CL_DA] * da + p[_pi.I_CL_DR] * dr)
            + qbar_s_2va * b * (p[_pi.I_CL_P] * b * pr + p[_pi.I_CL_R] * b * rr))
    pitch = (qbar_s * c * (p[_pi.I_CM0] + p[_pi.I_CMA] * alpha + p[_pi.I_CMDE] * de)
             + qbar_s_2va * c * p[_pi.I_CMQ] * c * qr)
    yaw = (qbar_s * b * (p[_pi.I_CN0] + p[_pi.I_CNB] * beta + p[_pi.I_CNDA] * da + p[_pi.I_CNDR] * dr)
           + qbar_s_2va * b * (p[_pi.I_CNP] * b * pr + p[_pi.I_CNR] * b * rr))

    # Lift and drag act in the stability frame: rotate by α into body axes.
    sa, ca = math.sin(alpha), math.cos(alpha)
    fx, fy, fz, mx, my, mz = _ground_contact(
        x, p, -drag * ca + lift * sa + thrust(p, va, dt), side, -drag * sa - lift * ca,
        roll, pitch, yaw, dr)

    rigid_body_derivative_xyz(x, fx, fy, fz, mx, my, mz, p[_pi.I_MASS], p[_pi.I_JX],
                              p[_pi.I_JY], p[_pi.I_JZ], p[_pi.I_JXZ], out)
    out[DELTA_E] = _actuator_rate(x[DELTA_E], u[IN_ELEVATOR], -max_e, max_e,
                                  p[_pi.I_TAU_E], p[_pi.I_RATE_E])
    out[DELTA_A] = _actuator_rate(x[DELTA_A], u[IN_AILERON], -max_a, max_a,
                                  p[_pi.I_TAU_A], p[_pi.I_RATE_A])
    out[DELTA_R] = _actuator_rate(x[DELTA_R], u[IN_RUDDER], -max_r, max_r,
                                  p[_pi.I_TAU_R], p[_pi.I_RATE_R])
    out[DELTA_T] = _actuator_rate(x[DELTA_T], u[IN_THROTTLE], 0.0, 1.0,
                                  p[_pi.I_TAU_T], p[_pi.I_RATE_T])


@njit(cache=True)
def derivative(x, u, p, wind):
    """Time derivative of the state (allocating form of :func:`derivative_into`)."""
    out = np.empty(N_STATES)
    derivative_into(x, u, p, wind, out)
    return out


@njit(cache=True)
def advance(x, u, p, winds, dt, work):
    """The plane's twin of `sim.helicopter.model.advance` (why it is per airframe: there)."""
    for k in range(winds.shape[0]):
        rk4_into(derivative_into, x, u, p, winds[k], dt, work, x)
