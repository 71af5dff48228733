"""Scripting API: connect, get a vehicle, call methods that wait for their results.

Two faces over one asyncio core:

- `connect_async` → `AsyncGroundStation` for asyncio programs (methods are coroutines);
- `connect` → `GroundStation` for plain scripts: the core runs on a background
  event-loop thread and every method blocks until the vehicle has answered.

Examples
--------
>>> gs = connect("udpin:127.0.0.1:14550")              # doctest: +SKIP
>>> v = gs.vehicle(1, timeout=10)                      # doctest: +SKIP
>>> v.params.set("SID_AXIS", 7)                        # doctest: +SKIP
>>> v.set_mode("GUIDED"); v.arm(); v.takeoff(10)       # doctest: +SKIP
>>> v.wait_for(lambda s: s.altitude_relative > 9, 30)  # doctest: +SKIP
"""

import asyncio
import concurrent.futures
import copy
import functools
import inspect
import threading

from gcs.errors import GcsError, VehicleNotFoundError
from gcs.files.tlog import TlogWriter
from gcs.group import Group
from gcs.link.hub import GCS_COMPONENT_ID, GCS_SYSTEM_ID, Hub
from gcs.link.signing import read_key_file
from gcs.vehicle import Vehicle

__all__ = ["connect", "connect_async", "AsyncGroundStation", "GroundStation", "BlockingProxy"]


async def connect_async(urls, *, system_id=GCS_SYSTEM_ID, component_id=GCS_COMPONENT_ID,
                        tlog=None, heartbeat_period=1.0, stream_rate=4.0, signing_key=None,
                        link_lost_after=None):
    """Open links and return an `AsyncGroundStation` (must be called on a running loop).

    Parameters
    ----------
    urls : str or list of str
        Connection strings (see `gcs.link.url`).
    system_id, component_id : int
        The GCS identity.
    tlog : str or Path, optional
        A .tlog file, or a directory for a session-named one.
    heartbeat_period : float or None
        GCS heartbeat period, s (None sends none).
    stream_rate : float or None
        Telemetry rate to request from each vehicle, Hz.
    signing_key : bytes, str or Path, optional
        MAVLink 2 signing: a 32-byte key, or a key file (`gcs.link.signing.read_key_file`).
        Everything sent is signed and only verified frames are accepted.
    link_lost_after : float, optional
        Seconds of vehicle silence before an operation fails with `LinkLostError`
        (default 5); raise it to ride out link cuts.

    Raises
    ------
    ConnectionStringError, LinkError, SigningKeyError
    """
    gs = AsyncGroundStation(system_id=system_id, component_id=component_id, tlog=tlog,
                            heartbeat_period=heartbeat_period, stream_rate=stream_rate,
                            signing_key=signing_key, link_lost_after=link_lost_after)
    try:
        for url in [urls] if isinstance(urls, str) else list(urls):
            await gs.add_link(url)
    except BaseException:
        await gs.close()
        raise
    return gs


class AsyncGroundStation:
    """The ground station on the caller's event loop.

    Parameters are those of `connect_async` except `urls`.

    Attributes
    ----------
    hub : Hub
    vehicles : dict of int to Vehicle
        Every vehicle heard so far, by system id.
    """

    def __init__(self, *, system_id=GCS_SYSTEM_ID, component_id=GCS_COMPONENT_ID, tlog=None,
                 heartbeat_period=1.0, stream_rate=4.0, signing_key=None, link_lost_after=None):
        if signing_key is not None and not isinstance(signing_key, (bytes, bytearray)):
            signing_key = read_key_file(signing_key)
        writer = TlogWriter(tlog) if tlog is not None else None
        self.hub = Hub(system_id, component_id, heartbeat_period, writer,
                       signing_key=signing_key, link_lost_after=link_lost_after)
        self.stream_rate = stream_rate
        self.vehicles = {}
        self.hub.system_listeners.append(self._on_system)

    @property
    def tlog_path(self):
        """Path of the telemetry log being written, or None."""
        return self.hub.tlog.path if self.hub.tlog is not None else None

    async def add_link(self, url):
        """Open one more link."""
        return await self.hub.add_link(url)

    async def vehicle(self, system_id=None, timeout=10.0):
        """The `Vehicle` with `system_id` (None: the first one heard), waiting for it.

        Raises
        ------
        VehicleNotFoundError
        """
        if system_id is None:
            if not self.vehicles:
                await self._wait_any(timeout)
            return self.vehicles[min(self.vehicles)]
        if system_id not in self.vehicles:
            await self.hub.wait_for_system(system_id, timeout)
        return self.vehicles[system_id]

    def group(self, system_ids=None):
        """A `gcs.group.Group` of these system ids (None: every vehicle heard)."""
        return Group(self, system_ids)

    async def close(self):
        """Stop every vehicle and close the links and log."""
        for v in self.vehicles.values():
            v.stop()
        await self.hub.close()

    def _on_system(self, record):
        v = Vehicle(self.hub, record, self.stream_rate)
        v.start()
        self.vehicles[record.system_id] = v

    async def _wait_any(self, timeout):
        loop = asyncio.get_running_loop()
        fut = loop.create_future()

        def listener(record):
            if not fut.done():
                fut.set_result(record)

        self.hub.system_listeners.append(listener)
        try:
            await asyncio.wait_for(fut, timeout)
        except asyncio.TimeoutError:
            raise VehicleNotFoundError(f"no vehicle heard within {timeout:g} s") from None
        finally:
            self.hub.system_listeners.remove(listener)


