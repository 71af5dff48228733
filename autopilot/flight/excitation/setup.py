"""System-identification set-up: the ``SID_*`` parameters, the axes, signal choice and checks.

Parameters are ArduPilot's (``SID_AXIS``, ``SID_MAGNITUDE``, ``SID_F_START_HZ``,
``SID_F_STOP_HZ``, ``SID_T_FADE_IN``, ``SID_T_REC``, ``SID_T_FADE_OUT``) plus
skyloop's ``SID_TYPE`` (signal shape) and the abort limits ``SID_ABORT_ANG`` and
``SID_ABORT_ALT``.

Axes (``SID_AXIS``), numbered as ArduPilot's for the helicopter:

=====  ===========================  =======  =========================================
axis   injection point              unit     added to
=====  ===========================  =======  =========================================
1–3    input roll / pitch / yaw     deg,     the demanded roll and pitch angle; the
                                    deg/s    demanded heading rate (yaw: the heading
                                             target moves with it, as ArduPilot's
                                             ``input_euler_rate_yaw``)
4–6    recovery roll / pitch / yaw  as 1–3   as 1–3: skyloop has no attitude input
                                             shaping to switch off, so the two agree
7–9    rate roll / pitch / yaw      deg/s    the body-rate target after the angle loop
10–12  mixer roll / pitch / yaw     −1…1     the lateral / longitudinal cyclic and pedal
13     mixer thrust                 −1…1     the collective (after the height loop)
=====  ===========================  =======  =========================================

ArduPilot's 14–19 (position and velocity inputs) are not offered. The plane's axes are
skyloop's own, started with aux function 184 (SystemID) in the mode the plane flies
(not while taking off; 23 needs a mode that flies TECS, 24–28 one that flies the
attitude loops, i.e. not MANUAL). They mirror the helicopter's levels on the plane's
loops (:mod:`autopilot.flight.control.plane_attitude`):

=====  ===========================  =======  =========================================
20–22  mixer aileron / elevator /   −1…1     the aileron, elevator (positive nose up),
       rudder                                rudder output after the attitude loops
23     altitude-loop reference      m        the height demand TECS (or ``SSC_*``) flies
24–25  input roll / pitch angle     deg      the bank and pitch demand of the attitude
       (aileron / elevator)                  loops, before their ``ROLL_LIMIT_DEG`` /
                                             ``PTCH_LIM_*_DEG`` limits (ArduPlane's
                                             ``nav_roll_cd`` / ``nav_pitch_cd`` offset)
26–28  rate roll / pitch / yaw      deg/s    the roll-rate and pitch-rate demand after
       (aileron / elevator /                 the angle loops and their ``*_RMAX*``
       rudder)                               limits; the yaw-rate demand of the yaw
                                             damper (its rate error after the wash-out)
=====  ===========================  =======  =========================================

ArduPlane numbers its fixed-wing axes 20 input roll angle, 21 input pitch angle,
22 mixer roll, 23 mixer pitch (ArduPlane has no fixed-wing rate, rudder or height
axes). skyloop's 20–23 predate the angle axes and are kept, since logs, tests and
tools already use them: ArduPlane's 20 is skyloop's 24, 21 is 25, 22 is 20 and 23
is 21. There is no heading or sideslip axis on the rudder: heading is flown by bank
(L1), and sideslip only enters the yaw loop through its integrator
(``YAW2SRV_INT``, off by default), so the yaw-rate input is the rudder's natural one.

Signal shapes (``SID_TYPE``): 0 ArduPilot's exponential chirp, 1 the thesis's linear
sweep (both with a two-cycle dwell at ``SID_F_START_HZ`` and raised-cosine fades),
2 a doublet with unit pulse Δt = 1/(2·``SID_F_START_HZ``), 3 a 3-2-1-1 with unit
pulse Δt = 1/(2·``SID_F_STOP_HZ``) (its shortest pulses excite the stop frequency).
Pulse inputs start after ``SID_T_FADE_IN`` of zero and must end
``SID_T_FADE_OUT`` before the end of ``SID_T_REC`` (the quiet tail records the
response).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.flight.excitation.chirp import Chirp
from autopilot.flight.excitation.doublet import Doublet
from autopilot.flight.excitation.multistep import MULTISTEP_3211, PulseTrain
from autopilot.flight.excitation.sweep import LinearSweep
from autopilot.params import ParamSpec, ParamStore, ParamType, param_group

__all__ = [
    "SignalType", "Axis", "HELI_AXES", "PLANE_AXES", "axes_for", "SystemIdSetup",
    "sid_params", "build_signal", "check_setup", "axis_limit", "PLANE_CHANNELS",
]


class SignalType:
    """``SID_TYPE`` values."""

    CHIRP, LINEAR_SWEEP, DOUBLET, MULTISTEP_3211 = 0, 1, 2, 3
    NAMES = {0: "chirp", 1: "linear sweep", 2: "doublet", 3: "3-2-1-1"}


@dataclass(frozen=True)
class Axis:
    """One ``SID_AXIS`` choice.

    Attributes
    ----------
    number : int
    name : str
        As ArduPilot's parameter metadata labels it.
    level : str
        ``"angle"``, ``"rate"``, ``"mixer"`` or ``"altitude"``: where it is injected.
    channel : str
        ``roll``, ``pitch``, ``yaw``, ``collective`` (heli); ``aileron``,
        ``elevator``, ``rudder``, ``height`` (plane).
    unit : str
        Unit of ``SID_MAGNITUDE`` and of the logged ``SIDD.Targ`` on this axis.
    """

    number: int
    name: str
    level: str
    channel: str
    unit: str

    def to_si(self, value: float) -> float:
        """The logged value (degrees for angles and rates) in SI (radians)."""
        return math.radians(value) if self.unit in ("deg", "deg/s") else value


HELI_AXES = {a.number: a for a in (
    Axis(1, "Input Roll Angle", "angle", "roll", "deg"),
    Axis(2, "Input Pitch Angle", "angle", "pitch", "deg"),
    Axis(3, "Input Yaw Angle", "angle", "yaw", "deg/s"),
    Axis(4, "Recovery Roll Angle", "angle", "roll", "deg"),
    Axis(5, "Recovery Pitch Angle", "angle", "pitch", "deg"),
    Axis(6, "Recovery Yaw Angle", "angle", "yaw", "deg/s"),
    Axis(7, "Rate Roll", "rate", "roll", "deg/s"),
    Axis(8, "Rate Pitch", "rate", "pitch", "deg/s"),
    Axis(9, "Rate Yaw", "rate", "yaw", "deg/s"),
    Axis(10, "Mixer Roll", "mixer", "roll", ""),
    Axis(11, "Mixer Pitch", "mixer", "pitch", ""),
    Axis(12, "Mixer Yaw", "mixer", "yaw", ""),
    Axis(13, "Mixer Thrust", "mixer", "collective", ""),
)}
PLANE_AXES = {a.number: a for a in (
    Axis(20, "Mixer Aileron", "mixer", "aileron", ""),
    Axis(21, "Mixer Elevator", "mixer", "elevator", ""),
    Axis(22, "Mixer Rudder", "mixer", "rudder", ""),
    Axis(23, "Altitude Reference", "altitude", "height", "m"),
    Axis(24, "Input Roll Angle", "angle", "aileron", "deg"),
    Axis(25, "Input Pitch Angle", "angle", "elevator", "deg"),
    Axis(26, "Rate Roll", "rate", "aileron", "deg/s"),
    Axis(27, "Rate Pitch", "rate", "elevator", "deg/s"),
    Axis(28, "Rate Yaw", "rate", "rudder", "deg/s"),
)}
PLANE_CHANNELS = ("aileron", "elevator", "rudder")  # the plane's attitude channels, roll/pitch/yaw order


def axes_for(vehicle_type: str) -> dict[int, Axis]:
    """The axes of ``"heli"`` or ``"plane"``."""
    if vehicle_type == "heli":
        return HELI_AXES
    if vehicle_type == "plane":
        return PLANE_AXES
    raise ValueError(f"unknown vehicle type {vehicle_type!r}; choose heli or plane")


@dataclass(frozen=True)
class SystemIdSetup:
    """The ``SID_*`` parameter values (bound with prefix ``SID_``)."""

    axis: int
    magnitude: float
    f_start_hz: float
    f_stop_hz: float
    t_fade_in: float
    t_rec: float
    t_fade_out: float
    type: int
    abort_ang: float
    abort_alt: float

    @property
    def const_freq(self) -> float:
        """Dwell at the start frequency (s): two cycles, as ArduPilot's ``time_const_freq``."""
        return 2.0 / self.f_start_hz if self.f_start_hz > 0.0 else math.inf


