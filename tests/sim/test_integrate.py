"""The batch steppers: the parallel one's row blocks step every row as the serial one does."""

import numpy as np
import pytest

from sim.airframe import get_airframe
from sim.integrate import rk4_step_batch, rk4_step_batch_parallel

pytestmark = pytest.mark.timeout(120)


@pytest.mark.parametrize("n", [1, 2, 3, 129])
def test_parallel_blocks_step_every_row_as_the_serial_stepper_does(n):
    plane = get_airframe("plane")
    rng = np.random.default_rng(11)
    x0 = plane.initial_state(plane.default_params())
    states = np.tile(x0, (n, 1))
    states[:, 3] = 20.0 + rng.uniform(0.0, 5.0, n)  # every row different
    us = rng.uniform(0.0, 0.5, (n, plane.n_inputs))
    ps = np.tile(plane.pack(plane.default_params()), (n, 1))
    winds = rng.normal(0.0, 1.0, (n, 6))
    serial, parallel = states.copy(), states.copy()
    for _ in range(20):
        rk4_step_batch(plane.derivative_into, serial, us, ps, winds, 0.0025)
        rk4_step_batch_parallel(plane.derivative_into, parallel, us, ps, winds, 0.0025)
    assert not np.any(np.all(serial == states, axis=1))  # every row moved
    assert np.array_equal(parallel, serial)



def _drive(choice, costs, steps):
    """Run ``choice`` for ``steps`` steps with a fixed time per stepper; the choices made."""
    made = []
    for _ in range(steps):
        parallel = choice.next_parallel()
        choice.record(parallel, costs[parallel])
        made.append(parallel)
    return made


def test_auto_batch_keeps_to_the_faster_stepper_and_retries_the_other():
    from sim.vehicle import StepperChoice

    choice = StepperChoice(probe_every=16)
    made = _drive(choice, {True: 0.3e-3, False: 0.8e-3}, 64)  # idle cores: parallel wins
    assert made[:2] == [True, False]  # each measured once
    assert made.count(False) == 1 + 3  # then only the probes at steps 16, 32, 48
    made = _drive(choice, {True: 7.7e-3, False: 0.8e-3}, 64)  # a core taken: parallel collapses
    assert sum(made[:16]) <= 2  # out within two steps (after a probe of the serial one)
    assert sum(made[16:]) == 3  # parallel retried once per probe interval
    made = _drive(choice, {True: 0.3e-3, False: 0.8e-3}, 32)  # load gone: back at the next probe
    assert all(made[-15:])


def test_one_slow_parallel_step_does_not_switch_the_batch_to_serial():
    from sim.vehicle import StepperChoice

    choice = StepperChoice(probe_every=1000)
    _drive(choice, {True: 0.3e-3, False: 0.8e-3}, 10)
    choice.record(choice.next_parallel(), 3.0e-3)  # a preempted worker
    assert _drive(choice, {True: 0.3e-3, False: 0.8e-3}, 10) == [True] * 10


@pytest.mark.parametrize("name", ["heli", "plane"])
def test_auto_batch_steps_as_the_fixed_steppers_do(name):
    from sim.vehicle import PARALLEL_MIN, Batch

    airframe = get_airframe(name)
    rng = np.random.default_rng(5)
    n = PARALLEL_MIN
    x0 = np.tile(airframe.initial_state(airframe.default_params()), (n, 1))
    x0[:, 3] += rng.uniform(0.0, 3.0, n)
    batches = [Batch(airframe, n, states=x0, parallel=mode) for mode in (None, True, False)]
    assert batches[0]._choice is not None  # auto: switches between the two
    for k in range(300):  # past two probes
        us = rng.uniform(0.0, 0.5, (n, airframe.n_inputs))
        for batch in batches:
            batch.step(us)
    assert np.array_equal(batches[0].states, batches[1].states)
    assert np.array_equal(batches[0].states, batches[2].states)