class BlockingProxy:
    """Wraps an object living on an event loop: coroutine methods become blocking calls.

    Service attributes (``params``, ``mission``, ``commands``, ``logs``) are wrapped too. Other
    attributes are returned as they are (read them, do not mutate them).

    Parameters
    ----------
    target : object
    runner : callable
        ``runner(coroutine, timeout)`` runs a coroutine on the loop and returns its result.
    """

    _WRAPPED = ("params", "mission", "commands", "telemetry", "logs")

    def __init__(self, target, runner):
        object.__setattr__(self, "_target", target)
        object.__setattr__(self, "_runner", runner)

    def __getattr__(self, name):
        attr = getattr(self._target, name)
        if name in self._WRAPPED:
            return BlockingProxy(attr, self._runner)
        if inspect.iscoroutinefunction(attr):
            @functools.wraps(attr)
            def blocking(*args, **kwargs):
                return self._runner(attr(*args, **kwargs))
            return blocking
        return attr

    def __setattr__(self, name, value):
        raise AttributeError("set attributes on the underlying object, not on the proxy")

    def __repr__(self):
        return f"BlockingProxy({self._target!r})"


class _SyncVehicle(BlockingProxy):
    """A `Vehicle` for blocking scripts; ``state`` is a consistent copy."""

    @property
    def state(self):
        return self._runner(_copy_state(self._target))


async def _copy_state(vehicle):
    return copy.deepcopy(vehicle.state)


def connect(urls, **kwargs):
    """Open links and return a blocking `GroundStation` (keywords as `connect_async`).

    Raises
    ------
    ConnectionStringError, LinkError
    """
    return GroundStation(urls, **kwargs)


class GroundStation:
    """The ground station for blocking scripts (a background event-loop thread).

    Use as a context manager or call `close`.
    """

    def __init__(self, urls, **kwargs):
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name="gcs-core",
                                        daemon=True)
        self._thread.start()
        try:
            self._gs = self._run(connect_async(urls, **kwargs))
        except BaseException:
            self._stop_loop()
            raise

    @property
    def core(self):
        """The `AsyncGroundStation` running on the background loop."""
        return self._gs

    @property
    def tlog_path(self):
        """Path of the telemetry log being written, or None."""
        return self._gs.tlog_path

    def vehicle(self, system_id=None, timeout=10.0):
        """The vehicle with `system_id` (None: the first heard) as a blocking proxy."""
        return _SyncVehicle(self._run(self._gs.vehicle(system_id, timeout)), self._run)

    def vehicles(self):
        """System ids heard so far."""
        return sorted(self._gs.vehicles)

    def group(self, system_ids=None):
        """A `gcs.group.Group` (None: every vehicle heard) whose operations block."""
        return BlockingProxy(self._gs.group(system_ids), self._run)

    def call(self, coro):
        """Run any coroutine on the core's loop and return its result."""
        return self._run(coro)

    def close(self):
        """Close links and the log and stop the background thread (idempotent)."""
        if self._loop.is_closed():
            return
        if self._loop.is_running():
            try:
                self._run(self._gs.close())
            except GcsError:
                pass
        self._stop_loop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _run(self, coro):
        future = asyncio.run_coroutine_threadsafe(coro, self._loop)
        try:
            return future.result()
        except KeyboardInterrupt:
            future.cancel()
            raise
        except concurrent.futures.CancelledError:
            raise GcsError("operation cancelled") from None

    def _stop_loop(self):
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=5)
        self._loop.close()