def sid_params(vehicle_type: str) -> tuple[ParamSpec, ...]:
    """The ``SID_`` group of one vehicle type (ArduPilot's defaults where they apply)."""
    axes = axes_for(vehicle_type)
    heli = vehicle_type == "heli"
    return param_group(
        "SID_",
        ParamSpec("AXIS", 0, "", type=ParamType.INT8,
                  values={0: "None", **{n: a.name for n, a in axes.items()}},
                  description="Axis excited by the system identification input; 0 disables"),
        ParamSpec("MAGNITUDE", 15.0 if heli else 5.0, "", (0.0, 1000.0), increment=0.1,
                  description="Amplitude: deg (angle axes), deg/s (rate axes), -1..1 (mixer axes), "
                              "m (altitude reference)"),
        ParamSpec("F_START_HZ", 0.5, "Hz", (0.01, 100.0), increment=0.01,
                  description="Start frequency of the sweep (doublet: its frequency)"),
        # ArduPilot's 40 Hz default suits its 400 Hz loop; skyloop flies at 100 Hz.
        ParamSpec("F_STOP_HZ", 10.0, "Hz", (0.01, 100.0), increment=0.01,
                  description="Stop frequency of the sweep (3-2-1-1: its shortest pulse)"),
        ParamSpec("T_FADE_IN", 15.0 if heli else 5.0, "s", (0.0, 60.0), increment=0.1,
                  description="Time to reach full amplitude (pulse inputs: quiet lead-in)"),
        ParamSpec("T_REC", 70.0, "s", (0.0, 255.0), increment=1.0,
                  description="Total length of the input, dwell and fades included"),
        ParamSpec("T_FADE_OUT", 2.0 if heli else 1.0, "s", (0.0, 60.0), increment=0.1,
                  description="Time to fade to zero at the end (pulse inputs: quiet tail)"),
        ParamSpec("TYPE", 0, "", type=ParamType.INT8, values=dict(SignalType.NAMES),
                  description="Input shape: exponential chirp, linear sweep, doublet or 3-2-1-1"),
        ParamSpec("ABORT_ANG", 0.0, "deg", (0.0, 90.0), increment=1.0,
                  description="Abort when roll or pitch exceeds this "
                              f"(0: {'ANGLE_MAX' if heli else 'ROLL_LIMIT_DEG + 15'})"),
        ParamSpec("ABORT_ALT", 10.0 if heli else 30.0, "m", (0.0, 500.0), increment=1.0,
                  description="Abort when the height leaves the start height by more than this "
                              "(0: no limit)"),
    )


