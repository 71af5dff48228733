"""The asyncio core: every link, the GCS heartbeat, routing by sender, statistics.

All methods run on the hub's event loop. Messages are routed by (system, component)
to subscribers; outgoing messages go only to the links where their target system has
been heard (all links while it has not).
"""

import asyncio
import contextlib
import logging
import time

from gcs.errors import VehicleNotFoundError
from gcs.link.codec import Encoder, mavlink
from gcs.link.link import Link
from gcs.link.signing import Signing, is_signed_frame
from gcs.link.stats import SenderStatistics

__all__ = ["Hub", "Subscription", "SystemRecord", "GCS_SYSTEM_ID", "GCS_COMPONENT_ID"]

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = mavlink.MAV_COMP_ID_MISSIONPLANNER
_log = logging.getLogger(__name__)


class Subscription:
    """Handle returned by `Hub.subscribe`; call `cancel` (or the handle) to stop."""

    __slots__ = ("_hub", "_key", "callback")

    def __init__(self, hub, key, callback):
        self._hub = hub
        self._key = key
        self.callback = callback

    def cancel(self):
        """Stop delivering messages to this subscriber (idempotent)."""
        subs = self._hub._subscribers.get(self._key)
        if subs is not None and self in subs:
            subs.remove(self)

    __call__ = cancel


class SystemRecord:
    """What the hub knows about one remote system.

    Attributes
    ----------
    system_id : int
    heartbeat : pymavlink message or None
        The last HEARTBEAT from its autopilot component.
    autopilot_component : int
        Component id of that heartbeat (1 for ArduPilot).
    last_heartbeat : float
        Monotonic time of that heartbeat, s.
    heartbeat_signed : bool
        Whether that heartbeat was signed (and, with a key loaded, verified).
    """

    def __init__(self, system_id):
        self.system_id = system_id
        self.heartbeat = None
        self.autopilot_component = mavlink.MAV_COMP_ID_AUTOPILOT1
        self.last_heartbeat = float("-inf")
        self.heartbeat_signed = False


