"""Parameters with metadata, declared next to their owners (as ArduPilot does)."""

from autopilot.params.spec import ParamSpec, ParamType, param_group
from autopilot.params.store import ParamStore, ParamError

__all__ = ["ParamSpec", "ParamType", "param_group", "ParamStore", "ParamError"]