def build_signal(setup: SystemIdSetup):
    """The signal object of ``setup`` (call :func:`check_setup` first).

    Returns
    -------
    Chirp, LinearSweep, Doublet or PulseTrain
        Anything with ``sample(t)``, ``frequency(t)`` and ``duration``.
    """
    s = setup
    if s.type == SignalType.CHIRP:
        return Chirp(s.magnitude, s.f_start_hz, s.f_stop_hz, s.t_rec, s.t_fade_in, s.t_fade_out,
                     s.const_freq)
    if s.type == SignalType.LINEAR_SWEEP:
        return LinearSweep(s.magnitude, s.f_start_hz, s.f_stop_hz, s.t_rec, s.t_fade_in,
                           s.t_fade_out, s.const_freq)
    if s.type == SignalType.DOUBLET:
        return Doublet(s.magnitude, 0.5 / s.f_start_hz, start=s.t_fade_in, record=s.t_rec)
    if s.type == SignalType.MULTISTEP_3211:
        return PulseTrain(s.magnitude, 0.5 / s.f_stop_hz, MULTISTEP_3211, start=s.t_fade_in,
                          record=s.t_rec)
    raise ValueError(f"SID_TYPE {s.type} is not one of {SignalType.NAMES}")


def axis_limit(axis: Axis, params: ParamStore, setup: SystemIdSetup) -> tuple[float, str]:
    """Largest acceptable ``SID_MAGNITUDE`` on ``axis`` and what sets it."""
    if axis.channel in PLANE_CHANNELS and axis.level != "mixer":
        return _plane_loop_limit(axis, params)
    if axis.level == "angle" and axis.channel in ("roll", "pitch"):
        return params.get("ANGLE_MAX"), "ANGLE_MAX"
    if axis.level in ("angle", "rate"):
        name = {"roll": "ATC_RATE_R_MAX", "pitch": "ATC_RATE_P_MAX", "yaw": "ATC_RATE_Y_MAX"}[axis.channel]
        return params.get(name), name
    if axis.level == "mixer" and axis.channel in ("roll", "pitch"):
        return params.get("H_CYC_MAX"), "H_CYC_MAX"
    if axis.channel == "yaw":
        return 1.0 - abs(params.get("H_YAW_TRIM")), "the pedal travel left by H_YAW_TRIM"
    if axis.channel == "collective":
        hover, zero = params.get("H_COL_HOVER"), params.get("H_COL_ZERO_THRST")
        return min(1.0 - hover, hover - zero), "the collective between H_COL_ZERO_THRST and full"
    if axis.channel == "height":
        if setup.abort_alt > 0.0:
            return setup.abort_alt, "SID_ABORT_ALT"
        return 50.0, "50 m"
    return 1.0, "the full surface travel"


