"""Mission sequencing: order, DO_JUMP repeats, DO_CHANGE_SPEED, reached items, completion."""

import pytest

from autopilot.flight.mission import MissionExecutor, validate_mission
from autopilot.flight.mission import commands as cmd
from autopilot.interface import MissionItem

pytestmark = pytest.mark.timeout(120)


class Recorder:
    def __init__(self, complete_after=1):
        self.started, self.speeds, self.logs = [], [], []
        self.completed = 0

    def executor(self):
        return MissionExecutor(self.start, self.verify, self.speeds.append, self.complete, self.logs.append)

    def start(self, item, seq):
        if item.command == cmd.NAV_LOITER_TURNS:
            return False  # pretend this vehicle cannot fly it
        self.started.append(seq)
        return True

    def verify(self, item, seq):
        return True

    def complete(self):
        self.completed += 1


def wp(n=0.0):
    return MissionItem(command=cmd.NAV_WAYPOINT, lat_deg=1.0 + n, lon_deg=1.0)


def run(ex, steps=50):
    for _ in range(steps):
        ex.update()


def test_items_flown_in_order_and_reported_reached():
    rec = Recorder()
    ex = rec.executor()
    ex.set_items([wp(), wp(1), wp(2), wp(3)])
    assert ex.start()
    run(ex)
    assert rec.started == [1, 2, 3]
    assert ex.drain_reached() == (1, 2, 3)
    assert ex.drain_reached() == ()
    assert ex.finished and rec.completed == 1


def test_do_jump_repeats_then_continues():
    rec = Recorder()
    ex = rec.executor()
    ex.set_items([wp(), wp(1), wp(2), MissionItem(cmd.DO_JUMP, param1=1, param2=2), wp(3)])
    ex.start()
    run(ex)
    assert rec.started == [1, 2, 1, 2, 1, 2, 4]
    assert ex.finished


def test_do_jump_forever_never_finishes():
    rec = Recorder()
    ex = rec.executor()
    ex.set_items([wp(), wp(1), MissionItem(cmd.DO_JUMP, param1=1, param2=-1)])
    ex.start()
    run(ex, 200)
    assert not ex.finished and len(rec.started) == 201  # the start plus one per update


def test_do_change_speed_and_unsupported_items():
    rec = Recorder()
    ex = rec.executor()
    ex.set_items([wp(), MissionItem(cmd.DO_CHANGE_SPEED, param1=1, param2=7.5),
                  MissionItem(cmd.NAV_LOITER_TURNS), MissionItem(183), wp(1)])
    ex.start()
    run(ex)
    assert rec.speeds == [7.5]
    assert rec.started == [4]
    assert any("unsupported" in line for line in rec.logs)


def test_set_current_and_restart():
    rec = Recorder()
    ex = rec.executor()
    ex.set_items([wp(), wp(1), wp(2), wp(3)])
    assert ex.set_current(3)
    assert not ex.set_current(9)
    ex.start()
    run(ex)
    assert rec.started == [3]


def test_item_zero_is_home_and_never_flown():
    rec = Recorder()
    ex = rec.executor()
    ex.set_items([wp()])
    assert not ex.start()
    ex.set_items([wp(), wp(1)])
    ex.start(first=0)
    assert rec.started == [1]


def test_validate_mission():
    assert validate_mission([wp(), wp(1)]) is None
    assert "frame" in validate_mission([wp(), MissionItem(16, frame=1, lat_deg=1.0)])
    assert "globe" in validate_mission([wp(), MissionItem(16, lat_deg=91.0)])
    assert "non-finite" in validate_mission([wp(), MissionItem(16, alt=float("inf"))])
