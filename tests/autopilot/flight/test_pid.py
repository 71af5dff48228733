"""PID: proportional/feed-forward action, integrator limits and conditional integration."""

import math

import pytest

from autopilot.flight.control.pid import Pid, PidGains, pid_specs
from autopilot.params import ParamStore

pytestmark = pytest.mark.timeout(120)


def gains(**kw):
    base = dict(p=1.0, i=1.0, d=0.0, ff=0.0, imax=0.5, fltd=0.0)
    base.update(kw)
    return PidGains(**base)


def test_proportional_and_feed_forward():
    pid = Pid(gains(i=0.0, ff=0.5))
    assert math.isclose(pid.update(2.0, 1.0, 0.01), 1.0 * 1.0 + 0.5 * 2.0)


def test_integrator_clamped_to_imax():
    pid = Pid(gains())
    for _ in range(1000):
        pid.update(1.0, 0.0, 0.01)
    assert math.isclose(pid.integrator, 0.5)


def test_integrator_does_not_wind_into_saturation():
    pid = Pid(gains(imax=10.0))
    for _ in range(500):
        out = pid.update(1.0, 0.0, 0.01, out_max=1.2)
    assert out == 1.2
    # The integrator stopped once P + I reached the limit instead of running to imax.
    assert pid.integrator <= 0.2 + 0.011
    # ...so it recovers at once when the error reverses.
    assert pid.update(-1.0, 0.0, 0.01, out_max=1.2) < 0.0


def test_limit_flag_freezes_growth_but_allows_unwinding():
    pid = Pid(gains(imax=10.0))
    pid.update(1.0, 0.0, 0.1)
    held = pid.integrator
    pid.update(1.0, 0.0, 0.1, limit=True)
    assert pid.integrator == held
    pid.update(-1.0, 0.0, 0.1, limit=True)
    assert pid.integrator < held


def test_non_finite_error_keeps_last_output():
    pid = Pid(gains())
    out = pid.update(1.0, 0.0, 0.01)
    assert pid.update(float("nan"), 0.0, 0.01) == out
    assert math.isfinite(pid.integrator)


def test_gains_follow_parameter_changes():
    from autopilot.flight.paramsets import BoundParams

    store = ParamStore([pid_specs("TST_", 1.0, 0.0, 0.0)])
    bound = BoundParams(store, PidGains, "TST_")
    pid = Pid(lambda: bound.value)
    assert pid.update(1.0, 0.0, 0.01) == 1.0
    store.set("TST_P", 2.0, persist=False)
    assert pid.update(1.0, 0.0, 0.01) == 2.0
