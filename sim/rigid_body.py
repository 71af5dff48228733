"""Six-degree-of-freedom rigid body: state layout and equations of motion.

The first 13 entries of every airframe's state vector are the rigid body's:
NED position (m), body velocity (m/s), attitude quaternion (body to NED) and
body rates (rad/s). Airframes append their own states (rotor, actuators) after
:data:`N_RIGID`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from sim.rotations import dcm_elements

__all__ = [
    "PN", "PE", "PD", "U", "V", "W", "QW", "QX", "QY", "QZ", "P", "Q", "R",
    "N_RIGID", "RIGID_STATE_NAMES", "GRAVITY", "rigid_body_derivative", "rigid_body_derivative_xyz",
    "air_velocity_body",
]

PN, PE, PD = 0, 1, 2
U, V, W = 3, 4, 5
QW, QX, QY, QZ = 6, 7, 8, 9
P, Q, R = 10, 11, 12
N_RIGID = 13
RIGID_STATE_NAMES = ("pn", "pe", "pd", "u", "v", "w", "qw", "qx", "qy", "qz", "p", "q", "r")
GRAVITY = 9.81  # m/s², the value the reference derivatives were computed with


@njit(cache=True)
def air_velocity_body(x, wind):
    """Body-axis velocity relative to the air.

    ``wind[0:3]`` is the wind in NED (steady wind, gusts in earth axes) and
    ``wind[3:6]`` a wind already in body axes (turbulence, body-axis gusts).
    Returns a tuple ``(u, v, w)`` (m/s) so the hot path allocates nothing.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = dcm_elements(x, QW)
    wn, we, wd = wind[0], wind[1], wind[2]
    return (x[U] - (r00 * wn + r10 * we + r20 * wd) - wind[3],
            x[V] - (r01 * wn + r11 * we + r21 * wd) - wind[4],
            x[W] - (r02 * wn + r12 * we + r22 * wd) - wind[5])


@njit(cache=True)
def rigid_body_derivative(x, force_body, moment_body, mass, jx, jy, jz, jxz, out):
    """Write d/dt of the 13 rigid-body states into ``out[0:13]``.

    ``force_body`` excludes gravity, which is added here. The inertia tensor is
    ``[[jx, 0, -jxz], [0, jy, 0], [-jxz, 0, jz]]`` (kg·m²).
    """
    rigid_body_derivative_xyz(x, force_body[0], force_body[1], force_body[2],
                              moment_body[0], moment_body[1], moment_body[2],
                              mass, jx, jy, jz, jxz, out)


@njit(cache=True)
def rigid_body_derivative_xyz(x, fx, fy, fz, mx_body, my_body, mz_body, mass, jx, jy, jz, jxz, out):
    """:func:`rigid_body_derivative` with force and moment as scalars (body axes).

    The airframe derivatives run four times per RK4 step for every vehicle: passing
    six floats instead of two fresh 3-vectors keeps the heap out of that loop.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = dcm_elements(x, QW)
    u, v, w = x[U], x[V], x[W]
    p, q, r = x[P], x[Q], x[R]
    # Position: NED velocity = R · body velocity.
    out[PN] = r00 * u + r01 * v + r02 * w
    out[PE] = r10 * u + r11 * v + r12 * w
    out[PD] = r20 * u + r21 * v + r22 * w
    # Translational: gravity rotated into body axes, plus Coriolis terms.
    gx, gy, gz = r20 * GRAVITY, r21 * GRAVITY, r22 * GRAVITY
    out[U] = r * v - q * w + gx + fx / mass
    out[V] = p * w - r * u + gy + fy / mass
    out[W] = q * u - p * v + gz + fz / mass
    qw, qx, qy, qz = x[QW], x[QX], x[QY], x[QZ]
    out[QW] = 0.5 * (-qx * p - qy * q - qz * r)
    out[QX] = 0.5 * (qw * p + qy * r - qz * q)
    out[QY] = 0.5 * (qw * q - qx * r + qz * p)
    out[QZ] = 0.5 * (qw * r + qx * q - qy * p)
    # Rotational: J ω̇ = M − ω × (J ω), solved in closed form for the xz-symmetric J.
    hx = jx * p - jxz * r
    hy = jy * q
    hz = jz * r - jxz * p
    mx = mx_body - (q * hz - r * hy)
    my = my_body - (r * hx - p * hz)
    mz = mz_body - (p * hy - q * hx)
    det = jx * jz - jxz * jxz
    out[P] = (jz * mx + jxz * mz) / det
    out[Q] = my / jy
    out[R] = (jxz * mx + jx * mz) / det
