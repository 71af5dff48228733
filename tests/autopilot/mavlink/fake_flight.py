"""A FlightInterface double for the MAVLink server tests: records calls, obeys scripts."""

from __future__ import annotations

from dataclasses import replace
from typing import Sequence

from autopilot.interface import CommandOutcome, MissionItem, Outcome, VehicleStatus

__all__ = ["FakeFlight", "ACCEPTED"]

ACCEPTED = CommandOutcome(Outcome.ACCEPTED)


class FakeFlight:
    """Implements :class:`~autopilot.interface.FlightInterface` with simple state.

    ``outcomes[name]`` overrides what a method answers (default ACCEPTED);
    ``calls`` lists ``(name, args)`` in order; ``reach(seq)`` makes the next
    snapshot report ``seq`` as reached.
    """

    def __init__(self, vehicle_type: str = "heli", **status):
        self.state = VehicleStatus(vehicle_type=vehicle_type, **status)
        self.calls: list[tuple[str, tuple]] = []
        self.outcomes: dict[str, CommandOutcome] = {}
        self._mission: list[MissionItem] = []
        self._reached: list[int] = []
        self.snapshots = 0

    # -- helpers for tests ----------------------------------------------------
    def update(self, **fields) -> None:
        self.state = replace(self.state, **fields)

    def reach(self, seq: int) -> None:
        self._reached.append(seq)

    def called(self, name: str) -> list[tuple]:
        return [args for n, args in self.calls if n == name]

    def _do(self, name: str, *args) -> CommandOutcome:
        self.calls.append((name, args))
        return self.outcomes.get(name, ACCEPTED)

    # -- FlightInterface --------------------------------------------------------
    def status(self) -> VehicleStatus:
        self.snapshots += 1
        snapshot = replace(self.state, reached=tuple(self._reached))
        self._reached = []
        return snapshot

    def arm(self, force: bool = False) -> CommandOutcome:
        result = self._do("arm", force)
        if result.ok:
            self.update(armed=True)
        return result

    def disarm(self, force: bool = False) -> CommandOutcome:
        result = self._do("disarm", force)
        if result.ok:
            self.update(armed=False)
        return result

    def set_mode(self, mode_number: int) -> CommandOutcome:
        result = self._do("set_mode", mode_number)
        if result.ok:
            self.update(mode_number=mode_number)
        return result

    def takeoff(self, altitude: float) -> CommandOutcome:
        return self._do("takeoff", altitude)

    def land(self) -> CommandOutcome:
        return self._do("land")

    def return_to_launch(self) -> CommandOutcome:
        return self._do("return_to_launch")

    def mission_start(self, first: int = 0, last: int = -1) -> CommandOutcome:
        return self._do("mission_start", first, last)

    def set_mission(self, items: Sequence[MissionItem]) -> CommandOutcome:
        result = self._do("set_mission", tuple(items))
        if result.ok:
            self._mission = list(items)
            self.update(mission_count=len(self._mission))
        return result

    def mission(self) -> Sequence[MissionItem]:
        return list(self._mission)

    def set_mission_current(self, seq: int) -> CommandOutcome:
        result = self._do("set_mission_current", seq)
        if result.ok:
            self.update(mission_current=seq)
        return result

    def change_speed(self, speed: float) -> CommandOutcome:
        return self._do("change_speed", speed)

    def set_home(self, lat_deg, lon_deg, alt_amsl) -> CommandOutcome:
        return self._do("set_home", lat_deg, lon_deg, alt_amsl)

    def reposition(self, lat_deg, lon_deg, alt_amsl, speed) -> CommandOutcome:
        return self._do("reposition", lat_deg, lon_deg, alt_amsl, speed)

    def set_position_target(self, north, east, down, vn, ve, vd, yaw) -> CommandOutcome:
        return self._do("set_position_target", north, east, down, vn, ve, vd, yaw)

    def aux_function(self, function: int, position: int) -> CommandOutcome:
        return self._do("aux_function", function, position)
