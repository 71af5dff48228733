"""Checks for parameter dataclasses, shared by every sim module.

A parameter set declares its limits next to its fields with
``field(metadata={"range": (lo, hi)})``; :func:`validate_params` checks that every
number is finite and inside its range and names the offending field.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from sim.errors import SimConfigError

__all__ = ["validate_params", "check_positive", "check_finite", "bounded"]


def bounded(default: Any, lo: float | None = None, hi: float | None = None, **kwargs):
    """A dataclass field with an inclusive range checked by :func:`validate_params`."""
    return dataclasses.field(default=default, metadata={"range": (lo, hi)}, **kwargs)


def check_finite(name: str, value: Any) -> None:
    """Raise :class:`SimConfigError` unless ``value`` (scalar or sequence) is all finite."""
    values = value if isinstance(value, (tuple, list)) else (value,)
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise SimConfigError(name, f"must be a number, got {v!r}")
        if not math.isfinite(v):
            raise SimConfigError(name, f"must be finite, got {v!r}")


def check_positive(name: str, value: float) -> None:
    """Raise :class:`SimConfigError` unless ``value`` is a finite number > 0."""
    check_finite(name, value)
    if value <= 0:
        raise SimConfigError(name, f"must be > 0, got {value!r}")


def validate_params(params: Any, prefix: str = "") -> None:
    """Check every numeric field of a parameter dataclass (recursing into nested ones).

    Raises
    ------
    SimConfigError
        naming ``prefix.field`` for the first non-finite or out-of-range value.
    """
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        name = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            validate_params(value, prefix=f"{name}.")
            continue
        if isinstance(value, str) or value is None:
            continue
        check_finite(name, value)
        lo, hi = f.metadata.get("range", (None, None))
        values = value if isinstance(value, (tuple, list)) else (value,)
        for v in values:
            if lo is not None and v < lo:
                raise SimConfigError(name, f"must be >= {lo}, got {v!r}")
            if hi is not None and v > hi:
                raise SimConfigError(name, f"must be <= {hi}, got {v!r}")
