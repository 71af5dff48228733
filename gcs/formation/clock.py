"""The vehicles' simulated time as the ground station sees it.

An emulated swarm runs on its own clock (real time, a speed-up, or lockstep), and a
virtual leader must move on that clock or a formation test at 20× would see the leader
crawl. `SimClock` maps the ground station's monotonic clock onto the vehicles' time
since boot, learnt from the ``time_boot_ms`` of a reference vehicle's messages (or a
fixed speed-up factor when no vehicle is followed).

An emulator under load does not keep a steady speed-up: measured at 10× on two busy
cores, its clock wanders by ±1 simulated second around a straight line. So the clock
is anchored on the newest samples (the least delayed of the last few, since latency
only ever delays one), runs on at the rate fitted over the last seconds, and stops a
few sample intervals past the newest sample (`max_extrapolation`): a stalled emulator
stalls the leader too, instead of finding it seconds ahead when it resumes. The time returned never goes backwards.
"""

import time
from collections import deque

__all__ = ["SimClock", "TIME_BOOT_MESSAGES"]

# messages that carry the sender's time since boot in ``time_boot_ms``
TIME_BOOT_MESSAGES = ("GLOBAL_POSITION_INT", "ATTITUDE", "LOCAL_POSITION_NED", "SYSTEM_TIME")

_ANCHOR_SAMPLES = 3   # newest samples whose least-delayed one anchors the clock
_RATE_WINDOW = 4.0    # wall s of samples the rate is fitted over


class SimClock:
    """Simulated seconds from the ground station's wall clock.

    Parameters
    ----------
    speedup : float, optional
        Simulated seconds per wall second, if known; otherwise fitted to the samples
        (1 until they span a wall second).
    wall : callable
        Monotonic wall clock, s.
    max_extrapolation : float
        Simulated seconds the clock may run past the newest sample, at least (2.5
        sample intervals when the samples come slower): a stalled emulator must not
        find the leader ahead of it when it resumes.
    """

    def __init__(self, speedup=None, wall=time.monotonic, max_extrapolation=0.3):
        if speedup is not None and not speedup > 0:
            raise ValueError("speedup must be > 0")
        self._fixed = speedup
        self._wall = wall
        self._start = wall()
        self.max_extrapolation = max_extrapolation
        self._samples = deque()  # (wall, sim), newest last: the rate fit
        self._anchors = deque(maxlen=_ANCHOR_SAMPLES)  # the newest few: the offset
        self._interval = None    # simulated s between samples, smoothed
        self._rate = None
        self._last = None
        self._sub = None

    @property
    def rate(self):
        """Simulated seconds per wall second."""
        if self._fixed is not None:
            return self._fixed
        return self._rate or 1.0

    @property
    def synchronised(self):
        """True once a vehicle's time has been observed (or no vehicle is followed)."""
        return self._sub is None or bool(self._samples)

    def observe(self, sim_time, wall=None):
        """Record that the vehicle's clock read `sim_time` s at wall time `wall` (default now)."""
        w = self._wall() if wall is None else wall
        samples = self._samples
        if samples and sim_time < samples[-1][1]:
            if samples[-1][1] - sim_time <= 2.0 * max(1.0, self.rate):
                return  # reordered or late: it can only say less than the newer one did
            samples.clear()  # seconds of time lost at once: the vehicle rebooted
            self._anchors.clear()
            self._rate = None
            self._last = None
        if samples and sim_time > samples[-1][1]:
            step = sim_time - samples[-1][1]
            self._interval = step if self._interval is None else 0.9 * self._interval + 0.1 * step
        if self._anchors and sim_time < self._extrapolate(w) - self._reach():
            self._anchors.clear()  # it fell behind (stalled): the older anchors no longer hold
        samples.append((w, float(sim_time)))
        self._anchors.append((w, float(sim_time)))
        while len(samples) > 2 and samples[-1][0] - samples[0][0] > _RATE_WINDOW:
            samples.popleft()
        if self._fixed is None and samples[-1][0] - samples[0][0] >= 1.0:
            self._rate = _slope(samples) or self._rate

    def follow(self, hub, system_id):
        """Learn the time from `system_id`'s messages on `hub`; returns the subscription."""
        def on_message(msg):
            if msg.get_type() in TIME_BOOT_MESSAGES:
                self.observe(msg.time_boot_ms * 1e-3)
        self._sub = hub.subscribe(on_message, system_id)
        return self._sub

    def now(self):
        """The vehicles' time now, s (from 0 at construction if none is followed)."""
        w = self._wall()
        rate = self.rate
        if not self._samples:
            t = (w - self._start) * rate
        else:
            t = min(self._extrapolate(w), self._samples[-1][1] + self._reach())
        if self._last is not None and t < self._last:
            t = self._last
        self._last = t
        return t

    def _extrapolate(self, w):
        rate = self.rate
        wa, sa = max(self._anchors, key=lambda p: p[1] - rate * p[0])  # the least delayed
        return sa + rate * (w - wa)

    def _reach(self):
        return max(self.max_extrapolation, 2.5 * (self._interval or 0.0))

    def wall_delay(self, sim_seconds):
        """Wall seconds that `sim_seconds` of simulated time take (never negative)."""
        return max(0.0, sim_seconds / self.rate)


def _slope(samples):
    """Least-squares slope of sim over wall time, or None if degenerate."""
    n = len(samples)
    mw = sum(w for w, _ in samples) / n
    ms = sum(s for _, s in samples) / n
    var = sum((w - mw) ** 2 for w, _ in samples)
    if var <= 0:
        return None
    slope = sum((w - mw) * (s - ms) for w, s in samples) / var
    return slope if slope > 0 else None
