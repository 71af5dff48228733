"""Parameter specifications: name, default, units, range and the rest of the metadata.

Each controller or mode module declares a prefixed group with
:func:`param_group`; the registry (:mod:`autopilot.params.registry`) collects
them and checks the rules ground stations rely on.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Mapping

__all__ = ["ParamType", "ParamSpec", "param_group", "UNITS", "USER_LEVELS"]

# The closed set of unit strings, as ArduPilot's param_metadata uses them.
UNITS = frozenset({
    "", "m", "m/s", "m/s/s", "rad", "rad/s", "rad/s/s", "deg", "deg/s", "s", "ms", "Hz",
    "%", "A", "V", "mAh", "kg", "N", "Pa", "PWM", "1/s", "rad/m", "s/m", "m/rad",
})
USER_LEVELS = frozenset({"Standard", "Advanced"})
NAME_MAX = 16  # MAVLink param_id length


class ParamType(IntEnum):
    """MAV_PARAM_TYPE values ArduPilot uses (C-cast encoding on the wire)."""

    INT8 = 2
    INT16 = 4
    INT32 = 6
    REAL32 = 9


_INT_RANGES = {
    ParamType.INT8: (-128, 127),
    ParamType.INT16: (-32768, 32767),
    ParamType.INT32: (-2147483648, 2147483647),
}


@dataclass(frozen=True)
class ParamSpec:
    """One parameter's metadata.

    Attributes
    ----------
    name : str
        Full id as sent over MAVLink (≤ 16 characters), e.g. ``ATC_RAT_RLL_P``.
    default : float
    units : str
        One of :data:`UNITS`.
    range : (lo, hi) or None
        Inclusive bounds enforced on set.
    type : ParamType
    values : mapping of value → label, optional (enumerations such as modes)
    bitmask : mapping of bit → label, optional
    increment, user, reboot_required, description
        As in ArduPilot's metadata.
    """

    name: str
    default: float
    units: str = ""
    range: tuple[float, float] | None = None
    type: ParamType = ParamType.REAL32
    values: Mapping[int, str] | None = None
    bitmask: Mapping[int, str] | None = None
    increment: float | None = None
    user: str = "Standard"
    reboot_required: bool = False
    description: str = ""

    def check(self, value: float) -> str | None:
        """Why ``value`` is not acceptable, or None when it is."""
        try:
            value = float(value)
        except (TypeError, ValueError):
            return f"{self.name}: {value!r} is not a number"
        if value != value or value in (float("inf"), float("-inf")):
            return f"{self.name}: value must be finite"
        if self.type != ParamType.REAL32:
            if value != int(value):
                return f"{self.name}: integer parameter, got {value:g}"
            lo, hi = _INT_RANGES[self.type]
            if not lo <= value <= hi:
                return f"{self.name}: {value:g} does not fit {self.type.name}"
        if self.range is not None and not self.range[0] <= value <= self.range[1]:
            return f"{self.name}: {value:g} outside range {self.range[0]:g}..{self.range[1]:g}"
        if self.values is not None and int(value) not in self.values:
            allowed = ", ".join(f"{k}={v}" for k, v in self.values.items())
            return f"{self.name}: {value:g} is not one of {allowed}"
        if self.bitmask is not None:
            allowed_bits = 0
            for bit in self.bitmask:
                allowed_bits |= 1 << bit
            if int(value) & ~allowed_bits:
                return f"{self.name}: {int(value)} sets undefined bits"
        return None

    def to_metadata(self) -> dict:
        """A JSON-ready dict in the shape of ArduPilot's apm.pdef.json entries."""
        out: dict = {"DisplayName": self.name, "Description": self.description, "User": self.user}
        if self.units:
            out["Units"] = self.units
        if self.range is not None:
            out["Range"] = {"low": self.range[0], "high": self.range[1]}
        if self.increment is not None:
            out["Increment"] = self.increment
        if self.values is not None:
            out["Values"] = {str(k): v for k, v in self.values.items()}
        if self.bitmask is not None:
            out["Bitmask"] = {str(k): v for k, v in self.bitmask.items()}
        if self.reboot_required:
            out["RebootRequired"] = True
        out["Default"] = self.default
        out["Type"] = self.type.name
        return out


def param_group(prefix: str, *specs: ParamSpec) -> tuple[ParamSpec, ...]:
    """Prefix every spec's name (``param_group("LOIT_", ParamSpec("SPEED", 5))``)."""
    return tuple(_renamed(s, prefix + s.name) for s in specs)


def _renamed(spec: ParamSpec, name: str) -> ParamSpec:
    from dataclasses import replace

    return replace(spec, name=name)
