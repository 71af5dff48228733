"""The flight-mode base class: one subclass per ArduPilot mode (as ArduCopter's ``Mode``).

A mode holds little control law: ``run`` feeds targets to the vehicle's shared
controllers (``fc.pilot``) at the control rate. Capability predicates are class
attributes so :meth:`FlightController.set_mode` can check them before entering.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, ClassVar

if TYPE_CHECKING:  # pragma: no cover - typing only
    from autopilot.flight.controller import FlightController

__all__ = ["Mode"]


class Mode(ABC):
    """One flight mode.

    Class attributes
    ----------------
    mode_number : int
        ArduPilot ``custom_mode`` number (stable: ground stations key on it).
    name : str
        Upper-case name as ground stations show it.
    requires_position : bool
        Needs a healthy position estimate to be entered.
    allows_arming : bool
        The vehicle may be armed in this mode.
    guided : bool
        Position-controlled (reported as MAV_MODE_FLAG_GUIDED_ENABLED).
    """

    mode_number: ClassVar[int]
    name: ClassVar[str]
    requires_position: ClassVar[bool] = False
    allows_arming: ClassVar[bool] = True
    guided: ClassVar[bool] = False

    def __init__(self, fc: "FlightController"):
        self.fc = fc

    def enter(self) -> str | None:
        """Prepare to fly; return a refusal reason to stay in the old mode."""
        return None

    @abstractmethod
    def run(self, dt: float) -> None:
        """One control step: set the pilot's targets/outputs."""

    def exit(self) -> None:
        """Leave the mode (release anything it holds)."""

    # Navigation figures for telemetry (NAV_CONTROLLER_OUTPUT); overridden by
    # modes that fly to a point.
    def nav_target(self) -> tuple[float, float, float] | None:
        """The point being flown to (estimator NED), if any."""
        return None