def _plane_loop_limit(axis: Axis, params: ParamStore) -> tuple[float, str]:
    """The plane's angle and rate axes: the demand limit of the loop the input enters."""
    if axis.level == "angle":
        if axis.channel == "aileron":
            return params.get("ROLL_LIMIT_DEG"), "ROLL_LIMIT_DEG"
        # pitch inputs swing both ways: the nearer of the two pitch limits
        up, down = params.get("PTCH_LIM_MAX_DEG"), -params.get("PTCH_LIM_MIN_DEG")
        return (up, "PTCH_LIM_MAX_DEG") if up <= down else (down, "PTCH_LIM_MIN_DEG")
    if axis.channel == "aileron":
        rmax = params.get("RLL2SRV_RMAX")
        return (rmax, "RLL2SRV_RMAX") if rmax > 0.0 else (180.0, "180 deg/s (RLL2SRV_RMAX 0: no limit)")
    if axis.channel == "elevator":
        limits = [(params.get(n), n) for n in ("PTCH2SRV_RMAX_UP", "PTCH2SRV_RMAX_DN")]
        limits = [lim for lim in limits if lim[0] > 0.0]
        return min(limits) if limits else (180.0, "180 deg/s (PTCH2SRV_RMAX_UP/DN 0: no limit)")
    # the yaw damper has no rate limit: beyond this rate error the rudder is saturated
    damp = params.get("YAW2SRV_DAMP")
    if damp <= 0.0:
        return 0.0, "YAW2SRV_DAMP 0 (the yaw damper is off)"
    return math.degrees(params.get("SURF_RUD_MAX") / damp), "SURF_RUD_MAX / YAW2SRV_DAMP (full rudder)"


