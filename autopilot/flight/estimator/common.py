"""Pieces the navigation filters share (complementary, EKF and H∞): pure functions.

The tilt reference (gravity plus the centripetal acceleration of the motion the
GPS velocity describes), the levelled compass heading, the initial attitude of a
vehicle at rest, the look-up of a past estimate for a delayed GPS fix, and why a
fix is unusable.
"""

from __future__ import annotations

import math

from autopilot.flight.vecmath import (
    cross3, dcm_from_quat, quat_from_euler, rotate, rotate_inverse, wrap_pi,
)

__all__ = ["GRAVITY", "finite3", "centripetal_ned", "expected_specific_force", "compass_heading_error",
           "level_attitude", "estimate_at", "gps_rejection", "BARO_CAL_SAMPLES", "baro_offset"]

GRAVITY = 9.81
BARO_CAL_SAMPLES = 50   # baro samples averaged for the baro-to-GPS offset


def finite3(v) -> bool:
    return math.isfinite(v[0]) and math.isfinite(v[1]) and math.isfinite(v[2])


def centripetal_ned(dcm, rates, velocity_ned) -> tuple[float, float, float]:
    """``ω × v`` in NED: the acceleration of a vehicle turning (or pitching) at ``rates``."""
    return rotate(dcm, cross3(rates, rotate_inverse(dcm, velocity_ned)))


def expected_specific_force(accel_ned, weight: float = 1.0) -> tuple[float, float, float]:
    """What the accelerometers should read (NED) given the kinematic acceleration ``accel_ned``.

    ``weight`` scales how much of that acceleration is believed (``AHRS_ACC_COMP``).
    """
    return (weight * accel_ned[0], weight * accel_ned[1], weight * accel_ned[2] - GRAVITY)


def compass_heading_error(dcm, mag, declination: float, min_horizontal: float) -> float | None:
    """Declination minus the tilt-compensated heading of ``mag`` (rad); None when the
    levelled field's horizontal part is not above ``min_horizontal`` (no heading information)."""
    m = rotate(dcm, mag)
    if math.hypot(m[0], m[1]) <= min_horizontal:
        return None
    return wrap_pi(declination - math.atan2(m[1], m[0]))


def level_attitude(accel, mag, use_compass: bool, declination: float,
                   min_horizontal: float = 1e-12) -> tuple[float, float, float | None]:
    """Roll and pitch of a vehicle at rest from its specific force, heading from its compass.

    The heading is None without a usable compass (disabled, non-finite, vertical field).
    """
    roll = math.atan2(-accel[1], -accel[2])
    pitch = math.atan2(accel[0], math.hypot(accel[1], accel[2]))
    yaw = None
    if use_compass and finite3(mag):
        level = dcm_from_quat(quat_from_euler(roll, pitch, 0.0))
        yaw = compass_heading_error(level, mag, declination, min_horizontal)
    return roll, pitch, yaw


def estimate_at(history, t, current):
    """``(position, velocity)`` kept in ``history`` (entries ``(time, p, v)``) at time ``t``.

    ``current`` when ``t`` is not older than the newest entry, the oldest entry when
    older than all. The residual of a delayed fix is taken against this past
    estimate; the caller applies the correction to the present one (the cheap form
    of delayed fusion).
    """
    if not history or t >= history[-1][0]:
        return current
    for entry in reversed(history):
        if entry[0] <= t:
            return entry[1], entry[2]
    return history[0][1], history[0][2]


def gps_rejection(gps) -> str:
    """Why an unusable GpsReading is rejected (for the health reason)."""
    return "GPS has no 3D fix" if not (gps.valid and gps.fix_type >= 3) else "GPS reading not finite"


def baro_offset(samples: list[float], offset: float, baro_alt: float, origin_alt: float,
                down: float) -> float:
    """The baro-to-origin offset, averaged over the first ``BARO_CAL_SAMPLES`` (then fixed).

    Calibrated while the vehicle is near where the origin was set: each sample is the
    baro altitude minus the estimated one (``origin_alt − down``).
    """
    if len(samples) >= BARO_CAL_SAMPLES:
        return offset
    samples.append(baro_alt - (origin_alt - down))
    return sum(samples) / len(samples)
