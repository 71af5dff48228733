"""Miniature helicopter airframe (X-Cell class, the thesis' BabyLion).

Physics only: parameters (:mod:`.params`), the compiled derivative
(:mod:`.model`) and trim (:mod:`.trim`). ``AIRFRAME`` is the record
:func:`sim.airframe.get_airframe` returns for ``"heli"``.

State (24): ``pn pe pd`` (m, NED), ``u v w`` (m/s, body), ``qw qx qy qz``,
``p q r`` (rad/s), ``a_s b_s`` (rad), ``r_fb`` (rad/s), ``servo_lat servo_lon
servo_col servo_ped`` (stick units), then their rates (1/s). Command (4):
``lat lon col ped`` servo commands, stick units −1…1.
"""

from __future__ import annotations

import numpy as np

from sim.airframe import Airframe
from sim.errors import SimConfigError
from sim.helicopter.model import (
    A_S, B_S, COL, INPUT_NAMES, LAT, LON, N_INPUTS, N_SERVOS, N_STATES, PED, R_FB, SERVO_COL,
    SERVO_LAT, SERVO_LON, SERVO_PED, SERVO_POS, SERVO_RATE, STATE_NAMES, STICK_LIMIT, advance, derivative,
    derivative_into,
    servo_positions,
)
from sim.helicopter.params import (
    HelicopterParams, RotorDerived, collective_pitch, derived, pack, tail_pitch,
)
from sim.helicopter.trim import (
    FLIGHT_CONDITIONS, TRIM_TOLERANCE, FlightCondition, TrimError, TrimResult, trim_flight,
    trim_hover,
)
from sim.rigid_body import PD, PE, PN, QW, QZ
from sim.rotations import euler_to_quat

__all__ = [
    "AIRFRAME", "HelicopterParams", "RotorDerived", "derived", "pack", "initial_state",
    "derivative", "derivative_into", "servo_positions", "collective_pitch", "tail_pitch",
    "trim_hover", "trim_flight", "TrimResult", "TrimError", "FlightCondition",
    "FLIGHT_CONDITIONS", "TRIM_TOLERANCE",
    "STATE_NAMES", "INPUT_NAMES", "N_STATES", "N_INPUTS", "N_SERVOS", "STICK_LIMIT",
    "A_S", "B_S", "R_FB", "SERVO_POS", "SERVO_RATE",
    "SERVO_LAT", "SERVO_LON", "SERVO_COL", "SERVO_PED", "LAT", "LON", "COL", "PED",
]


def initial_state(params: HelicopterParams | None = None, position=(0.0, 0.0, 0.0),
                  yaw: float = 0.0) -> np.ndarray:
    """A vehicle at rest: level, zero velocity, servos centred, rotor flapping zero.

    With the default ``position`` the skids just touch the ground (``pd = 0``);
    the contact springs then take up the weight within a few millimetres.

    Raises
    ------
    SimConfigError
        for invalid parameters, position or yaw.
    """
    params = HelicopterParams() if params is None else params
    pack(params)  # validates
    pos = np.asarray(position, dtype=float)
    if pos.shape != (3,) or not np.all(np.isfinite(pos)):
        raise SimConfigError("position", f"expected 3 finite numbers, got {position!r}")
    if not np.isfinite(yaw):
        raise SimConfigError("yaw", f"must be finite, got {yaw!r}")
    x = np.zeros(N_STATES)
    x[PN], x[PE], x[PD] = pos
    x[QW:QZ + 1] = euler_to_quat(0.0, 0.0, float(yaw))
    return x


AIRFRAME = Airframe(
    name="heli",
    state_names=STATE_NAMES,
    input_names=INPUT_NAMES,
    input_limits=tuple((-STICK_LIMIT, STICK_LIMIT) for _ in INPUT_NAMES),
    derivative=derivative,
    derivative_into=derivative_into,
    advance=advance,
    params_type=HelicopterParams,
    pack=pack,
    initial_state=initial_state,
)
