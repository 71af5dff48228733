"""Plane following by guided updates: a ground station streams a moving target at 10 Hz.

The plane has no FOLLOW mode; a ground station (``gcs formation``) sends the
leader's position plus offset as SET_POSITION_TARGET_GLOBAL_INT and COMMAND_INT
DO_REPOSITION. Each update re-centres the GUIDED loiter without resetting the
controllers, so a target moving smoothly gives a smooth bank demand.
"""

from __future__ import annotations

import math

import pytest

from autopilot.mavlink import MavlinkEndpoint
from autopilot.mavlink.wire import mavlink as M
from autopilot.runner import Runner, RunnerConfig

from tests.autopilot.mavlink.helpers import MemoryLink, packet

pytestmark = pytest.mark.timeout(120)

ALT = 100.0
POSITION_ONLY = 0b110111111000  # ignore velocity, acceleration, yaw and yaw rate


def _target_messages(fc, north: float, east: float, k: int):
    lat, lon, _ = fc.home.to_geodetic(north, east, 0.0)
    if k % 2:
        return M.MAVLink_command_int_message(1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                             M.MAV_CMD_DO_REPOSITION, 0, 0, -1.0, 0.0, 0.0, math.nan,
                                             int(round(lat * 1e7)), int(round(lon * 1e7)), ALT)
    return M.MAVLink_set_position_target_global_int_message(
        0, 1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, POSITION_ONLY, int(round(lat * 1e7)),
        int(round(lon * 1e7)), ALT, 0, 0, 0, 0, 0, 0, 0, 0)


@pytest.mark.timeout(120)
def test_rapid_guided_updates_of_a_moving_target_are_flown_smoothly():
    link = MemoryLink(sysid=1)
    runner = Runner(RunnerConfig(frame="plane", airborne=True, links=(), lockstep=True, seed=2),
                    endpoint_factory=lambda f, p, c: MavlinkEndpoint(f, p, 1, [link], c))
    fc = runner.flight
    assert runner.run_until(lambda r: fc.nav.health.ok, timeout=10.0)
    assert fc.arm().ok and fc.set_mode(15).ok
    north, east, speed = 300.0, 0.0, 15.0         # a leader 300 m ahead, flying east at 15 m/s
    jumps, heights, dists, prev = [], [], [], None
    for k in range(400):                             # 40 s, one update every 0.1 s
        east += speed * 0.1
        link.inject(packet(_target_messages(fc, north, east, k)))
        for _ in range(10):
            runner.step()
            roll = fc.pilot.nav_roll
            if prev is not None and k >= 20:         # after the first turn towards the target
                jumps.append(abs(roll - prev))
            prev = roll
        p = runner.true_position_ned
        heights.append(-p[2])
        dists.append(math.hypot(p[0] - north, p[1] - east))
    acks = link.sent.of("COMMAND_ACK")
    radius = fc.params.get("WP_LOITER_RAD")
    late = dists[200:]                               # the last 20 s: circling the moving target
    print(f"\nplane guided at 10 Hz: bank-demand step max {math.degrees(max(jumps)):.2f} deg, "
          f"height {min(heights[100:]):.1f}..{max(heights[100:]):.1f} m, "
          f"{min(late):.0f}..{max(late):.0f} m from the target (loiter radius {radius:g} m)")
    assert fc.mode.name == "GUIDED"
    assert len(acks) == 200 and all(a.result == M.MAV_RESULT_ACCEPTED for a in acks)
    assert not [t for t in link.sent.texts() if "refused" in t]
    assert math.degrees(max(jumps)) < 5.0            # no controller reset at an update
    assert all(abs(h - ALT) < 8.0 for h in heights[100:])  # as with a fixed target (the first turn)
    assert max(late) < 3.0 * radius and sum(late) / len(late) < 2.0 * radius  # keeps up with it
