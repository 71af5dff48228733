"""Mission execution: item sequencing and the MAV_CMD numbers it understands."""

from autopilot.flight.mission import commands
from autopilot.flight.mission.executor import MissionExecutor, validate_mission

__all__ = ["MissionExecutor", "validate_mission", "commands"]
