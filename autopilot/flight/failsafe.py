"""Failsafes with ArduPilot's parameters: GCS heartbeat loss, low battery, geofence.

Checked once per control step by :class:`Failsafes` (the controller calls
:meth:`Failsafes.update`); each trigger and each recovery is announced by a log line
(STATUSTEXT, severity CRITICAL for triggers), and while one is active the vehicle
reports MAV_STATE_CRITICAL in its HEARTBEAT (when armed, as ArduPilot) and the
SYS_STATUS battery or geofence bit unhealthy.

GCS heartbeat loss
    Helicopter (ArduCopter names): ``FS_GCS_ENABLE`` 0 off (ArduCopter's default, so
    a vehicle flown by a script that sends no heartbeat is never surprised),
    1 RTL, 2 RTL but continue an AUTO mission, 3/6 RTL (SmartRTL and DO_LAND_START
    are not implemented: RTL), 4/5/7 LAND; ``FS_GCS_TIMEOUT`` seconds without a GCS
    heartbeat. Plane (ArduPlane names): ``FS_GCS_ENABL`` 0 off, 1–3 on; after
    ``FS_SHORT_TIMEOUT`` the short action ``FS_SHORT_ACTN`` (0: LOITER unless in
    AUTO/GUIDED/LOITER/RTL, 1: LOITER (as ArduPlane's CIRCLE), 2/4: FBWA, 3: none),
    restored to the previous mode if the link returns in time; after
    ``FS_LONG_TIMEOUT`` the long action ``FS_LONG_ACTN`` (0: RTL unless in AUTO,
    1/3: RTL, 2: FBWA glide). As in ArduPilot the failsafe arms only once a GCS has
    been heard, acts only while armed and flying (a landed, armed helicopter is
    disarmed instead), and clears when a heartbeat arrives.
Battery
    ``BATT_LOW_VOLT`` (V, 0 off) for ``BATT_LOW_TIMER`` s (voltage sags under load:
    a short dip is not a failsafe), or fewer than ``BATT_LOW_MAH`` mAh left of
    ``BATT_CAPACITY`` (0 off). Action ``BATT_FS_LOW_ACT``: helicopter 0 none, 1 LAND,
    2–4 RTL, 5 LAND; plane 0 none, 1 RTL, 2 RTL (no landing mode). Default RTL;
    the thresholds are off by default. Latched until disarmed, as ArduPilot.
Geofence
    A cylinder about home: ``FENCE_ENABLE``, ``FENCE_TYPE`` (bit 1 maximum altitude,
    bit 2 circle), ``FENCE_RADIUS`` m, ``FENCE_ALT_MAX`` m above home,
    ``FENCE_MARGIN`` m, ``FENCE_ACTION`` 0 report only, 1 RTL (LAND when RTL is
    refused). The breach clears once back inside by the margin; a new breach acts again.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from autopilot.params import ParamSpec, ParamType

if TYPE_CHECKING:  # pragma: no cover - typing only
    from autopilot.flight.controller import FlightController

__all__ = ["FAILSAFE_GCS", "FAILSAFE_BATTERY", "FAILSAFE_FENCE", "GEOFENCE_BIT", "BATTERY_BIT",
           "failsafe_params", "Failsafes"]

FAILSAFE_GCS, FAILSAFE_BATTERY, FAILSAFE_FENCE = 1, 2, 4
GEOFENCE_BIT = 1 << 20    # MAV_SYS_STATUS_GEOFENCE (the flight code does not import pymavlink)
BATTERY_BIT = 1 << 25     # MAV_SYS_STATUS_SENSOR_BATTERY
_FENCE_ALT, _FENCE_CIRCLE = 1, 2
_I8 = ParamType.INT8

_BATTERY = (
    ParamSpec("BATT_LOW_VOLT", 0.0, "V", (0.0, 100.0), increment=0.1,
              description="Battery failsafe below this voltage for BATT_LOW_TIMER (0 = off)"),
    ParamSpec("BATT_LOW_TIMER", 10, "s", (0, 120), type=_I8, increment=1,
              description="Seconds below BATT_LOW_VOLT before the failsafe"),
    ParamSpec("BATT_LOW_MAH", 0.0, "mAh", (0.0, 100000.0), increment=50.0,
              description="Battery failsafe when less than this remains (0 = off)"),
)
_FENCE = (
    ParamSpec("FENCE_ENABLE", 0, "", type=_I8, values={0: "Disabled", 1: "Enabled"},
              description="Geofence on"),
    ParamSpec("FENCE_TYPE", 3, "", (0, 7), type=_I8,
              description="Bitmask: 1 maximum altitude, 2 circle about home"),
    ParamSpec("FENCE_RADIUS", 300.0, "m", (30.0, 10000.0), increment=10.0,
              description="Circular fence radius about home"),
    ParamSpec("FENCE_ALT_MAX", 100.0, "m", (10.0, 1000.0), increment=1.0,
              description="Maximum height above home"),
    ParamSpec("FENCE_MARGIN", 2.0, "m", (1.0, 10.0), increment=0.5,
              description="Distance back inside the fence that clears a breach"),
    ParamSpec("FENCE_ACTION", 1, "", type=_I8, values={0: "Report only", 1: "RTL or Land"},
              description="What a breach does"),
)


def failsafe_params(vehicle_type: str) -> tuple[ParamSpec, ...]:
    """The failsafe parameters of ``"heli"`` or ``"plane"`` (ArduCopter or ArduPlane names)."""
    if vehicle_type == "heli":
        gcs = (
            ParamSpec("FS_GCS_ENABLE", 0, "", type=_I8,
                      values={0: "Disabled", 1: "RTL", 2: "RTL, continue AUTO", 3: "RTL",
                              4: "Land", 5: "Land", 6: "RTL", 7: "Land"},
                      description="GCS heartbeat-loss failsafe action"),
            ParamSpec("FS_GCS_TIMEOUT", 5.0, "s", (2.0, 120.0), increment=1.0,
                      description="Seconds without a GCS heartbeat before the failsafe"),
        )
        action = ParamSpec("BATT_FS_LOW_ACT", 2, "", type=_I8,
                           values={0: "None", 1: "Land", 2: "RTL", 3: "RTL", 4: "RTL", 5: "Land"},
                           description="Low-battery failsafe action")
    elif vehicle_type == "plane":
        gcs = (
            ParamSpec("FS_GCS_ENABL", 0, "", type=_I8,
                      values={0: "Disabled", 1: "Heartbeat", 2: "Heartbeat", 3: "Heartbeat"},
                      description="GCS heartbeat-loss failsafe"),
            ParamSpec("FS_SHORT_ACTN", 0, "", type=_I8,
                      values={0: "LOITER unless in AUTO", 1: "LOITER", 2: "FBWA", 3: "Disabled",
                              4: "FBWA"},
                      description="Action after FS_SHORT_TIMEOUT"),
            ParamSpec("FS_SHORT_TIMEOUT", 1.5, "s", (1.0, 100.0), increment=0.5,
                      description="Seconds without a GCS heartbeat before the short action"),
            ParamSpec("FS_LONG_ACTN", 0, "", type=_I8,
                      values={0: "RTL unless in AUTO", 1: "RTL", 2: "FBWA glide", 3: "RTL"},
                      description="Action after FS_LONG_TIMEOUT"),
            ParamSpec("FS_LONG_TIMEOUT", 5.0, "s", (1.0, 300.0), increment=0.5,
                      description="Seconds without a GCS heartbeat before the long action"),
        )
        action = ParamSpec("BATT_FS_LOW_ACT", 1, "", type=_I8,
                           values={0: "None", 1: "RTL", 2: "RTL"},
                           description="Low-battery failsafe action")
    else:
        raise ValueError(f"unknown vehicle type {vehicle_type!r}; choose heli or plane")
    return gcs + _BATTERY + (action,) + _FENCE


_HELI_GCS_LAND = frozenset({4, 5, 7})
_HELI_BATT_LAND = frozenset({1, 5})
_PLANE_FBWA = 5


class Failsafes:
    """The three failsafes of one vehicle.

    Attributes
    ----------
    active : int
        ``FAILSAFE_*`` bits in force now.
    """

    def __init__(self, fc: "FlightController"):
        self.fc = fc
        self.heli = fc.vehicle_type == "heli"
        self.active = 0
        self._gcs_heard: float | None = None
        self._gcs_stage = 0            # plane: 0 none, 1 short, 2 long
        self._short_from: int | None = None
        self._low_since: float | None = None
        self._breach = 0

    # -- inputs -------------------------------------------------------------
    def gcs_heartbeat(self, t: float) -> None:
        """A ground-station heartbeat arrived at time ``t`` (the flight clock)."""
        self._gcs_heard = t
        if self.active & FAILSAFE_GCS:
            self.active &= ~FAILSAFE_GCS
            self.fc.log(4, "GCS Failsafe Cleared")
            if self._gcs_stage == 1 and self._short_from is not None \
                    and self.fc.mode.mode_number == self._short_mode():
                self._switch(self._short_from, "GCS failsafe cleared")
            self._gcs_stage, self._short_from = 0, None

    # -- the step -----------------------------------------------------------
    def update(self, dt: float) -> None:
        fc = self.fc
        if not fc.armed:
            # a disarmed vehicle has nothing to protect; the battery latch ends here too
            self.active &= ~FAILSAFE_BATTERY
            self._low_since = None
        self._check_gcs(fc.time)
        self._check_battery(fc.time)
        self._check_fence()

    def _p(self, name: str) -> float:
        return self.fc.params.get(name)

    # -- GCS ----------------------------------------------------------------
    def _check_gcs(self, t: float) -> None:
        fc = self.fc
        enabled = self._p("FS_GCS_ENABLE" if self.heli else "FS_GCS_ENABL")
        if not enabled or self._gcs_heard is None or not fc.armed:
            return
        silent = t - self._gcs_heard
        if self.heli:
            if self.active & FAILSAFE_GCS or silent < self._p("FS_GCS_TIMEOUT"):
                return
            self.active |= FAILSAFE_GCS
            if fc.landed:
                fc.log(2, f"GCS Failsafe: no heartbeat for {silent:.1f} s, disarming on the ground")
                fc._disarm("GCS failsafe")
                return
            auto = fc.mode.mode_number == fc.registry.auto
            if enabled == 2 and auto:
                fc.log(2, f"GCS Failsafe: no heartbeat for {silent:.1f} s, continuing mission")
                return
            land = enabled in _HELI_GCS_LAND
            fc.log(2, f"GCS Failsafe: no heartbeat for {silent:.1f} s, {'LAND' if land else 'RTL'}")
            self._act(land, "GCS failsafe")
            return
        if fc.landed:
            return
        if self._gcs_stage < 1 and silent >= self._p("FS_SHORT_TIMEOUT"):
            self._gcs_stage = 1
            self.active |= FAILSAFE_GCS
            action = int(self._p("FS_SHORT_ACTN"))
            target = self._short_mode(action)
            fc.log(2, f"GCS Failsafe short: no heartbeat for {silent:.1f} s"
                      + (f", {fc.registry.modes[target].name}" if target is not None else ""))
            if target is not None and fc.mode.mode_number != target:
                self._short_from = fc.mode.mode_number
                self._switch(target, "GCS failsafe short")
        if self._gcs_stage < 2 and silent >= self._p("FS_LONG_TIMEOUT"):
            self._gcs_stage = 2
            action = int(self._p("FS_LONG_ACTN"))
            mode = fc.mode.mode_number
            if action == 2:
                target = _PLANE_FBWA
            elif action == 0 and mode == fc.registry.auto:
                target = None
            else:
                target = fc.registry.rtl
            fc.log(2, f"GCS Failsafe long: no heartbeat for {silent:.1f} s"
                      + (f", {fc.registry.modes[target].name}" if target is not None else ", continuing"))
            if target is not None and mode != target:
                self._switch(target, "GCS failsafe long")

    def _short_mode(self, action: int | None = None) -> int | None:
        if action is None:
            action = int(self._p("FS_SHORT_ACTN"))
        mode = self.fc.mode.mode_number
        if action == 0:
            keep = {self.fc.registry.auto, self.fc.registry.guided, self.fc.registry.rtl, 12}
            return None if mode in keep else 12
        if action == 1:
            return 12
        if action in (2, 4):
            return _PLANE_FBWA
        return None

    # -- battery ------------------------------------------------------------
    def _check_battery(self, t: float) -> None:
        fc = self.fc
        if self.active & FAILSAFE_BATTERY or not fc.armed:
            return
        battery = fc.battery
        why = None
        low_mah = self._p("BATT_LOW_MAH")
        if low_mah > 0.0:
            left = self._p("BATT_CAPACITY") - battery.consumed_mah
            if left < low_mah:
                why = f"{left:.0f} mAh left, below BATT_LOW_MAH {low_mah:.0f}"
        low_volt = self._p("BATT_LOW_VOLT")
        if why is None and low_volt > 0.0 and math.isfinite(battery.voltage):
            if battery.voltage < low_volt:
                if self._low_since is None:
                    self._low_since = t
                if t - self._low_since >= self._p("BATT_LOW_TIMER"):
                    why = f"{battery.voltage:.1f} V below BATT_LOW_VOLT {low_volt:.1f} V"
            else:
                self._low_since = None
        if why is None:
            return
        self.active |= FAILSAFE_BATTERY
        action = int(self._p("BATT_FS_LOW_ACT"))
        if action == 0 or fc.landed:
            fc.log(2, f"Battery Failsafe: {why}")
            return
        land = self.heli and action in _HELI_BATT_LAND
        fc.log(2, f"Battery Failsafe: {why}, {'LAND' if land else 'RTL'}")
        self._act(land, "battery failsafe")

    # -- geofence -----------------------------------------------------------
    def _check_fence(self) -> None:
        fc = self.fc
        if not self._p("FENCE_ENABLE") or not fc.armed or fc.home is None \
                or not fc.nav.health.position:
            if self._breach:
                self._breach = 0
                self.active &= ~FAILSAFE_FENCE
            return
        kinds = int(self._p("FENCE_TYPE"))
        p, h = fc.nav.position_ned, fc.home_ned
        distance = math.hypot(p[0] - h[0], p[1] - h[1])
        height = h[2] - p[2]
        margin = self._p("FENCE_MARGIN")
        breach = 0
        if kinds & _FENCE_CIRCLE:
            radius = self._p("FENCE_RADIUS")
            if distance > radius or (self._breach & _FENCE_CIRCLE and distance > radius - margin):
                breach |= _FENCE_CIRCLE
        if kinds & _FENCE_ALT:
            alt_max = self._p("FENCE_ALT_MAX")
            if height > alt_max or (self._breach & _FENCE_ALT and height > alt_max - margin):
                breach |= _FENCE_ALT
        new = breach & ~self._breach
        if not breach and self._breach:
            fc.log(4, "Fence breach cleared")
        self._breach = breach
        if breach:
            self.active |= FAILSAFE_FENCE
        else:
            self.active &= ~FAILSAFE_FENCE
        if not new:
            return
        what = " and ".join(n for bit, n in ((_FENCE_CIRCLE, f"circle {distance:.0f} m"),
                                              (_FENCE_ALT, f"altitude {height:.0f} m")) if new & bit)
        if not self._p("FENCE_ACTION") or fc.landed:
            fc.log(2, f"Fence Breach: {what}")
            return
        fc.log(2, f"Fence Breach: {what}, RTL")
        if fc.mode.mode_number not in (fc.registry.rtl, fc.registry.failsafe_land):
            self._act(False, "fence breach")

    # -- actions ------------------------------------------------------------
    def _act(self, land: bool, why: str) -> None:
        fc = self.fc
        target = fc.registry.failsafe_land if land else fc.registry.rtl
        if fc.mode.mode_number == target:
            return
        if not self._switch(target, why) and not land:
            self._switch(fc.registry.failsafe_land, why + " (RTL refused)")

    def _switch(self, number: int, why: str) -> bool:
        return self.fc._switch_mode(number, why).ok

    # -- reporting ------------------------------------------------------------
    def sensor_bits(self, present: int, enabled: int, healthy: int) -> tuple[int, int, int]:
        """SYS_STATUS words with the geofence and battery failsafe state folded in."""
        if self._p("FENCE_ENABLE"):
            present |= GEOFENCE_BIT
            enabled |= GEOFENCE_BIT
            healthy = healthy & ~GEOFENCE_BIT if self._breach else healthy | GEOFENCE_BIT
        if self.active & FAILSAFE_BATTERY:
            healthy &= ~BATTERY_BIT
        return present, enabled, healthy
