"""Plane flight modes, numbered as ArduPilot's plane."""

from autopilot.flight.modes.plane.auto import Auto
from autopilot.flight.modes.plane.fbwa import Fbwa
from autopilot.flight.modes.plane.guided import Guided
from autopilot.flight.modes.plane.loiter import Loiter
from autopilot.flight.modes.plane.manual import Manual
from autopilot.flight.modes.plane.rtl import Rtl
from autopilot.flight.modes.plane.takeoff import Takeoff

__all__ = ["Manual", "Fbwa", "Auto", "Rtl", "Loiter", "Takeoff", "Guided", "PLANE_MODES", "PLANE_RESERVED"]

PLANE_MODES = (Manual, Fbwa, Auto, Rtl, Loiter, Takeoff, Guided)
PLANE_RESERVED: dict[int, str] = {}
