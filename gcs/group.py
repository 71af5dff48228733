"""Group commands: one operation on many vehicles at once, one result per system id.

The incumbents' multi-vehicle complaints are loads that never finish with five
vehicles and commands reaching the wrong system. Here every operation runs on each
addressed `Vehicle` through its own channel (which hears only that system id), the
result of each is kept under that system id, and one vehicle failing never stops or
hides the others. Concurrency is bounded per operation: parameter downloads make
every vehicle stream its whole list, so only a few run at once and the rest queue;
commands and mission uploads are small request/answer exchanges and run wider.

Examples
--------
>>> group = gs.group()                               # doctest: +SKIP  (every vehicle heard)
>>> results = group.arm()                            # doctest: +SKIP
>>> results.failed                                   # doctest: +SKIP
{}
>>> group.upload_missions({1: items1, 2: items2})    # doctest: +SKIP
"""

import asyncio
from dataclasses import dataclass

from gcs.errors import GcsError, VehicleNotFoundError

__all__ = ["VehicleResult", "GroupResult", "Group", "run_each",
           "COMMAND_CONCURRENCY", "MISSION_CONCURRENCY", "PARAM_CONCURRENCY"]

# Parameter lists in flight at once: each vehicle streams ~1000 PARAM_VALUE/s when
# asked; four at once stays well inside what one ground-station loop parses next to the
# telemetry of a hundred vehicles, so nothing is dropped and nothing needs repairing.
PARAM_CONCURRENCY = 4
MISSION_CONCURRENCY = 16
COMMAND_CONCURRENCY = 64


@dataclass(frozen=True)
class VehicleResult:
    """The outcome of a group operation on one vehicle.

    Attributes
    ----------
    system_id : int
    value : object
        What the operation returned (a `CommandAck`, an item count, parameters), or None.
    error : GcsError or None
        Why it failed; None on success.
    """

    system_id: int
    value: object = None
    error: GcsError = None

    @property
    def ok(self):
        """True if the operation succeeded on this vehicle."""
        return self.error is None

    @property
    def text(self):
        """One line: ``sys 3: ok`` or ``sys 3: <the error>``."""
        return f"sys {self.system_id}: " + ("ok" if self.ok else str(self.error))


class GroupResult(dict):
    """Results by system id (a dict of `VehicleResult`), in system-id order."""

    @property
    def ok(self):
        """True if every vehicle succeeded."""
        return all(r.ok for r in self.values())

    @property
    def succeeded(self):
        """System id → value of the vehicles that succeeded."""
        return {s: r.value for s, r in self.items() if r.ok}

    @property
    def failed(self):
        """System id → error of the vehicles that failed."""
        return {s: r.error for s, r in self.items() if not r.ok}

    def summary(self, what="done"):
        """One line: ``arm: 98/100 ok; failed: sys 7 (...), sys 9 (...)``."""
        line = f"{what}: {len(self.succeeded)}/{len(self)} ok"
        if self.failed:
            line += "; failed: " + ", ".join(f"sys {s} ({e})" for s, e in self.failed.items())
        return line


async def run_each(vehicles, operation, concurrency=COMMAND_CONCURRENCY, progress=None):
    """Run ``await operation(vehicle)`` on every vehicle, at most `concurrency` at once.

    Parameters
    ----------
    vehicles : iterable of Vehicle
    operation : callable
        ``operation(vehicle)`` → awaitable.
    concurrency : int
        Operations in flight at once (the rest wait their turn).
    progress : callable, optional
        ``progress(result)`` with each `VehicleResult` as it completes.

    Returns
    -------
    GroupResult
        Every vehicle's result; a `GcsError` is that vehicle's failure, any other
        exception (a bug) is raised once all have finished.
    """
    vehicles = list(vehicles)
    gate = asyncio.Semaphore(max(1, int(concurrency)))

    async def one(vehicle):
        async with gate:
            try:
                result = VehicleResult(vehicle.system_id, await operation(vehicle))
            except GcsError as exc:
                result = VehicleResult(vehicle.system_id, error=exc)
        if progress is not None:
            progress(result)
        return result

    outcomes = await asyncio.gather(*(one(v) for v in vehicles), return_exceptions=True)
    bugs = [o for o in outcomes if isinstance(o, BaseException)]
    if bugs:
        raise bugs[0]
    return GroupResult(sorted(((r.system_id, r) for r in outcomes), key=lambda p: p[0]))