def check_setup(setup: SystemIdSetup, vehicle_type: str, params: ParamStore,
                loop_rate: float) -> str | None:
    """Why ``setup`` cannot be flown, naming the parameter; None when it can.

    Parameters
    ----------
    loop_rate : float
        Control-loop rate (Hz): frequencies above a quarter of it are refused.
    """
    s = setup
    axes = axes_for(vehicle_type)
    if s.axis == 0:
        return "SID_AXIS is 0: no axis selected"
    axis = axes.get(s.axis)
    if axis is None:
        known = ", ".join(f"{n} {a.name}" for n, a in axes.items())
        return f"SID_AXIS {s.axis} is not an axis of this {vehicle_type}; choose {known}"
    if s.type not in SignalType.NAMES:
        return f"SID_TYPE {s.type} unknown; choose " + ", ".join(
            f"{k} {v}" for k, v in SignalType.NAMES.items())
    if not s.magnitude > 0.0:
        return f"SID_MAGNITUDE {s.magnitude:g} must be positive"
    limit, source = axis_limit(axis, params, s)
    if s.magnitude > limit:
        unit = f" {axis.unit}" if axis.unit else ""
        return (f"SID_MAGNITUDE {s.magnitude:g}{unit} beyond the limit {limit:g}{unit} of axis "
                f"{s.axis} ({axis.name}) set by {source}")
    if not s.f_start_hz > 0.0:
        return f"SID_F_START_HZ {s.f_start_hz:g} must be positive"
    if not s.f_start_hz < s.f_stop_hz:
        return f"SID_F_START_HZ {s.f_start_hz:g} must be below SID_F_STOP_HZ {s.f_stop_hz:g}"
    nyquist_margin = 0.25 * loop_rate
    if s.f_stop_hz > nyquist_margin:
        return (f"SID_F_STOP_HZ {s.f_stop_hz:g} above {nyquist_margin:g} Hz, a quarter of the "
                f"{loop_rate:g} Hz control loop")
    if not s.t_rec > 0.0:
        return f"SID_T_REC {s.t_rec:g} s must be positive"
    if s.t_fade_in < 0.0:
        return f"SID_T_FADE_IN {s.t_fade_in:g} s must not be negative"
    if s.t_fade_out < 0.0:
        return f"SID_T_FADE_OUT {s.t_fade_out:g} s must not be negative"
    if s.type in (SignalType.CHIRP, SignalType.LINEAR_SWEEP):
        if not s.t_rec > s.const_freq:
            return (f"SID_T_REC {s.t_rec:g} s must exceed the {s.const_freq:g} s dwell "
                    f"(two cycles of SID_F_START_HZ {s.f_start_hz:g})")
        if s.t_fade_in + s.t_fade_out > s.t_rec:
            return (f"SID_T_FADE_IN + SID_T_FADE_OUT ({s.t_fade_in:g} + {s.t_fade_out:g} s) "
                    f"exceed SID_T_REC {s.t_rec:g} s")
    else:
        signal = build_signal(s)
        need = signal.end + s.t_fade_out
        if need > s.t_rec:
            which = "doublet" if s.type == SignalType.DOUBLET else "3-2-1-1"
            return (f"SID_T_REC {s.t_rec:g} s too short: the {which} needs {need:g} s "
                    f"(SID_T_FADE_IN lead-in, pulses, SID_T_FADE_OUT tail)")
    if s.abort_ang < 0.0:
        return f"SID_ABORT_ANG {s.abort_ang:g} must not be negative"
    if s.abort_alt < 0.0:
        return f"SID_ABORT_ALT {s.abort_alt:g} must not be negative"
    return None
