"""Errors raised by the vehicle's MAVLink endpoint."""

from __future__ import annotations

__all__ = ["LinkConfigError", "LinkOpenError"]


class LinkConfigError(ValueError):
    """A connection string is malformed; the message shows the accepted forms."""


class LinkOpenError(OSError):
    """A link could not be opened (port in use, serial device missing, ...)."""