class Group:
    """Several vehicles of one ground station, addressed together.

    Parameters
    ----------
    station : AsyncGroundStation
    system_ids : iterable of int, optional
        The members; None means every vehicle heard when an operation starts.
    """

    def __init__(self, station, system_ids=None):
        self.station = station
        self._ids = None if system_ids is None else sorted(set(system_ids))

    @property
    def system_ids(self):
        """The members' system ids (all heard so far if none were named)."""
        return self._ids if self._ids is not None else sorted(self.station.vehicles)

    async def wait(self, timeout=10.0):
        """Wait until every named member has been heard; returns the system ids.

        Raises
        ------
        VehicleNotFoundError
            Names the ones still missing.
        """
        ids = self.system_ids
        results = await asyncio.gather(*(self.station.vehicle(s, timeout) for s in ids),
                                       return_exceptions=True)
        missing = [s for s, r in zip(ids, results) if isinstance(r, VehicleNotFoundError)]
        for r in results:
            if isinstance(r, BaseException) and not isinstance(r, VehicleNotFoundError):
                raise r
        if missing:
            raise VehicleNotFoundError(f"no heartbeat within {timeout:g} s from system(s) "
                                       f"{', '.join(map(str, missing))}")
        return ids

    def _members(self):
        known = self.station.vehicles
        return [known[s] for s in self.system_ids if s in known]

    async def each(self, operation, concurrency=COMMAND_CONCURRENCY, progress=None):
        """Run ``await operation(vehicle)`` on every member (see `run_each`); a member
        named but never heard fails with `VehicleNotFoundError`."""
        result = await run_each(self._members(), operation, concurrency, progress)
        for s in self.system_ids:  # named but never heard: a failure of its own
            if s not in result:
                result[s] = VehicleResult(s, error=VehicleNotFoundError(
                    f"system {s} not heard"))
        return GroupResult(sorted(result.items()))

    # --- commands --------------------------------------------------------------------
    async def arm(self, force=False, wait=True, timeout=5.0):
        """Arm every member; each value is its `CommandAck`."""
        return await self.each(lambda v: v.arm(force, wait, timeout), COMMAND_CONCURRENCY)

    async def disarm(self, force=False, wait=True, timeout=5.0):
        """Disarm every member; each value is its `CommandAck`."""
        return await self.each(lambda v: v.disarm(force, wait, timeout), COMMAND_CONCURRENCY)

    async def set_mode(self, name, wait=True, timeout=5.0):
        """Switch every member to mode `name` (per vehicle type); values are `CommandAck`."""
        return await self.each(lambda v: v.set_mode(name, wait, timeout), COMMAND_CONCURRENCY)

    async def takeoff(self, altitude, wait=True, timeout=60.0):
        """Take every member off to `altitude` m above home (see `Vehicle.takeoff`)."""
        return await self.each(lambda v: v.takeoff(altitude, wait, timeout),
                                COMMAND_CONCURRENCY)

    async def land(self):
        """Land every member where it is."""
        return await self.each(lambda v: v.land(), COMMAND_CONCURRENCY)

    async def return_to_launch(self):
        """RTL every member."""
        return await self.each(lambda v: v.return_to_launch(), COMMAND_CONCURRENCY)

    # --- transfers -------------------------------------------------------------------
    async def upload_missions(self, missions, mission_type=0, concurrency=MISSION_CONCURRENCY):
        """Upload a mission to each vehicle at once; values are the item counts.

        Parameters
        ----------
        missions : dict of int to list of MissionItem, or list of MissionItem
            A mission per system id, or one mission for every member.
        """
        if isinstance(missions, dict):
            unknown = sorted(set(missions) - set(self.system_ids))
            if unknown:
                raise VehicleNotFoundError(
                    f"missions for system(s) {', '.join(map(str, unknown))} outside the group "
                    f"{self.system_ids}")
            chosen = Group(self.station, missions)
        else:
            chosen, items = self, list(missions)
            missions = {s: items for s in self.system_ids}
        return await chosen.each(
            lambda v: v.mission.upload(missions[v.system_id], mission_type=mission_type),
            concurrency)

    async def download_params(self, concurrency=PARAM_CONCURRENCY, progress=None, timeout=1.0,
                              retries=15):
        """Download every member's parameters, `concurrency` vehicles at a time.

        Parameters
        ----------
        progress : callable, optional
            ``progress(result)`` as each vehicle completes (a `VehicleResult`).

        Returns
        -------
        GroupResult
            Values are name → `Param` dicts.
        """
        return await self.each(lambda v: v.params.download(timeout=timeout, retries=retries),
                                concurrency, progress)

    async def set_params(self, values, concurrency=MISSION_CONCURRENCY):
        """Set the same name → value pairs on every member (echo-verified each)."""
        return await self.each(lambda v: v.params.set_many(values), concurrency)
