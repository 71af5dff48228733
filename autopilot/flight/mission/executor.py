"""Mission sequencing (as ArduPilot's AP_Mission): which item runs, jumps, completion.

The executor knows the order of items, not how to fly them: the AUTO mode of
each vehicle passes ``start_nav(item)`` (begin a NAV command; False if it
cannot) and ``verify_nav(item)`` (is it complete?). DO commands run at once
when the sequence reaches them: DO_CHANGE_SPEED through ``change_speed``,
DO_JUMP here, with its repeat count (−1 repeats for ever). Item 0 is home and
is never flown. Reached NAV items are queued for MISSION_ITEM_REACHED.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

from autopilot.flight.mission import commands as cmd
from autopilot.interface import MissionItem

__all__ = ["MissionExecutor", "validate_mission"]

MAX_DO_STEPS = 64  # DO commands processed in one advance before giving up (jump loops)


def validate_mission(items: Sequence[MissionItem]) -> str | None:
    """Why ``items`` cannot be flown as a mission, or None."""
    for seq, item in enumerate(items):
        values = (item.param1, item.param2, item.param3, item.param4, item.lat_deg, item.lon_deg, item.alt)
        if not all(math.isfinite(v) for v in values):
            return f"item {seq}: non-finite value"
        if item.command in cmd.NAV_COMMANDS:
            if item.frame not in cmd.SUPPORTED_FRAMES:
                return f"item {seq}: frame {item.frame} not supported"
            if not -90.0 <= item.lat_deg <= 90.0 or not -180.0 <= item.lon_deg <= 180.0:
                return f"item {seq}: position outside the globe"
        if item.command == cmd.DO_JUMP:
            target = int(item.param1)
            if not 1 <= target < len(items):
                return f"item {seq}: DO_JUMP to {target} outside 1..{len(items) - 1}"
    return None


class MissionExecutor:
    """Runs a mission's items in order.

    Parameters
    ----------
    start_nav : callable(item, seq) -> bool
    verify_nav : callable(item, seq) -> bool
    change_speed : callable(speed)
    on_complete : callable()
        Called once when the sequence runs past the last item.
    log : callable(text)
    """

    def __init__(self, start_nav: Callable[[MissionItem, int], bool],
                 verify_nav: Callable[[MissionItem, int], bool],
                 change_speed: Callable[[float], None], on_complete: Callable[[], None],
                 log: Callable[[str], None]):
        self._start_nav = start_nav
        self._verify_nav = verify_nav
        self._change_speed = change_speed
        self._on_complete = on_complete
        self._log = log
        self.items: list[MissionItem] = []
        self.current = 0
        self.running = False
        self.finished = False
        self.last = -1
        self._jumps: dict[int, int] = {}
        self._reached: list[int] = []

    def callbacks(self, start_nav, verify_nav, on_complete) -> None:
        """Rebind the NAV callbacks (the AUTO mode of the vehicle flying the mission)."""
        self._start_nav = start_nav
        self._verify_nav = verify_nav
        self._on_complete = on_complete

    # -- mission contents ---------------------------------------------------
    def set_items(self, items: Sequence[MissionItem]) -> None:
        """Replace the mission; a running mission stops (the mode decides what next)."""
        self.items = list(items)
        self.running = False
        self.finished = False
        self.current = min(self.current, max(0, len(self.items) - 1))
        if self.current == 0 and len(self.items) > 1:
            self.current = 1
        self._jumps.clear()

    @property
    def count(self) -> int:
        return len(self.items)

    @property
    def has_nav(self) -> bool:
        return any(i.command in cmd.NAV_COMMANDS for i in self.items[1:])

    def drain_reached(self) -> tuple[int, ...]:
        """Items reached since the last call."""
        out = tuple(self._reached)
        self._reached.clear()
        return out

    # -- running ------------------------------------------------------------
    def start(self, first: int | None = None, last: int = -1) -> bool:
        """Start (or restart) at ``first`` (default: the current item); False if none to fly."""
        if len(self.items) < 2:
            return False
        seq = self.current if first is None else first
        if not 1 <= seq < len(self.items):
            seq = 1
        self.last = last if 0 < last < len(self.items) else len(self.items) - 1
        self._jumps = {i: int(it.param2) for i, it in enumerate(self.items) if it.command == cmd.DO_JUMP}
        self.running = True
        self.finished = False
        self._advance_to(seq)
        return True

    def stop(self) -> None:
        self.running = False

    def set_current(self, seq: int) -> bool:
        """Make ``seq`` the current item (and fly it now if running)."""
        if not 1 <= seq < len(self.items):
            return False
        if self.running:
            self.finished = False
            self._advance_to(seq)
        else:
            self.current = seq
            self.finished = False
        return True

    def update(self) -> None:
        """Check the current NAV item and move on when it is complete."""
        if not self.running or self.finished:
            return
        item = self.items[self.current]
        if self._verify_nav(item, self.current):
            self._reached.append(self.current)
            self._log(f"Reached command #{self.current}")
            self._advance_to(self.current + 1)

    def _advance_to(self, seq: int) -> None:
        for _ in range(MAX_DO_STEPS):
            if seq > self.last or seq >= len(self.items):
                self._complete()
                return
            item = self.items[seq]
            if item.command == cmd.DO_JUMP:
                remaining = self._jumps.get(seq, 0)
                if remaining != 0:
                    if remaining > 0:
                        self._jumps[seq] = remaining - 1
                    seq = int(item.param1)
                else:
                    seq += 1
                continue
            if item.command == cmd.DO_LAND_START:  # a marker only: nothing to do
                seq += 1
                continue
            if item.command == cmd.DO_CHANGE_SPEED:
                if item.param2 > 0.0:
                    self._change_speed(item.param2)
                seq += 1
                continue
            if item.command in cmd.NAV_COMMANDS:
                self.current = seq
                if self._start_nav(item, seq):
                    return
                self._log(f"Skipping unsupported command {item.command} at #{seq}")
                seq += 1
                continue
            self._log(f"Skipping command {item.command} at #{seq}")
            seq += 1
        self._log("Mission stopped: too many DO commands without a NAV command")
        self._complete()

    def _complete(self) -> None:
        if self.finished:
            return
        self.finished = True
        self.running = False
        self._log("Mission complete")
        self._on_complete()
