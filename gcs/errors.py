"""Errors raised by the ground station.

Every error a user can meet derives from `GcsError` and from the builtin that fits it,
so callers can catch either. Service-specific errors (param, mission, command) live in
their service modules and derive from these.
"""

__all__ = [
    "os_error_text",
    "GcsError",
    "ConnectionStringError",
    "LinkError",
    "LinkLostError",
    "VehicleNotFoundError",
    "OperationTimeout",
    "FileFormatError",
    "UnknownModeError",
    "RouteError",
]


class GcsError(Exception):
    """Base class of every ground-station error.

    Its text is always one printable line: messages often quote user data (file keys,
    packet fields) and a newline or control character there would break the one-line
    report a user sees.
    """

    def __str__(self):
        text = super().__str__()
        if text.isprintable():
            return text
        return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class ConnectionStringError(GcsError, ValueError):
    """A connection string could not be parsed.

    Parameters
    ----------
    url : str
        The offending connection string.
    reason : str
        What is wrong with it.
    """

    def __init__(self, url, reason):
        self.url = url
        self.reason = reason
        super().__init__(f"bad connection string {url!r}: {reason}")


class LinkError(GcsError, ConnectionError):
    """A link could not be opened or failed while open."""


class LinkLostError(LinkError):
    """The vehicle stopped sending heartbeats during an operation."""


class VehicleNotFoundError(GcsError, TimeoutError):
    """No heartbeat from the requested system id arrived in time."""


class OperationTimeout(GcsError, TimeoutError):
    """A protocol operation ran out of retries without an answer."""


class FileFormatError(GcsError, ValueError):
    """A file could not be read; names the place and the field.

    Parameters
    ----------
    path : str
        The file.
    line : int or None
        1-based line number (byte offset for binary files), if known.
    field : str or None
        The field that is wrong, if known.
    reason : str
        What is wrong.
    """

    def __init__(self, path, line, field, reason):
        self.path = str(path)
        self.line = line
        self.field = field
        self.reason = reason
        where = self.path
        if line is not None:
            where += f", line {line}"
        if field is not None:
            where += f", field {field!r}"
        super().__init__(f"{where}: {reason}")


class UnknownModeError(GcsError, ValueError):
    """A flight mode name is not valid for the vehicle type.

    Parameters
    ----------
    name : str
        The requested mode.
    valid : list of str
        The mode names this vehicle type knows.
    """

    def __init__(self, name, valid):
        self.name = name
        self.valid = sorted(valid)
        super().__init__(f"unknown mode {name!r}; valid modes: {', '.join(self.valid)}")


class RouteError(GcsError, ValueError):
    """A terrain route cannot be planned or smoothed, or its specification is malformed.

    Parameters
    ----------
    reason : str
        What is wrong, naming the field (``RouteSpec.clearance_m``) or the place on the
        route (leg, distance along it, north/east) and by how much.
    field : str or None
        The specification field at fault, if any.
    """

    def __init__(self, reason, field=None):
        self.reason = reason
        self.field = field
        super().__init__(reason if field is None else f"{field}: {reason}")


def os_error_text(exc: OSError) -> str:
    """One line for a file that cannot be read or written: ``cannot access PATH: reason``."""
    name = f" {exc.filename}" if getattr(exc, "filename", None) else ""
    return f"cannot access{name}: {exc.strerror or exc}"
