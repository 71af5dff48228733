"""Errors raised by controller synthesis.

`SynthesisError` derives from the ground station's `GcsError` and from `ValueError`,
so callers may catch either; every message names the quantity that is wrong.
"""

from gcs.errors import GcsError

__all__ = ["SynthesisError", "GateFailure"]


class SynthesisError(GcsError, ValueError):
    """A specification, weight, model or design problem cannot be met or is malformed."""


class GateFailure(SynthesisError):
    """A design failed the verification gate; ``report`` holds every check.

    Parameters
    ----------
    report : gcs.synth.gate.GateReport
        The full report (the failed checks are listed in the message).
    """

    def __init__(self, report):
        self.report = report
        failed = "; ".join(c.describe() for c in report.failed)
        super().__init__(f"design refused by the verification gate: {failed}")
