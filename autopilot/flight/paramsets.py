"""Typed parameter sets bound to the live :class:`~autopilot.params.ParamStore`.

Each controller declares a frozen dataclass of its gains and a
:func:`~autopilot.params.param_group` of specs whose names are the prefix plus
the upper-cased field name (``PidGains.imax`` under ``ATC_RAT_RLL_`` is
``ATC_RAT_RLL_IMAX``). The controller reads plain attributes in its loop; a
:class:`BoundParams` rebuilds the dataclass whenever one of its parameters is
set, so a PARAM_SET takes effect at the next tick without a dictionary lookup
per gain per tick.
"""

from __future__ import annotations

import dataclasses
from typing import Generic, TypeVar

from autopilot.params import ParamStore

__all__ = ["load_params", "BoundParams", "param_names"]

T = TypeVar("T")


def param_names(cls: type, prefix: str) -> dict[str, str]:
    """Field name → parameter name for dataclass ``cls`` under ``prefix``."""
    return {f.name: prefix + f.name.upper() for f in dataclasses.fields(cls)}


def load_params(store: ParamStore, cls: type[T], prefix: str) -> T:
    """An instance of ``cls`` with every field read from ``store``."""
    values = {}
    for fname, pname in param_names(cls, prefix).items():
        value = store.get(pname)
        ftype = next(f.type for f in dataclasses.fields(cls) if f.name == fname)
        values[fname] = int(value) if ftype in ("int", int) else value
    return cls(**values)


class BoundParams(Generic[T]):
    """``value`` always reflects the store: rebuilt after any change to one of its names."""

    def __init__(self, store: ParamStore, cls: type[T], prefix: str):
        self._store = store
        self._cls = cls
        self._prefix = prefix
        self._names = frozenset(param_names(cls, prefix).values())
        self.value: T = load_params(store, cls, prefix)
        store.subscribe(self._changed)

    def _changed(self, name: str, value: float) -> None:
        if name in self._names:
            self.value = load_params(self._store, self._cls, self._prefix)
