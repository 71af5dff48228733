"""Quaternion and Euler-angle helpers (scalar-first quaternions, body to NED).

All functions are numba-compiled so airframe models can call them from their
compiled derivative functions; they also work from plain Python on 1-D arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "quat_to_dcm",
    "dcm_elements",
    "euler_to_quat",
    "quat_to_euler",
    "quat_derivative",
    "euler_rates",
    "normalize_quat",
]


@njit(cache=True)
def quat_to_dcm(q):
    """Rotation matrix R (body to NED) of unit quaternion ``q = [w, x, y, z]``."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    r = np.empty((3, 3))
    r[0, 0] = w * w + x * x - y * y - z * z
    r[0, 1] = 2.0 * (x * y - w * z)
    r[0, 2] = 2.0 * (x * z + w * y)
    r[1, 0] = 2.0 * (x * y + w * z)
    r[1, 1] = w * w - x * x + y * y - z * z
    r[1, 2] = 2.0 * (y * z - w * x)
    r[2, 0] = 2.0 * (x * z - w * y)
    r[2, 1] = 2.0 * (y * z + w * x)
    r[2, 2] = w * w - x * x - y * y + z * z
    return r


@njit(cache=True)
def dcm_elements(x, start):
    """The nine entries (row-major) of R for the quaternion at ``x[start:start+4]``.

    A tuple, not an array, so compiled derivatives allocate nothing per call.
    """
    w, a, b, c = x[start], x[start + 1], x[start + 2], x[start + 3]
    return (w * w + a * a - b * b - c * c, 2.0 * (a * b - w * c), 2.0 * (a * c + w * b),
            2.0 * (a * b + w * c), w * w - a * a + b * b - c * c, 2.0 * (b * c - w * a),
            2.0 * (a * c - w * b), 2.0 * (b * c + w * a), w * w - a * a - b * b + c * c)


@njit(cache=True)
def euler_to_quat(roll, pitch, yaw):
    """Quaternion of 3-2-1 Euler angles (rad)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    q = np.empty(4)
    q[0] = cr * cp * cy + sr * sp * sy
    q[1] = sr * cp * cy - cr * sp * sy
    q[2] = cr * sp * cy + sr * cp * sy
    q[3] = cr * cp * sy - sr * sp * cy
    return q


@njit(cache=True)
def quat_to_euler(q):
    """3-2-1 Euler angles ``[roll, pitch, yaw]`` (rad) of a unit quaternion."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    out = np.empty(3)
    out[0] = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    out[1] = math.asin(min(1.0, max(-1.0, s)))
    out[2] = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return out


@njit(cache=True)
def quat_derivative(q, p, qr, r):
    """Time derivative of ``q`` for body rates ``p, qr, r`` (rad/s)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    d = np.empty(4)
    d[0] = 0.5 * (-x * p - y * qr - z * r)
    d[1] = 0.5 * (w * p + y * r - z * qr)
    d[2] = 0.5 * (w * qr - x * r + z * p)
    d[3] = 0.5 * (w * r + x * qr - y * p)
    return d


@njit(cache=True)
def euler_rates(roll, pitch, p, q, r):
    """Euler-angle rates ``[roll_dot, pitch_dot, yaw_dot]`` from body rates."""
    sphi, cphi = math.sin(roll), math.cos(roll)
    tth, cth = math.tan(pitch), math.cos(pitch)
    out = np.empty(3)
    out[0] = p + (q * sphi + r * cphi) * tth
    out[1] = q * cphi - r * sphi
    out[2] = (q * sphi + r * cphi) / cth
    return out


@njit(cache=True)
def normalize_quat(x, start):
    """Renormalise the quaternion stored at ``x[start:start+4]`` in place."""
    n = math.sqrt(x[start] ** 2 + x[start + 1] ** 2 + x[start + 2] ** 2 + x[start + 3] ** 2)
    for i in range(4):
        x[start + i] /= n
