"""What a service needs from the link, and the driver that runs protocol operations.

A protocol operation is a sans-I/O state machine (`Operation`): it gets an injected
``send`` callable, is fed messages and timeouts with the current time, and exposes its
next ``deadline``. `run_operation` drives one on the event loop through a `Channel`;
tests drive it by hand with a fake clock.
"""

import asyncio

from gcs.errors import LinkLostError, OperationTimeout

__all__ = ["Channel", "HubChannel", "Operation", "RetryTimer", "RttEstimator", "ServiceClient",
           "run_operation"]

# a vehicle that has sent nothing for this long is gone, s (any message counts)
LINK_LOST_AFTER = 5.0
# silent this long (1.5 heartbeats and every telemetry stream missing): the link is cut,
# not lossy, so retransmitting would only spend retries the operation needs afterwards
PAUSE_RETRIES_AFTER = 1.5


class RttEstimator:
    """Smoothed round-trip time (Jacobson/Karels), shared by a vehicle's services.

    Parameters
    ----------
    minimum : float
        Floor of the retransmission timeout, s.
    """

    def __init__(self, minimum=0.02):
        self.minimum = minimum
        self.srtt = None
        self.rttvar = 0.0

    def sample(self, rtt):
        """Add one round trip measured on a request that was sent only once."""
        if rtt < 0:
            return
        if self.srtt is None:
            self.srtt, self.rttvar = rtt, rtt / 2
        else:
            self.rttvar = 0.75 * self.rttvar + 0.25 * abs(self.srtt - rtt)
            self.srtt = 0.875 * self.srtt + 0.125 * rtt

    def timeout(self, ceiling):
        """Retransmission timeout, s, never above `ceiling` (used until RTT is known)."""
        if self.srtt is None:
            return ceiling
        return min(ceiling, max(self.minimum, self.srtt + 4 * self.rttvar))


class RetryTimer:
    """Timeout and bounded retries for one protocol step.

    Starts at the adaptive timeout, grows by 1.5x per retransmission up to `ceiling`,
    and measures the round trip only for requests sent once (Karn's rule).

    Parameters
    ----------
    rtt : RttEstimator
    ceiling : float
        Longest wait for one answer, s.
    retries : int
        Retransmissions allowed before the step fails.
    adaptive : bool
        False waits `ceiling` every time: for answers that take processing time on the
        vehicle (commands), not just a round trip.
    """

    def __init__(self, rtt, ceiling, retries, adaptive=True):
        self.rtt = rtt
        self.ceiling = ceiling
        self.retries = retries
        self.adaptive = adaptive
        self.attempts = 0
        self.sent_at = None
        self._timeout = None

    def sent(self, now, first):
        """Record a transmission; `first` resets the retry count (a new step)."""
        if not self.adaptive:
            self.attempts = 0 if first else self.attempts + 1
            self._timeout = self.ceiling
        elif first:
            self.attempts = 0
            self._timeout = self.rtt.timeout(self.ceiling)
        else:
            self.attempts += 1
            self._timeout = min(self.ceiling, self._timeout * 1.5)
        self.sent_at = now
        return now + self._timeout

    def resent(self, now):
        """Record a retransmission the peer asked for (it repeated its request): the
        wait starts again without spending a retry, since the peer is plainly there,
        and this step's round trip can no longer be measured (Karn's rule)."""
        self.sent_at = None
        return now + (self._timeout if self._timeout is not None else self.ceiling)

    def answered(self, now):
        """Record the answer to the current step (feeds the RTT estimate)."""
        if self.attempts == 0 and self.sent_at is not None:
            self.rtt.sample(now - self.sent_at)

    @property
    def exhausted(self):
        """True when no retransmission is left."""
        return self.attempts >= self.retries


class Operation:
    """Base class of protocol operations (one transfer or command each).

    Subclasses implement `start`, `handle_message` and `handle_timeout`, set
    `deadline` and call `finish` or `fail`.

    Attributes
    ----------
    done : bool
    result : object
    error : Exception or None
    deadline : float or None
        When `handle_timeout` is due, monotonic s.
    """

    def __init__(self):
        self.done = False
        self.result = None
        self.error = None
        self.deadline = None

    def start(self, now):
        """Send the first message."""
        raise NotImplementedError

    def handle_message(self, msg, now):
        """Process one message from the target system."""
        raise NotImplementedError

    def handle_timeout(self, now):
        """Called once `deadline` has passed."""
        raise NotImplementedError

    def finish(self, result=None):
        """Complete successfully with `result`."""
        self.done, self.result, self.deadline = True, result, None

    def fail(self, error):
        """Complete with `error` (raised by `run_operation`)."""
        self.done, self.error, self.deadline = True, error, None


