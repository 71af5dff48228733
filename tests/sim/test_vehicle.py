"""Stepping airframes: batch equals single runs, seeds repeat, bad input is named."""

import numpy as np
import pytest

from sim.airframe import AIRFRAME_NAMES, get_airframe
from sim.errors import SimConfigError
from sim.vehicle import Batch, Vehicle

pytestmark = pytest.mark.timeout(120)


def _trim(name):
    if name == "heli":
        from sim.helicopter import trim_hover

        trim = trim_hover(get_airframe(name).default_params())
    else:
        from sim.fixedwing import trim_level

        trim = trim_level(get_airframe(name).default_params(), airspeed=25.0, altitude=100.0)
    return trim.state, trim.command


@pytest.mark.parametrize("parallel", [False, True])
@pytest.mark.parametrize("name", AIRFRAME_NAMES)
def test_batch_of_n_equals_n_single_runs(name, parallel):
    airframe = get_airframe(name)
    x0, u0 = _trim(name)
    rng = np.random.default_rng(7)
    n, steps = 5, 400
    commands = u0 + 0.05 * rng.standard_normal((steps, n, airframe.n_inputs))
    winds = 0.5 * rng.standard_normal((steps, n, 6))
    batch = Batch(airframe, n, states=np.tile(x0, (n, 1)), parallel=parallel)
    singles = [Vehicle(airframe, state=x0) for _ in range(n)]
    for k in range(steps):
        batch.step(commands[k], winds[k])
        for i, vehicle in enumerate(singles):
            vehicle.step(commands[k, i], winds[k, i])
    assert np.array_equal(batch.states, np.stack([v.state for v in singles]))


@pytest.mark.parametrize("name", AIRFRAME_NAMES)
def test_same_inputs_give_identical_runs(name):
    airframe = get_airframe(name)
    x0, u0 = _trim(name)

    def run(seed):
        rng = np.random.default_rng(seed)
        v = Vehicle(airframe, state=x0)
        for _ in range(200):
            v.step(u0 + 0.02 * rng.standard_normal(airframe.n_inputs))
        return v.state

    assert np.array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


def test_unknown_airframe_is_named():
    with pytest.raises(SimConfigError, match="airframe.*'blimp'"):
        get_airframe("blimp")


@pytest.mark.parametrize("dt", [0.0, -0.01, float("nan")])
def test_bad_time_step_is_refused(dt):
    with pytest.raises(SimConfigError, match="dt"):
        Vehicle(get_airframe("heli"), dt=dt)
    with pytest.raises(SimConfigError, match="dt"):
        Batch(get_airframe("plane"), 3, dt=dt)


def test_bad_command_shape_and_values_are_refused():
    v = Vehicle(get_airframe("heli"))
    with pytest.raises(SimConfigError, match="command"):
        v.step([0.0, 0.0])
    with pytest.raises(SimConfigError, match="command"):
        v.step([0.0, float("nan"), 0.0, 0.0])
    with pytest.raises(SimConfigError, match="^n"):
        Batch(get_airframe("heli"), 0)


def test_unknown_parameter_name_is_refused():
    airframe = get_airframe("plane")
    with pytest.raises(SimConfigError, match="wingspan_ft"):
        airframe.with_params(wingspan_ft=9.0)
