"""Helicopter flight modes, numbered as ArduPilot's copter/heli."""

from autopilot.flight.modes.heli.althold import AltHold
from autopilot.flight.modes.heli.auto import Auto
from autopilot.flight.modes.heli.follow import Follow
from autopilot.flight.modes.heli.guided import Guided
from autopilot.flight.modes.heli.land import Land
from autopilot.flight.modes.heli.loiter import Loiter
from autopilot.flight.modes.heli.rtl import Rtl
from autopilot.flight.modes.heli.stabilize import Stabilize
from autopilot.flight.modes.heli.systemid import SystemId

__all__ = ["Stabilize", "AltHold", "Auto", "Guided", "Loiter", "Rtl", "Land", "Follow", "SystemId",
           "HELI_MODES", "HELI_RESERVED"]

HELI_MODES = (Stabilize, AltHold, Auto, Guided, Loiter, Rtl, Land, Follow, SystemId)
# Numbers kept for modes of later issues: set_mode refuses them with this reason.
HELI_RESERVED: dict[int, str] = {}
