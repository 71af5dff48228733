"""Mode registries: number → mode class per vehicle type, with reserved numbers."""

from __future__ import annotations

from dataclasses import dataclass, field

from autopilot.flight.modes.base import Mode

__all__ = ["ModeRegistry", "registry_for"]


@dataclass(frozen=True)
class ModeRegistry:
    """The modes of one vehicle type.

    Attributes
    ----------
    modes : dict number → Mode subclass
    reserved : dict number → name
        Numbers kept for modes of later releases; refused with a clear reason.
    default, auto, guided, rtl, failsafe_land : int
        Mode numbers the controller needs by role.
    """

    modes: dict[int, type[Mode]]
    reserved: dict[int, str] = field(default_factory=dict)
    default: int = 0
    auto: int = 3
    guided: int = 4
    rtl: int = 6
    failsafe_land: int = 9

    def lookup(self, number: int) -> tuple[type[Mode] | None, str]:
        """``(cls, "")`` or ``(None, reason)``."""
        cls = self.modes.get(number)
        if cls is not None:
            return cls, ""
        if number in self.reserved:
            return None, f"mode {self.reserved[number]} ({number}) is reserved and not available yet"
        known = ", ".join(f"{c.name} {n}" for n, c in sorted(self.modes.items()))
        return None, f"unknown mode {number}; available: {known}"

    def names(self) -> dict[int, str]:
        return {n: c.name for n, c in sorted(self.modes.items())}


def registry_for(vehicle_type: str) -> ModeRegistry:
    """The registry of ``"heli"`` or ``"plane"``."""
    if vehicle_type == "heli":
        from autopilot.flight.modes.heli import HELI_MODES, HELI_RESERVED

        return ModeRegistry({m.mode_number: m for m in HELI_MODES}, dict(HELI_RESERVED),
                            default=0, auto=3, guided=4, rtl=6, failsafe_land=9)
    if vehicle_type == "plane":
        from autopilot.flight.modes.plane import PLANE_MODES, PLANE_RESERVED

        return ModeRegistry({m.mode_number: m for m in PLANE_MODES}, dict(PLANE_RESERVED),
                            default=0, auto=10, guided=15, rtl=11, failsafe_land=11)
    raise ValueError(f"unknown vehicle type {vehicle_type!r}; choose heli or plane")
