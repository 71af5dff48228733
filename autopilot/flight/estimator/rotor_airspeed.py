"""A helicopter's horizontal airspeed from its rotor flapping: velocity aiding without GPS.

Why not the accelerometers (EKF3's multirotor drag fusion, ``EK3_DRAG_*``): a
hovering helicopter's rotor flaps back with airspeed (``Xu = Xas·∂a_s/∂u``) but
the pitching moment of that flap-back (``Mu``) must be trimmed out with cyclic,
so in steady flight the thrust passes through the centre of mass and the body
specific force barely changes: ``Xu + g·Mu/Mas`` = −0.026 + 0.0263 ≈ 0.0003 1/s
for the simulated rotor (trim: −0.007 m/s² at 1 m/s, all fuselage drag). What
*does* change is the tip-path plane's tilt relative to the body, −0.15° per m/s,
held there by the cyclic. That tilt follows from the flapping equations the
flight code can run itself, since it knows the cyclic it commands and the gyros
measure the body rates (the model structure of the thesis, helicopter-notes)::

    ȧ_s = −q − a_s/τ + Abs b_s + Alat δlat + Alon δlon
    ḃ_s = −p − b_s/τ − Abs a_s + Alon δlat − Alat δlon
    (a symmetric rotor: Bas = −Abs, Blat = Alon, Blon = −Alat)

and the airspeed from the moment balance ``q̇ = Mas a_s + Mu u``,
``ṗ = Lbs b_s + Lv v``::

    u = (q̇ − Mas a_s) / Mu,    v = (ṗ − Lbs b_s) / Lv

Every signal goes through the same two first-order low-passes (``FILTER_TC``
each); ``q̇`` is then the difference of the two stages over the time constant,
so no raw derivative of a gyro is taken. The estimator's own body velocity goes
through the same filters, so the two are compared without relative lag.

Airspeed is not ground speed: while GPS is fused, the difference of the two
(the wind, and any trim or model error of this rotor) is learned in NED as
:attr:`RotorAirspeed.wind` over ``WIND_TC``, and so is how fast it wanders
(:attr:`RotorAirspeed.wind_noise`, a random-walk intensity from the changes
between successive ``WIND_TC`` block means: ``E[Δm²] = ⅔ q² T`` per axis). When
GPS is lost the EKF starts its wind states from these and fuses the airspeed as
a body-axis velocity measurement
(:class:`~autopilot.flight.estimator.ekf.ErrorStateEkf`): in calm air the wind
is steady and the aiding holds the velocity. In turbulence the wind moves more
within an outage than an INS drifts, and faster than a random walk fitted to
``WIND_TC`` averages says (gusts), so the aiding is not used at all when the
learned wander exceeds ``EK_FLAP_W_MAX`` (in the simulator calm air reads
0.015–0.02 m/s/√s, a steady 3 m/s wind 0.03–0.05, light Dryden turbulence 0.26–0.71).

Parameters ``EK_FLAP_*`` default to the simulated X-Cell-class rotor (the derived
truth set of helicopter-notes); for a real airframe they are the derivatives a
grey-box identification gives (``gcs ident``). Linear about hover: not used above
``AIRSPEED_MAX``, while turning faster than ``YAW_RATE_MAX``, nor before the filters
have settled after take-off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.params import ParamSpec, ParamType, param_group

__all__ = ["FlapParams", "FLAP_PARAMS", "RotorAirspeed", "cyclic_of",
           "FILTER_TC", "WIND_TC", "SETTLE_TIME", "AIRSPEED_MAX", "YAW_RATE_MAX"]

FILTER_TC = 0.5      # s per low-pass stage: averages the attitude loop's cyclic activity
SETTLE_TIME = 3.0    # s of flight before the filtered airspeed is trusted (6 time constants)
WIND_TC = 2.0        # s: averaging of the GPS-minus-rotor velocity (the wind) and its wander blocks
WANDER_TC = 30.0     # s over which the wind's random-walk intensity is averaged
AIRSPEED_MAX = 5.0   # m/s: beyond this the hover derivatives no longer describe the rotor
YAW_RATE_MAX = 0.05  # rad/s: turning faster, body-axis filtering smears the wind (3 % of it per FILTER_TC)


@dataclass(frozen=True)
class FlapParams:
    """The rotor model (``EK_FLAP_*``); SI units, cyclic in stick units −1…1."""

    use: int
    tau: float
    alon: float
    alat: float
    abs: float
    mas: float
    lbs: float
    mu: float
    lv: float
    m_nse: float
    w_max: float


FLAP_PARAMS = (
    param_group(
        "EK_FLAP_",
        ParamSpec("USE", 1, "", type=ParamType.INT8, values={0: "Disabled", 1: "Enabled"},
                  description="Helicopter: fuse the rotor-flapping airspeed when GPS is lost"),
        ParamSpec("TAU", 0.117, "s", (0.01, 2.0), increment=0.01, user="Advanced",
                  description="Rotor (and flybar) flapping time constant"),
        ParamSpec("ALON", 1.20, "1/s", (0.01, 50.0), increment=0.01, user="Advanced",
                  description="On-axis flapping rate per unit cyclic (Alon = Blat)"),
        ParamSpec("ALAT", 0.066, "1/s", (-50.0, 50.0), increment=0.01, user="Advanced",
                  description="Off-axis flapping rate per unit cyclic (Alat = -Blon)"),
        ParamSpec("ABS", 1.64, "1/s", (-100.0, 100.0), increment=0.01, user="Advanced",
                  description="Flapping cross-coupling (Abs = -Bas)"),
        ParamSpec("MAS", 152.7, "rad/s/s", (1.0, 5000.0), increment=1.0, user="Advanced",
                  description="Pitch acceleration per radian of longitudinal flapping"),
        ParamSpec("LBS", 224.7, "rad/s/s", (1.0, 5000.0), increment=1.0, user="Advanced",
                  description="Roll acceleration per radian of lateral flapping"),
        ParamSpec("MU", 0.41, "", (0.01, 50.0), increment=0.01, user="Advanced",
                  description="Speed stability: pitch acceleration (rad/s/s) per m/s of forward airspeed"),
        ParamSpec("LV", -0.60, "", (-50.0, -0.01), increment=0.01, user="Advanced",
                  description="Dihedral: roll acceleration (rad/s/s) per m/s of rightward airspeed"),
        ParamSpec("M_NSE", 0.3, "m/s", (0.01, 5.0), increment=0.05,
                  description="Rotor-airspeed velocity noise (model error and wind change)"),
        ParamSpec("W_MAX", 0.1, "m/s/s", (0.0, 5.0), increment=0.01, user="Advanced",
                  description="Largest wind wander (m/s/√s, seen with GPS) at which rotor airspeed is used"),
    ),
)


def cyclic_of(command) -> tuple[float, float] | None:
    """``(lateral, longitudinal)`` of an ActuatorCommand, clipped as the linkage is.

    None if the command is not a helicopter's (or not finite).
    """
    names = command.names
    if "lateral" not in names or "longitudinal" not in names:
        return None
    lat = command.channels[names.index("lateral")]
    lon = command.channels[names.index("longitudinal")]
    if not (math.isfinite(lat) and math.isfinite(lon)):
        return None
    return min(1.0, max(-1.0, lat)), min(1.0, max(-1.0, lon))


class _Cascade:
    """Two first-order low-passes in series; ``rate`` is the derivative of the output."""

    __slots__ = ("y1", "y2")

    def __init__(self, x: float):
        self.y1 = self.y2 = x

    def update(self, x: float, k: float) -> float:
        self.y1 += k * (x - self.y1)
        self.y2 += k * (self.y1 - self.y2)
        return self.y2

    @property
    def rate(self) -> float:
        return (self.y1 - self.y2) / FILTER_TC


class RotorAirspeed:
    """Flapping observer, filters and the learned wind (see the module docstring).

    Call :meth:`set_cyclic` with the command sent to the servos (``None`` when
    landed, disarmed or not a helicopter: the observer restarts), then
    :meth:`update` once per frame.
    """

    def __init__(self, params):
        self._p = params  # BoundParams[FlapParams]
        self.reset()

    def reset(self) -> None:
        self._cyclic: tuple[float, float] | None = None
        self._a = self._b = 0.0
        self._filters: tuple[_Cascade, ...] | None = None  # p, q, a_s, b_s, body vx, body vy, r
        self._flying = 0.0
        self.wind = [0.0, 0.0]   # NED north, east (m/s)
        self._learned = 0.0      # s of wind learning
        self._block = [0.0, 0.0, 0.0]      # sums of north, east and time in the current block
        self._last_mean: tuple[float, float] | None = None
        self._wander: float | None = None  # q²: wind variance growth per axis per second

    def set_cyclic(self, cyclic: tuple[float, float] | None) -> None:
        self._cyclic = cyclic
        if cyclic is None:
            self._filters = None
            self._flying = 0.0

    @property
    def enabled(self) -> bool:
        return bool(self._p.value.use)

    @property
    def running(self) -> bool:
        """Enabled and fed a helicopter's cyclic in flight (else nothing is computed)."""
        return self._cyclic is not None and bool(self._p.value.use)

    def update(self, dt: float, rates, velocity_body) -> None:
        """Advance the flapping observer and the filters by ``dt`` (bias-corrected ``rates``)."""
        if self._cyclic is None or dt <= 0.0:
            return
        if not self.enabled:
            self.set_cyclic(None)  # switched off in flight: restart cleanly if switched back on
            return
        k = self._p.value
        lat, lon = self._cyclic
        p, q = rates[0], rates[1]
        if self._filters is None:
            self._a = self._b = 0.0
            self._filters = (_Cascade(p), _Cascade(q), _Cascade(0.0), _Cascade(0.0),
                             _Cascade(velocity_body[0]), _Cascade(velocity_body[1]), _Cascade(rates[2]))
        # Explicit Euler is enough at dt/τ < 0.1: the steady state (what is used) is exact.
        a, b = self._a, self._b
        da = -q - a / k.tau + k.abs * b + k.alat * lat + k.alon * lon
        db = -p - b / k.tau - k.abs * a + k.alon * lat - k.alat * lon
        self._a, self._b = a + da * dt, b + db * dt
        g = min(1.0, dt / FILTER_TC)
        fp, fq, fa, fb, fu, fv, fr = self._filters
        fr.update(rates[2], g)
        fp.update(p, g)
        fq.update(q, g)
        fa.update(self._a, g)
        fb.update(self._b, g)
        fu.update(velocity_body[0], g)
        fv.update(velocity_body[1], g)
        self._flying += dt

    def airspeed(self) -> tuple[float, float] | None:
        """Filtered body-axis airspeed ``(u, v)`` (m/s), or None while not usable.

        Not usable: before the filters settled, beyond the hover model's speed, and
        while turning (the air and ground velocities are filtered in body axes, the
        wind they are compared through is in NED).
        """
        if self._filters is None or self._flying < SETTLE_TIME:
            return None
        k = self._p.value
        fp, fq, fa, fb, _, _, fr = self._filters
        if abs(fr.y2) > YAW_RATE_MAX:
            return None
        u = (fq.rate - k.mas * fa.y2) / k.mu
        v = (fp.rate - k.lbs * fb.y2) / k.lv
        if u * u + v * v > AIRSPEED_MAX ** 2:
            return None
        return u, v

    def filtered_velocity(self) -> tuple[float, float]:
        """The estimator's body-axis velocity through the same filters (x, y)."""
        _, _, _, _, fu, fv, _ = self._filters
        return fu.y2, fv.y2

    def shift_velocity(self, delta_body) -> None:
        """Move the filtered velocity estimate by a correction ``delta_body`` (x, y, z) of the estimate."""
        if self._filters is None:
            return
        for f, d in zip(self._filters[4:6], delta_body):
            f.y1 += float(d)
            f.y2 += float(d)

    @property
    def wind_ready(self) -> bool:
        """Wind and its wander known (one full averaging window and one change of it)."""
        return self._wander is not None

    @property
    def wind_noise(self) -> float:
        """Learned wind random-walk intensity (m/s/√s); NaN before :attr:`wind_ready`."""
        return math.sqrt(self._wander) if self._wander is not None else math.nan

    def learn_wind(self, dt: float, dcm) -> None:
        """While GPS is fused: average (ground − air) velocity, rotated to NED, into :attr:`wind`."""
        air = self.airspeed()
        if air is None:
            self._block = [0.0, 0.0, 0.0]
            self._last_mean = None  # the next change is measured between fresh blocks
            return
        gx, gy = self.filtered_velocity()
        dx, dy = gx - air[0], gy - air[1]
        north = dcm[0] * dx + dcm[1] * dy
        east = dcm[3] * dx + dcm[4] * dy
        w = 1.0 if self._learned == 0.0 else min(1.0, dt / WIND_TC)
        self.wind[0] += w * (north - self.wind[0])
        self.wind[1] += w * (east - self.wind[1])
        self._learned += dt
        block = self._block
        block[0] += north * dt
        block[1] += east * dt
        block[2] += dt
        if block[2] >= WIND_TC - 1e-9:
            mean = (block[0] / block[2], block[1] / block[2])
            self._block = [0.0, 0.0, 0.0]
            if self._last_mean is not None:
                # Successive block means of a random walk of intensity q differ by
                # ⅔ q² T per axis; the rotor model's fast noise mostly averages out
                # within a block, so calm air reads as calm.
                change = 0.5 * ((mean[0] - self._last_mean[0]) ** 2 + (mean[1] - self._last_mean[1]) ** 2)
                q2 = 1.5 * change / block[2]
                if self._wander is None:
                    self._wander = q2
                else:
                    self._wander += min(1.0, WIND_TC / WANDER_TC) * (q2 - self._wander)
            self._last_mean = mean
