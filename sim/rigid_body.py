"""Six-degree-of-freedom rigid body: state layout and equations of motion.

The first 13 entries of every airframe's state vector are the rigid body's:
NED position (m), body velocity (m/s), attitude quaternion (body to NED) and
body rates (rad/s). Airframes append their own states (rotor, actuators) after
:data:`N_RIGID`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from sim.rotations import quat_derivative, quat_to_dcm

__all__ = [
    "PN", "PE", "PD", "U", "V", "W", "QW", "QX", "QY", "QZ", "P", "Q", "R",
    "N_RIGID", "RIGID_STATE_NAMES", "GRAVITY", "rigid_body_derivative", "air_velocity_body",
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
    """
    rot = quat_to_dcm(x[QW:QZ + 1])
    out = np.empty(3)
    for i in range(3):
        out[i] = x[U + i] - (rot[0, i] * wind[0] + rot[1, i] * wind[1] + rot[2, i] * wind[2]) - wind[3 + i]
    return out


@njit(cache=True)
def rigid_body_derivative(x, force_body, moment_body, mass, jx, jy, jz, jxz, out):
    """Write d/dt of the 13 rigid-body states into ``out[0:13]``.

    ``force_body`` excludes gravity, which is added here. The inertia tensor is
    ``[[jx, 0, -jxz], [0, jy, 0], [-jxz, 0, jz]]`` (kg·m²).
    """
    rot = quat_to_dcm(x[QW:QZ + 1])
    u, v, w = x[U], x[V], x[W]
    p, q, r = x[P], x[Q], x[R]
    # Position: NED velocity = R · body velocity.
    for i in range(3):
        out[PN + i] = rot[i, 0] * u + rot[i, 1] * v + rot[i, 2] * w
    # Translational: gravity rotated into body axes, plus Coriolis terms.
    gx, gy, gz = rot[2, 0] * GRAVITY, rot[2, 1] * GRAVITY, rot[2, 2] * GRAVITY
    out[U] = r * v - q * w + gx + force_body[0] / mass
    out[V] = p * w - r * u + gy + force_body[1] / mass
    out[W] = q * u - p * v + gz + force_body[2] / mass
    qd = quat_derivative(x[QW:QZ + 1], p, q, r)
    for i in range(4):
        out[QW + i] = qd[i]
    # Rotational: J ω̇ = M − ω × (J ω), solved in closed form for the xz-symmetric J.
    hx = jx * p - jxz * r
    hy = jy * q
    hz = jz * r - jxz * p
    mx = moment_body[0] - (q * hz - r * hy)
    my = moment_body[1] - (r * hx - p * hz)
    mz = moment_body[2] - (p * hy - q * hx)
    det = jx * jz - jxz * jxz
    out[P] = (jz * mx + jxz * mz) / det
    out[Q] = my / jy
    out[R] = (jxz * mx + jx * mz) / det