class Hub:
    """The ground station's MAVLink core.

    Parameters
    ----------
    system_id, component_id : int
        The GCS identity (255/190, as Mission Planner and QGC).
    heartbeat_period : float or None
        Seconds between GCS heartbeats; None sends none.
    tlog : TlogWriter, optional
        Receives every packet sent and received.
    clock : callable
        Monotonic time source, s.
    signing_key : bytes, optional
        MAVLink 2 signing key: sign everything sent, accept only verified frames
        (see `gcs.link.signing`); `set_signing_key` changes it later.
    link_lost_after : float
        Seconds of silence before an operation gives up with `LinkLostError`.
    """

    def __init__(self, system_id=GCS_SYSTEM_ID, component_id=GCS_COMPONENT_ID,
                 heartbeat_period=1.0, tlog=None, clock=time.monotonic, signing_key=None,
                 link_lost_after=None):
        self.system_id = system_id
        self.component_id = component_id
        self.heartbeat_period = heartbeat_period
        self.tlog = tlog
        self.clock = clock
        self.links = []
        self.systems = {}
        self.stats = {}  # (link name, system, component) -> SenderStatistics
        self._subscribers = {}
        self._tasks = []
        self._system_waiters = []
        self.system_listeners = []  # callables(record), run when a system first appears
        self._started = False
        self.signing = Signing(signing_key)
        self.link_lost_after = link_lost_after

    def set_signing_key(self, key):
        """Sign and verify with `key` from now on (None: signing off, accept everything)."""
        self.signing.set_key(key)

    # --- lifecycle -------------------------------------------------------------------
    async def add_link(self, url):
        """Open a link from a connection string and start reading it.

        Raises
        ------
        ConnectionStringError, LinkError
        """
        encoder = Encoder(self.system_id, self.component_id)
        link = await Link.open(url, encoder, self._on_message)
        link.attach_signing(self.signing, len(self.links))
        self.links.append(link)
        if not self._started:
            self._started = True
            loop = asyncio.get_running_loop()
            if self.heartbeat_period:
                self._tasks.append(loop.create_task(self._heartbeat_loop()))
            if self.tlog is not None:
                self._tasks.append(loop.create_task(self._flush_loop()))
        return link

    async def close(self):
        """Stop the heartbeat, close every link and the telemetry log."""
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self._tasks.clear()
        for link in self.links:
            await link.close()
        if self.tlog is not None:
            self.tlog.close()

    # --- sending ---------------------------------------------------------------------
    def send(self, msg):
        """Send a message towards its ``target_system`` (broadcast if 0 or absent)."""
        target = getattr(msg, "target_system", 0)
        links = [l for l in self.links if target and l.has_system(target)] or self.links
        data = None
        for link in links:
            if data is None:
                data = link.send(msg)
            else:
                # same bytes on every link: one sequence number per message
                link.send_raw(data, target)
        if data is not None and self.tlog is not None:
            self.tlog.write(data)

    # --- receiving -------------------------------------------------------------------
    def subscribe(self, callback, system_id=None, component_id=None):
        """Deliver messages from a sender to ``callback(msg)``.

        Parameters
        ----------
        callback : callable
        system_id, component_id : int or None
            Sender filter; None matches any.

        Returns
        -------
        Subscription
        """
        key = (system_id, component_id)
        sub = Subscription(self, key, callback)
        self._subscribers.setdefault(key, []).append(sub)
        return sub

    async def wait_for_system(self, system_id, timeout):
        """Wait for a heartbeat from `system_id` and return its `SystemRecord`.

        Raises
        ------
        VehicleNotFoundError
            If none arrives within `timeout` seconds.
        """
        record = self.systems.get(system_id)
        if record is not None and record.heartbeat is not None:
            return record
        fut = asyncio.get_running_loop().create_future()
        entry = (system_id, fut)
        self._system_waiters.append(entry)
        try:
            return await asyncio.wait_for(fut, timeout)
        except asyncio.TimeoutError:
            heard = sorted(s for s, r in self.systems.items() if r.heartbeat is not None)
            detail = f"; heard systems {heard}" if heard else "; no vehicle heard at all"
            raise VehicleNotFoundError(
                f"no heartbeat from system {system_id} within {timeout:g} s{detail}") from None
        finally:
            with contextlib.suppress(ValueError):
                self._system_waiters.remove(entry)

    def sender_statistics(self, system_id):
        """All `SenderStatistics` for a system, keyed by (link name, component)."""
        return {(k[0], k[2]): v for k, v in self.stats.items() if k[1] == system_id}

    def _on_message(self, msg, link):
        src_sys, src_comp = msg.get_srcSystem(), msg.get_srcComponent()
        if src_sys == self.system_id and src_comp == self.component_id:
            return  # our own packets reflected back (broadcast links, replayed logs)
        now = self.clock()
        buf = msg.get_msgbuf()
        key = (link.name, src_sys, src_comp)
        stats = self.stats.get(key)
        if stats is None:
            stats = self.stats[key] = SenderStatistics(now)
        stats.update(msg.get_seq(), len(buf), now)
        if self.tlog is not None:
            self.tlog.write(buf)
        if msg.get_type() == "HEARTBEAT":
            self._on_heartbeat(msg, src_sys, src_comp, now)
        for key in ((src_sys, src_comp), (src_sys, None), (None, None)):
            for sub in list(self._subscribers.get(key, ())):
                try:
                    sub.callback(msg)
                except Exception:  # one faulty subscriber must not stop the reader
                    _log.exception("subscriber failed on %s", msg.get_type())

    def _on_heartbeat(self, msg, src_sys, src_comp, now):
        if msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
            return  # a GCS, gimbal or other peripheral: not a vehicle
        record = self.systems.get(src_sys)
        new = record is None
        if new:
            record = self.systems[src_sys] = SystemRecord(src_sys)
        elif src_comp != record.autopilot_component:
            if src_comp != mavlink.MAV_COMP_ID_AUTOPILOT1:
                return  # a second component with its own heartbeat: keep the first
        record.heartbeat = msg
        record.heartbeat_signed = is_signed_frame(msg.get_msgbuf())
        record.autopilot_component = src_comp
        record.last_heartbeat = now
        if new:
            for listener in list(self.system_listeners):
                listener(record)
        for wanted, fut in list(self._system_waiters):
            if wanted == src_sys and not fut.done():
                fut.set_result(record)

    # --- periodic tasks --------------------------------------------------------------
    async def _heartbeat_loop(self):
        msg = mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
            mavlink.MAV_STATE_ACTIVE, 3)
        while True:
            self.send(msg)
            await asyncio.sleep(self.heartbeat_period)

    async def _flush_loop(self):
        while True:
            await asyncio.sleep(0.5)
            self.tlog.flush()
