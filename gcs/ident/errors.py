"""Errors of the identification pipeline.

Every problem a user can meet with a log or a request is an `IdentError`, which is a
`ValueError` (and a `gcs.errors.GcsError`), and names what is wrong in one line: the
command line prints ``str(error)`` and nothing else.
"""

from gcs.errors import GcsError

__all__ = [
    "IdentError",
    "MissingFieldError",
    "NoExcitationError",
    "RecordTooShortError",
    "BadSamplesError",
    "LowCoherenceError",
    "FitError",
]


class IdentError(GcsError, ValueError):
    """Base class: the data or the request cannot give a meaningful model."""


class MissingFieldError(IdentError):
    """A signal the request names is not in the log.

    Parameters
    ----------
    name : str
        The missing signal.
    available : sequence of str
        Signals the log does hold (a few are quoted in the message).
    """

    def __init__(self, name, available=()):
        self.name = name
        self.available = tuple(available)
        shown = ", ".join(sorted(self.available)[:12])
        more = " ..." if len(self.available) > 12 else ""
        super().__init__(f"signal {name!r} is not in the log (available: {shown}{more})")


class NoExcitationError(IdentError):
    """The selected data holds no usable excitation (no sweep, flat input)."""


class RecordTooShortError(IdentError):
    """The record is too short for the requested frequency band or model."""


class BadSamplesError(IdentError):
    """NaNs, non-increasing time stamps or time jumps in the selected data."""


class LowCoherenceError(IdentError):
    """Too few frequency points reach the coherence threshold to fit a model."""


class FitError(IdentError):
    """The optimiser failed or returned a model that does not describe the data."""
