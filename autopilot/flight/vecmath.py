"""Small-vector maths on plain floats, for the flight loop.

At 100 Hz in Python a NumPy call on a 3-vector costs more than the arithmetic,
so the flight code works on tuples of floats. Quaternions are scalar-first,
body to NED, as in the simulator.
"""

from __future__ import annotations

import math

__all__ = [
    "wrap_pi",
    "wrap_2pi",
    "clamp",
    "norm3",
    "cross3",
    "dot3",
    "quat_multiply",
    "quat_normalise",
    "quat_from_euler",
    "euler_from_quat",
    "dcm_from_quat",
    "rotate",
    "rotate_inverse",
    "quat_integrate",
    "constrain_norm2",
]

TWO_PI = 2.0 * math.pi


def wrap_pi(angle: float) -> float:
    """``angle`` wrapped to −π…π."""
    return (angle + math.pi) % TWO_PI - math.pi


def wrap_2pi(angle: float) -> float:
    """``angle`` wrapped to 0…2π."""
    return angle % TWO_PI


def clamp(value: float, lo: float, hi: float) -> float:
    """``value`` limited to ``lo…hi``."""
    return lo if value < lo else hi if value > hi else value


def norm3(v) -> float:
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def dot3(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross3(a, b) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def constrain_norm2(x: float, y: float, limit: float) -> tuple[float, float]:
    """Scale the 2-vector ``(x, y)`` down so its length is at most ``limit``."""
    n = math.hypot(x, y)
    if n > limit > 0.0:
        s = limit / n
        return x * s, y * s
    return x, y


def quat_multiply(a, b) -> tuple[float, float, float, float]:
    """Hamilton product ``a ⊗ b``."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_normalise(q) -> tuple[float, float, float, float]:
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if n <= 0.0 or not math.isfinite(n):
        return (1.0, 0.0, 0.0, 0.0)
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def quat_from_euler(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Quaternion of 3-2-1 Euler angles (rad)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_from_quat(q) -> tuple[float, float, float]:
    """3-2-1 Euler angles ``(roll, pitch, yaw)`` of a unit quaternion."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    pitch = math.asin(clamp(s, -1.0, 1.0))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def dcm_from_quat(q) -> tuple[float, ...]:
    """Body-to-NED rotation matrix, row-major 9-tuple."""
    w, x, y, z = q
    return (
        w * w + x * x - y * y - z * z, 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),
        2.0 * (x * y + w * z), w * w - x * x + y * y - z * z, 2.0 * (y * z - w * x),
        2.0 * (x * z - w * y), 2.0 * (y * z + w * x), w * w - x * x - y * y + z * z,
    )


def rotate(r, v) -> tuple[float, float, float]:
    """``R v`` (body to NED for a body-to-NED ``r``)."""
    return (
        r[0] * v[0] + r[1] * v[1] + r[2] * v[2],
        r[3] * v[0] + r[4] * v[1] + r[5] * v[2],
        r[6] * v[0] + r[7] * v[1] + r[8] * v[2],
    )


def rotate_inverse(r, v) -> tuple[float, float, float]:
    """``Rᵀ v`` (NED to body)."""
    return (
        r[0] * v[0] + r[3] * v[1] + r[6] * v[2],
        r[1] * v[0] + r[4] * v[1] + r[7] * v[2],
        r[2] * v[0] + r[5] * v[1] + r[8] * v[2],
    )


def quat_integrate(q, wx: float, wy: float, wz: float, dt: float) -> tuple[float, float, float, float]:
    """``q`` advanced by body rate ``(wx, wy, wz)`` for ``dt`` (exact for constant rate)."""
    angle = math.sqrt(wx * wx + wy * wy + wz * wz) * dt
    if angle < 1e-9:
        dq = (1.0, 0.5 * wx * dt, 0.5 * wy * dt, 0.5 * wz * dt)
    else:
        s = math.sin(0.5 * angle) / angle * dt
        dq = (math.cos(0.5 * angle), wx * s, wy * s, wz * s)
    return quat_normalise(quat_multiply(q, dq))
