"""Stepping airframes in time: one vehicle, or a batch as arrays.

:class:`Batch` holds N vehicles of one airframe with a leading axis, so a
Monte Carlo campaign or a swarm costs one compiled loop per step instead of N
Python calls. :class:`Vehicle` is the single-vehicle case.
"""

from __future__ import annotations

import time
from typing import Any, Sequence

import numpy as np

from sim.airframe import Airframe
from sim.errors import SimConfigError
from sim.integrate import rk4_step, rk4_step_batch, rk4_step_batch_parallel
from sim.validation import check_positive

__all__ = ["Vehicle", "Batch", "StepperChoice", "N_WIND", "PARALLEL_MIN", "PROBE_EVERY"]

N_WIND = 6  # wind input: NED wind (3) then body-axis wind (3), m/s
PARALLEL_MIN = 128  # batches at least this large are stepped on every core
PROBE_EVERY = 128  # auto mode: steps between trials of the stepper not in use


class StepperChoice:
    """Picks the serial or the parallel batch stepper by their measured step times.

    Both steppers give bit-identical states, so the choice changes speed only. The
    parallel one wins on idle cores (3–4 M against 1.3 M vehicle-steps/s for 1000
    planes on 2 cores) but collapses when another process holds a core: its
    spin-waiting OpenMP worker and that process take turns by whole scheduler
    slices, and a step took ~7.7 ms instead of ~0.3 ms (0.13 M vehicle-steps/s).
    So the one with the lower mean step time is used, and the other is tried for
    one step every ``probe_every`` steps in case the load has changed. A trial's
    time replaces that stepper's figure (so a stale one, such as a first call's
    compile time, lasts one probe at most); steps of the stepper in use update its
    mean by 1/8, so one slow step (a preempted worker, the pool waking after a
    trial) does not switch on its own while a collapse does within two steps.
    """

    def __init__(self, probe_every: int = PROBE_EVERY):
        self.probe_every = probe_every
        self.mean = {True: None, False: None}  # parallel? -> mean step time (s)
        self.steps = 0
        self._replace = True  # the coming step's time replaces its stepper's mean

    def next_parallel(self) -> bool:
        """Whether the next step should run on every core."""
        par, ser = self.mean[True], self.mean[False]
        if par is None or ser is None:
            self._replace = True
            return par is None
        probe = self.steps % self.probe_every == 0
        self._replace = probe
        return (par <= ser) != probe

    def record(self, parallel: bool, seconds: float) -> None:
        """Account one step of ``seconds`` by the stepper :meth:`next_parallel` chose."""
        old = self.mean[parallel]
        self.mean[parallel] = seconds if self._replace or old is None else old + (seconds - old) / 8.0
        self.steps += 1


def _as_vector(name: str, value: Any, size: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,):
        raise SimConfigError(name, f"expected {size} values, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SimConfigError(name, "must be finite")
    return arr


class Vehicle:
    """One vehicle of ``airframe`` advanced by fixed steps of ``dt`` seconds."""

    def __init__(self, airframe: Airframe, params: Any = None, state: Any = None, dt: float = 0.0025):
        check_positive("dt", dt)
        self.airframe = airframe
        self.params = airframe.default_params() if params is None else params
        self.packed = airframe.pack(self.params)
        self.dt = float(dt)
        self.time = 0.0
        if state is None:
            state = airframe.initial_state(self.params)
        self.state = _as_vector("state", state, airframe.n_states).copy()
        self._zero_wind = np.zeros(N_WIND)

    def step(self, command: Any, wind: Any = None) -> np.ndarray:
        """Advance one step with actuator ``command``; returns the new state."""
        u = _as_vector("command", command, self.airframe.n_inputs)
        w = self._zero_wind if wind is None else _as_vector("wind", wind, N_WIND)
        self.state = rk4_step(self.airframe.derivative_into, self.state, u, self.packed, w, self.dt)
        self.time += self.dt
        return self.state


class Batch:
    """N vehicles of one airframe as arrays with a leading axis.

    Parameters
    ----------
    airframe : Airframe
    n : int
        Number of vehicles.
    params : parameter dataclass or sequence of them, optional
        One set for all, or one per vehicle (Monte Carlo perturbations).
    states : array (n, nx), optional
        Initial states; default each vehicle's ``initial_state``.
    dt : float
        Step (s).
    parallel : bool, optional
        Share the vehicles among the cores (``True``) or not (``False``); by default
        batches of at least ``PARALLEL_MIN`` pick per step by measured speed
        (:class:`StepperChoice`). Either way the trajectories are the same.
    """

    def __init__(self, airframe: Airframe, n: int, params: Any = None,
                 states: Any = None, dt: float = 0.0025, parallel: bool | None = None):
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise SimConfigError("n", f"must be a whole number >= 1, got {n!r}")
        check_positive("dt", dt)
        self.airframe = airframe
        self.n = int(n)
        self.dt = float(dt)
        self.time = 0.0
        if params is None or not isinstance(params, Sequence):
            one = airframe.default_params() if params is None else params
            self.params = [one] * self.n
            self.packed = np.tile(airframe.pack(one), (self.n, 1))
        else:
            if len(params) != self.n:
                raise SimConfigError("params", f"expected {self.n} parameter sets, got {len(params)}")
            self.params = list(params)
            self.packed = np.stack([airframe.pack(p) for p in self.params])
        if states is None:
            states = np.stack([airframe.initial_state(p) for p in self.params])
        states = np.array(states, dtype=float)
        if states.shape != (self.n, airframe.n_states):
            raise SimConfigError("states", f"expected shape {(self.n, airframe.n_states)}, got {states.shape}")
        self.states = np.ascontiguousarray(states)
        self._zero_wind = np.zeros((self.n, N_WIND))
        use_parallel = self.n >= PARALLEL_MIN if parallel is None else bool(parallel)
        self._stepper = rk4_step_batch_parallel if use_parallel else rk4_step_batch
        self._choice = None
        if parallel is None and use_parallel:
            self._choice = StepperChoice()
            # Compile both steppers now (on no rows), not inside the first timed steps.
            empty = np.empty((0, airframe.n_states))
            for stepper in (rk4_step_batch, rk4_step_batch_parallel):
                stepper(airframe.derivative_into, empty, np.empty((0, airframe.n_inputs)),
                        np.empty((0, self.packed.shape[1])), np.empty((0, N_WIND)), self.dt)

    def step(self, commands: Any, winds: Any = None) -> np.ndarray:
        """Advance every vehicle one step; ``commands`` is (n, nu), ``winds`` (n, 6)."""
        us = np.ascontiguousarray(commands, dtype=float)
        if us.shape != (self.n, self.airframe.n_inputs):
            raise SimConfigError("commands", f"expected shape {(self.n, self.airframe.n_inputs)}, got {us.shape}")
        ws = self._zero_wind if winds is None else np.ascontiguousarray(winds, dtype=float)
        if ws.shape != (self.n, N_WIND):
            raise SimConfigError("winds", f"expected shape {(self.n, N_WIND)}, got {ws.shape}")
        if self._choice is None:
            self._stepper(self.airframe.derivative_into, self.states, us, self.packed, ws, self.dt)
        else:
            on_all_cores = self._choice.next_parallel()
            stepper = rk4_step_batch_parallel if on_all_cores else rk4_step_batch
            start = time.perf_counter()
            stepper(self.airframe.derivative_into, self.states, us, self.packed, ws, self.dt)
            self._choice.record(on_all_cores, time.perf_counter() - start)
        self.time += self.dt
        return self.states
