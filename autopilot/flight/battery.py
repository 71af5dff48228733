"""Battery monitor: consumed charge and remaining fraction from voltage and current."""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.flight.paramsets import BoundParams
from autopilot.params import ParamSpec, ParamStore, param_group

__all__ = ["BatteryParams", "BATTERY_PARAMS", "BatteryMonitor"]


@dataclass(frozen=True)
class BatteryParams:
    """``BATT_*``: pack capacity and the arming voltage floor."""

    capacity: float
    arm_volt: float


BATTERY_PARAMS = param_group(
    "BATT_",
    ParamSpec("CAPACITY", 10000.0, "mAh", (100.0, 100000.0), increment=50.0,
              description="Capacity of the flight pack"),
    ParamSpec("ARM_VOLT", 0.0, "V", (0.0, 100.0), increment=0.1,
              description="Minimum voltage to arm (0 = not checked)"),
)


class BatteryMonitor:
    """Integrates current into consumed charge (mAh)."""

    def __init__(self, params: ParamStore):
        self._p = BoundParams(params, BatteryParams, "BATT_")
        self.voltage = math.nan
        self.current = math.nan
        self.consumed_mah = 0.0

    def update(self, voltage: float, current: float, dt: float) -> None:
        if math.isfinite(voltage):
            self.voltage = voltage
        if math.isfinite(current) and dt > 0.0:
            self.current = current
            self.consumed_mah += current * dt / 3.6

    @property
    def remaining(self) -> float:
        """Fraction of the capacity left, 0..1."""
        return min(1.0, max(0.0, 1.0 - self.consumed_mah / self._p.value.capacity))

    def arming_failure(self) -> str | None:
        floor = self._p.value.arm_volt
        if floor > 0.0 and not (self.voltage >= floor):
            return f"battery {self.voltage:.1f} V below BATT_ARM_VOLT {floor:.1f} V"
        return None
