"""Errors raised by offline verification (scenarios, controllers, campaigns).

`VerifyError` derives from the ground station's `GcsError` and from `ValueError`; its
text is one line naming the file and the field, checked before anything runs.
"""

from gcs.errors import GcsError

__all__ = ["VerifyError", "ScenarioError", "ControllerMismatch"]


class VerifyError(GcsError, ValueError):
    """Bad input to a verification run (scenario, controller, campaign options)."""


class ScenarioError(VerifyError):
    """A scenario file is malformed; names the file and the field.

    Parameters
    ----------
    source : str
        File (or ``"<dict>"``) the scenario came from.
    field : str
        Dotted path of the offending field, e.g. ``"gust.amplitude"``.
    reason : str
    """

    def __init__(self, source, field, reason):
        self.source = str(source)
        self.field = field
        self.reason = reason
        super().__init__(f"{self.source}: field {field!r}: {reason}")


class ControllerMismatch(VerifyError):
    """A controller does not fit the airframe, the loop or the scenario it is asked to fly."""
