"""Helicopter position and height control: the outer loops of the cascade.

Horizontal (as ArduPilot's AC_PosControl): position error → velocity demand
(P, plus the target's velocity as feed-forward) → acceleration demand (PID on
velocity, plus acceleration feed-forward) → lean angles in the heading frame,
limited by ``ANGLE_MAX``.

Vertical: height error → climb-rate demand → vertical acceleration demand
(PID) → collective. Thrust is taken as proportional to the collective above the
zero-thrust point, so the demanded acceleration maps to collective through the
hover collective and the tilt (no separate gain to tune).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.flight.control.pid import Pid, PidGains, pid_specs
from autopilot.flight.estimator.base import NavState
from autopilot.flight.paramsets import BoundParams
from autopilot.flight.vecmath import clamp, constrain_norm2
from autopilot.params import ParamSpec, ParamStore, param_group

__all__ = ["PositionParams", "HELI_POSITION_PARAMS", "HeliPositionControl", "PositionOutput"]

GRAVITY = 9.81


@dataclass(frozen=True)
class PositionParams:
    """Position-loop gains and limits (``PSC_*``)."""

    posxy_p: float
    posz_p: float
    vel_xy_max: float
    acc_xy_max: float
    climb_max: float
    sink_max: float
    acc_z_max: float


@dataclass(frozen=True)
class AngleLimit:
    """``ANGLE_MAX``: maximum lean angle (deg)."""

    max: float


@dataclass(frozen=True, slots=True)
class PositionOutput:
    """What the position loops demand of the attitude loop and the collective."""

    roll: float
    pitch: float
    collective: float
    accel_ned: tuple[float, float, float]


HELI_POSITION_PARAMS = (
    param_group(
        "PSC_",
        ParamSpec("POSXY_P", 1.0, "1/s", (0.1, 5.0), increment=0.05,
                  description="Horizontal position error to velocity demand"),
        ParamSpec("POSZ_P", 1.0, "1/s", (0.1, 5.0), increment=0.05,
                  description="Height error to climb-rate demand"),
        ParamSpec("VEL_XY_MAX", 10.0, "m/s", (0.5, 30.0), increment=0.5,
                  description="Horizontal velocity demand limit"),
        ParamSpec("ACC_XY_MAX", 5.0, "m/s/s", (0.5, 20.0), increment=0.5,
                  description="Horizontal acceleration demand limit"),
        ParamSpec("CLIMB_MAX", 3.0, "m/s", (0.2, 10.0), increment=0.1,
                  description="Climb-rate demand limit"),
        ParamSpec("SINK_MAX", 2.0, "m/s", (0.2, 10.0), increment=0.1,
                  description="Descent-rate demand limit"),
        ParamSpec("ACC_Z_MAX", 4.0, "m/s/s", (0.5, 20.0), increment=0.5,
                  description="Vertical acceleration demand limit"),
    ),
    pid_specs("PSC_VELXY_", 2.0, 0.6, 0.0, ff=0.0, imax=2.0, fltd=5.0, what="Horizontal velocity"),
    pid_specs("PSC_VELZ_", 3.0, 1.5, 0.0, ff=0.0, imax=5.0, fltd=5.0, what="Climb rate"),
    (ParamSpec("ANGLE_MAX", 25.0, "deg", (5.0, 60.0), increment=1.0,
               description="Maximum lean angle in every flight mode"),),
)


class HeliPositionControl:
    """Outer loops: targets in, lean angles and collective out.

    Parameters
    ----------
    params : ParamStore
        Holding :data:`HELI_POSITION_PARAMS` and the ``H_`` trim group.
    """

    def __init__(self, params: ParamStore):
        self._p = BoundParams(params, PositionParams, "PSC_")
        self._angle = BoundParams(params, AngleLimit, "ANGLE_")
        self._hover = lambda: params.get("H_COL_HOVER")
        self._zero = lambda: params.get("H_COL_ZERO_THRST")
        b_xy = BoundParams(params, PidGains, "PSC_VELXY_")
        b_z = BoundParams(params, PidGains, "PSC_VELZ_")
        self.vel_n = Pid(lambda: b_xy.value)
        self.vel_e = Pid(lambda: b_xy.value)
        self.vel_z = Pid(lambda: b_z.value)
        self.vel_target = (0.0, 0.0, 0.0)

    @property
    def limits(self) -> PositionParams:
        return self._p.value

    def reset_xy(self) -> None:
        self.vel_n.reset()
        self.vel_e.reset()

    def reset_z(self) -> None:
        self.vel_z.reset()

    def update(self, nav: NavState, dt: float, pos: tuple[float, float, float] | None,
               vel_ff: tuple[float, float, float] = (0.0, 0.0, 0.0),
               acc_ff: tuple[float, float, float] = (0.0, 0.0, 0.0),
               climb_rate: float | None = None, relax_xy: bool = False,
               relax_z: bool = False) -> PositionOutput:
        """One step of the outer loops.

        Parameters
        ----------
        pos : (n, e, d) or None
            Position target in the estimator frame; ``None`` flies velocity only.
        vel_ff, acc_ff : NED
            Target velocity and acceleration (feed-forward).
        climb_rate : float, optional
            If given, the vertical channel flies this climb rate (m/s, up) and
            ignores the target's down coordinate.
        relax_xy, relax_z : bool
            On the ground: zero the demands and hold the integrators at zero.
        """
        lim = self._p.value
        p = nav.position_ned
        v = nav.velocity_ned
        # -- horizontal ---------------------------------------------------
        if relax_xy:
            self.reset_xy()
            an = ae = 0.0
            self.vel_target = (0.0, 0.0, self.vel_target[2])
        else:
            if pos is None:
                vn, ve = vel_ff[0], vel_ff[1]
            else:
                vn = lim.posxy_p * (pos[0] - p[0]) + vel_ff[0]
                ve = lim.posxy_p * (pos[1] - p[1]) + vel_ff[1]
            vn, ve = constrain_norm2(vn, ve, lim.vel_xy_max)
            if self.velocity_adjust is not None:  # separation from other vehicles (flight/avoidance)
                vn, ve = self.velocity_adjust(vn, ve)
            self.vel_target = (vn, ve, self.vel_target[2])
            limited = self._xy_limited
            an = self.vel_n.update(vn, v[0], dt, limit=limited) + acc_ff[0]
            ae = self.vel_e.update(ve, v[1], dt, limit=limited) + acc_ff[1]
        an, ae = constrain_norm2(an, ae, lim.acc_xy_max)
        # Acceleration to lean angles in the heading frame.
        cy, sy = math.cos(nav.yaw), math.sin(nav.yaw)
        a_fwd = cy * an + sy * ae
        a_rgt = -sy * an + cy * ae
        pitch = -math.atan2(a_fwd, GRAVITY)
        roll = math.atan2(a_rgt * math.cos(pitch), GRAVITY)
        max_lean = math.radians(self._angle.value.max)
        self._xy_limited = abs(pitch) > max_lean or abs(roll) > max_lean
        pitch = clamp(pitch, -max_lean, max_lean)
        roll = clamp(roll, -max_lean, max_lean)
        # -- vertical -----------------------------------------------------
        hover, zero = self._hover(), self._zero()
        if relax_z:
            self.reset_z()
            a_up = 0.0
            self.vel_target = (self.vel_target[0], self.vel_target[1], 0.0)
        else:
            if climb_rate is not None:
                climb = climb_rate
            elif pos is not None:
                climb = lim.posz_p * (p[2] - pos[2]) - vel_ff[2]
            else:
                climb = -vel_ff[2]
            climb = clamp(climb, -lim.sink_max, lim.climb_max)
            self.vel_target = (self.vel_target[0], self.vel_target[1], -climb)
            a_up = self.vel_z.update(climb, -v[2], dt, limit=self._z_limited) - acc_ff[2]
            a_up = clamp(a_up, -lim.acc_z_max, lim.acc_z_max)
        tilt = max(0.5, math.cos(nav.roll) * math.cos(nav.pitch))
        col = zero + (hover - zero) * (1.0 + a_up / GRAVITY) / tilt
        self._z_limited = not -1.0 < col < 1.0
        col = clamp(col, -1.0, 1.0)
        return PositionOutput(roll, pitch, col, (an, ae, -a_up))

    _xy_limited = False
    _z_limited = False
    velocity_adjust = None  # callable(vn, ve) -> (vn, ve), set by the separation keeping
