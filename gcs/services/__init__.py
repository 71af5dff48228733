"""MAVLink service clients, one module per service (param, mission, command, telemetry)."""

__all__ = []
