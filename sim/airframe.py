"""What every airframe provides, and the registry that finds one by name.

An airframe is a compiled derivative plus the names and parameter set that
describe it. ``sim.helicopter`` and ``sim.fixedwing`` each define one
``AIRFRAME``; :func:`get_airframe` looks them up by the name users type
(``heli``, ``plane``).
"""

from __future__ import annotations

import dataclasses
import importlib
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from sim.errors import SimConfigError

__all__ = ["Airframe", "get_airframe", "AIRFRAME_NAMES"]

# Name → module defining ``AIRFRAME``; imported lazily so one airframe's compile
# cost is not paid by users of the other.
_MODULES = {"heli": "sim.helicopter", "plane": "sim.fixedwing"}
AIRFRAME_NAMES = tuple(_MODULES)


@dataclass(frozen=True)
class Airframe:
    """One airframe type.

    Attributes
    ----------
    name : str
        Registry name (``heli`` or ``plane``).
    state_names, input_names : tuple of str
        Meaning of each entry of the state and command vectors.
    input_limits : tuple of (lo, hi)
        Command range for each input (commands are clipped by the actuators).
    derivative : numba function
        ``f(x, u, p, wind) -> xdot`` with ``p = pack(params)``.
    derivative_into : numba function
        The same, writing into a given array: ``f(x, u, p, wind, out)`` (what the
        integrator calls, so a step allocates nothing).
    advance : numba function
        ``advance(x, u, p, winds, dt, work)``: one RK4 step of ``dt`` in place per row of
        ``winds``, the hot loop of a runner (see `sim.helicopter.model.advance`).
    params_type : type
        Dataclass of physical parameters; ``params_type()`` is the default set.
    pack : callable
        Validates a parameter dataclass and returns the packed float vector.
    initial_state : callable
        ``initial_state(params, ...) -> x`` resting state used when none is given.
    """

    name: str
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    input_limits: tuple[tuple[float, float], ...]
    derivative: Any
    derivative_into: Any
    advance: Any
    params_type: type
    pack: Callable[[Any], np.ndarray]
    initial_state: Callable[..., np.ndarray]

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def n_inputs(self) -> int:
        return len(self.input_names)

    def default_params(self) -> Any:
        return self.params_type()

    def with_params(self, params: Any = None, **changes: Any) -> Any:
        """A parameter set: the default (or ``params``) with ``changes`` applied."""
        base = self.default_params() if params is None else params
        names = {f.name for f in dataclasses.fields(base)}
        for key in changes:
            if key not in names:
                raise SimConfigError(key, f"not a parameter of airframe {self.name!r}")
        return dataclasses.replace(base, **changes)


def get_airframe(name: str) -> Airframe:
    """The airframe registered as ``name``.

    Raises
    ------
    SimConfigError
        if no airframe has that name.
    """
    module = _MODULES.get(name)
    if module is None:
        raise SimConfigError(
            "airframe", f"unknown airframe {name!r}; choose one of {', '.join(AIRFRAME_NAMES)}"
        )
    return importlib.import_module(module).AIRFRAME
