"""Errors raised by the simulator."""

__all__ = ["SimError", "SimConfigError"]


class SimError(Exception):
    """Base class of every simulator error."""


class SimConfigError(SimError, ValueError):
    """A parameter, option or input is invalid; the message names the field."""

    def __init__(self, field: str, reason: str):
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}")