class Channel:
    """The link as a service sees it: one target vehicle.

    Attributes
    ----------
    system_id, component_id : int
        The target.
    rtt : RttEstimator
    """

    system_id = 0
    component_id = 0

    def send(self, msg):
        """Send one message to the vehicle."""
        raise NotImplementedError

    def subscribe(self, callback):
        """Deliver the vehicle's messages to ``callback(msg)``; returns a canceller."""
        raise NotImplementedError

    def now(self):
        """Monotonic time, s."""
        raise NotImplementedError

    def last_heard_age(self):
        """Seconds since anything arrived from the vehicle."""
        raise NotImplementedError


class HubChannel(Channel):
    """A `Channel` onto a `gcs.link.Hub`.

    Parameters
    ----------
    hub : Hub
    system_id, component_id : int
    """

    def __init__(self, hub, system_id, component_id=1):
        self.hub = hub
        self.system_id = system_id
        self.component_id = component_id
        self.rtt = RttEstimator()

    def send(self, msg):
        self.hub.send(msg)

    def subscribe(self, callback):
        return self.hub.subscribe(callback, self.system_id)

    def now(self):
        return self.hub.clock()

    @property
    def link_lost_after(self):
        """The hub's silence limit for operations, s (None: `LINK_LOST_AFTER`)."""
        return getattr(self.hub, "link_lost_after", None)

    def last_heard_age(self):
        stats = self.hub.sender_statistics(self.system_id)
        if not stats:
            return float("inf")
        return self.now() - max(s.last_heard for s in stats.values())


async def run_operation(op, channel, link_lost_after=None):
    """Run `op` against `channel` until it finishes.

    While the vehicle is completely silent (longer than `PAUSE_RETRIES_AFTER`) timeouts
    are held back, so a link cut shorter than `link_lost_after` costs no retries: the
    operation resumes where it was when the vehicle is heard again (an operation with a
    ``link_resumed(now)`` method is told, to restart what the vehicle may have dropped).

    Parameters
    ----------
    link_lost_after : float, optional
        Silence that fails the operation, s; default the channel's ``link_lost_after``
        or `LINK_LOST_AFTER`.

    Returns
    -------
    object
        The operation's result.

    Raises
    ------
    Exception
        The operation's error, or `LinkLostError` if the vehicle falls silent (also
        when a timeout came while nothing at all was heard from the vehicle).
    """
    if link_lost_after is None:
        link_lost_after = getattr(channel, "link_lost_after", None) or LINK_LOST_AFTER
    wake = asyncio.Event()
    started = channel.now()
    was_cut = False

    def on_message(msg):
        if not op.done:
            op.handle_message(msg, channel.now())
            wake.set()

    cancel = channel.subscribe(on_message)
    try:
        op.start(channel.now())
        while not op.done:
            delay = 0.25 if op.deadline is None else op.deadline - channel.now()
            if was_cut:
                delay = max(delay, 0.1)  # a timeout held back is still due: wait, do not spin
            if delay > 0:
                wake.clear()
                try:
                    await asyncio.wait_for(wake.wait(), min(delay, 0.5))
                except asyncio.TimeoutError:
                    pass
            now = channel.now()
            cut = channel.last_heard_age() > PAUSE_RETRIES_AFTER and now - started > PAUSE_RETRIES_AFTER
            if was_cut and not cut and not op.done:
                # the vehicle is back: state it kept alone (an upload it drove) may be gone
                resumed = getattr(op, "link_resumed", None)
                if resumed is not None:
                    resumed(now)
            was_cut = cut
            if not op.done and op.deadline is not None and now >= op.deadline and not cut:
                op.handle_timeout(now)
            if not op.done and channel.last_heard_age() > link_lost_after:
                op.fail(LinkLostError(
                    f"link to vehicle {channel.system_id} lost (silent for {link_lost_after:g} s)"))
    finally:
        cancel()
    if isinstance(op.error, OperationTimeout):
        silent = channel.last_heard_age()
        if silent >= 1.0 and channel.now() - silent <= started:
            raise LinkLostError(f"link to vehicle {channel.system_id} lost (silent for "
                                f"{silent:.1f} s): {op.error}")
    if op.error is not None:
        raise op.error
    return op.result


class ServiceClient:
    """What every service client shares: its channel, the vehicle it addresses, and an
    optional subscription to all of that vehicle's messages (``start``/``stop``, tied to
    the vehicle proxy's lifetime). Subclasses that listen define ``handle_message``."""

    def __init__(self, channel):
        self.channel = channel
        self._cancel = None

    def start(self):
        """Subscribe ``handle_message`` to the vehicle's messages (once)."""
        if self._cancel is None:
            self._cancel = self.channel.subscribe(self.handle_message)

    def stop(self):
        """Unsubscribe."""
        if self._cancel is not None:
            self._cancel()
            self._cancel = None

    def handle_message(self, msg):
        """Called for each message while started; the base listens to nothing."""

    @property
    def _target(self):
        return (self.channel.system_id, self.channel.component_id)
