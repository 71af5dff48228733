"""Separation (AVD_*): two helicopters commanded to one point never get closer than the minimum.

Both fly in one swarm process in lockstep on the simulator, each knowing the
other only from its GLOBAL_POSITION_INT (the shared traffic table); distances
are the simulator's true ones. Figures print with ``-s``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.flight.avoidance import closest_approach, closing_limit
from autopilot.swarm import Swarm, SwarmConfig

pytestmark = pytest.mark.timeout(120)

MIN_SEPARATION = 5.0


@pytest.mark.timeout(10)
def test_closest_approach_and_closing_limit():
    assert closest_approach((10.0, 0.0), (-2.0, 0.0), 10.0) == pytest.approx(0.0)   # head-on
    assert closest_approach((10.0, 3.0), (-2.0, 0.0), 10.0) == pytest.approx(3.0)   # passes 3 m off
    assert closest_approach((10.0, 3.0), (-2.0, 0.0), 2.0) == pytest.approx(math.hypot(6.0, 3.0))
    assert closest_approach((10.0, 0.0), (2.0, 0.0), 10.0) == pytest.approx(10.0)   # opening
    assert closing_limit(0.0, 2.5) == 0.0
    assert closing_limit(-0.5, 2.5) < 0.0 and closing_limit(-50.0, 2.5) == -1.0      # pushed out, gently
    assert closing_limit(8.0, 2.5) <= math.sqrt(2 * 2.5 * 8.0)                        # can still brake


def _converge(action: int | None, scenario: str, seconds: float = 30.0):
    """Two helis 40 m apart, commanded to one point (or to swap places); returns (dmin, texts)."""
    swarm = Swarm(SwarmConfig(count=2, links=(), lockstep=True, grid_spacing=40.0, seed=3))
    try:
        for r in swarm.runners:
            r.params.set("AVD_ENABLE", 0 if action is None else 1)
            if action is not None:
                r.params.set("AVD_F_ACTION", action)
                r.params.set("AVD_F_DIST_XY", MIN_SEPARATION)
        swarm.run_for(3.0)
        for r in swarm.runners:
            assert r.flight.arm().ok and r.flight.takeoff(10.0).ok
        assert swarm.run_until(lambda s: all(not r.flight.mode.taking_off for r in s.runners), 30.0)
        # vehicle 1 at (0, 0), vehicle 2 at (0, 40) about vehicle 1's home
        goals = [(0.0, 20.0), (0.0, 20.0)] if scenario == "same point" else [(0.0, 40.0), (0.0, 0.0)]
        for r, home, goal in zip(swarm.runners, swarm.home_offsets, goals):
            assert r.flight.set_position_target(goal[0] - home[0], goal[1] - home[1], -10.0,
                                                None, None, None, None).ok
        dmin = math.inf
        for _ in range(int(seconds / 0.1)):
            swarm.run_for(0.1)
            p = swarm.true_positions_ned()
            dmin = min(dmin, float(np.hypot(*(p[0, :2] - p[1, :2]))))
        texts = [text for r in swarm.runners for _, _, text in r.flight.messages if text.startswith("Avoid")]
        return dmin, texts
    finally:
        swarm.close()


@pytest.mark.timeout(120)
@pytest.mark.parametrize("action, word", [(3, "slowing"), (6, "holding")])
def test_two_vehicles_sent_to_one_point_keep_the_minimum_distance(action, word):
    dmin, texts = _converge(action, "same point")
    print(f"\nAVD_F_ACTION {action}: closest {dmin:.2f} m (minimum {MIN_SEPARATION:g} m); {texts[:2]}")
    assert dmin >= MIN_SEPARATION
    assert any(t.startswith("Avoid: system") and t.endswith(word) for t in texts)   # STATUSTEXT


@pytest.mark.timeout(120)
def test_head_on_swap_keeps_the_minimum_distance():
    dmin, texts = _converge(3, "swap", seconds=20.0)
    print(f"\nhead-on swap: closest {dmin:.2f} m")
    assert dmin >= MIN_SEPARATION
    assert texts


@pytest.mark.timeout(120)
@pytest.mark.parametrize("action", [None, 1])
def test_without_acting_they_do_close_in(action):
    """The scenario is a real conflict: disabled, or report-only, the two meet."""
    dmin, texts = _converge(action, "same point", seconds=20.0)
    print(f"\nAVD {'off' if action is None else 'report only'}: closest {dmin:.2f} m")
    assert dmin < 2.0
    if action is None:
        assert texts == []
    else:
        assert any(t.startswith("Avoid: system 2") or t.startswith("Avoid: system 1") for t in texts)
