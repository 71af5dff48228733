"""Flight modes: one class per ArduPilot mode, found through a registry by number."""

from autopilot.flight.modes.base import Mode
from autopilot.flight.modes.registry import ModeRegistry, registry_for

__all__ = ["Mode", "ModeRegistry", "registry_for"]
