"""PID design by analytic loop shaping at a target crossover, and cascades of such loops.

At the crossover ωc the loop must satisfy L(jωc) = C(jωc) G(jωc) = 1∠(−180° + PM):
|C(jωc)| = 1/|G(jωc)| and ∠C(jωc) = −180° + PM − ∠G(jωc) =: φ. For the parallel PID
C = Kp + Ki/s + Kd s that gives Kp = cos φ/|G| and Kd ωc − Ki/ωc = sin φ/|G|; the
integral zero is placed ``integral_ratio`` below ωc (Ki = Kp ωc / ratio) and Kd follows.
The derivative is then filtered (pole at ``filter_ratio`` × ωc) and the margins of the
actual loop are reported (`control.stability_margins`), not assumed.
"""

from dataclasses import dataclass, field

import numpy as np
import control as ct

from ._lti import siso_check
from .errors import SynthesisError

__all__ = ["PIDGains", "pid_at_crossover", "pid_tf", "CascadeStage", "CascadeResult", "design_cascade",
           "helicopter_cascade", "plane_pitch_altitude_cascade", "plane_cascade", "heli_cascade_params",
           "plane_cascade_params", "VEHICLE_RANGES"]


@dataclass(frozen=True)
class PIDGains:
    """Parallel PID gains and the loop's measured margins.

    Attributes
    ----------
    kp, ki, kd : float
    tf : float
        Derivative filter time constant (s).
    crossover : float
        Target gain crossover (rad/s).
    gain_margin : float
        Gain margin (factor; inf if none).
    phase_margin : float
        Phase margin (deg).
    crossover_actual : float
        Measured gain crossover (rad/s).
    stable : bool
        Closed loop stable.
    """

    kp: float
    ki: float
    kd: float
    tf: float
    crossover: float
    gain_margin: float
    phase_margin: float
    crossover_actual: float
    stable: bool

    def params(self, prefix):
        """Parameter dict ``{prefix + "P": kp, ...}`` (caller chooses the names)."""
        return {f"{prefix}P": self.kp, f"{prefix}I": self.ki, f"{prefix}D": self.kd}


def pid_tf(kp, ki, kd, tf=0.0):
    """C(s) = kp + ki/s + kd s/(tf s + 1) as a transfer function."""
    s = ct.tf("s")
    C = ct.tf([kp], [1.0])
    if ki:
        C = C + ki / s
    if kd:
        C = C + kd * s / (tf * s + 1.0) if tf > 0 else C + ct.tf([kd, 0.0], [1e-9, 1.0])
    return ct.minreal(C, verbose=False)


def _margins(L):
    gm, pm, _sm, _wg, wc, _ws = ct.stability_margins(L)
    return float(gm), float(pm), float(wc)


def pid_at_crossover(G, crossover, phase_margin=60.0, structure="PID", integral_ratio=5.0,
                     filter_ratio=10.0):
    """PID (or P, PI, PD) gains that put the crossover at ``crossover`` with ``phase_margin``.

    Parameters
    ----------
    G : LTI
        SISO continuous plant.
    crossover : float
        Target gain-crossover frequency (rad/s).
    phase_margin : float
        Target phase margin (deg).
    structure : {"P", "PI", "PD", "PID"}
    integral_ratio : float
        ωc / (integral zero).
    filter_ratio : float
        Derivative filter pole / ωc.

    Returns
    -------
    PIDGains

    Raises
    ------
    SynthesisError
        If the structure cannot supply the phase needed at ωc.
    """
    siso_check(G, "plant")
    if crossover <= 0 or not np.isfinite(crossover):
        raise SynthesisError(f"crossover must be positive, got {crossover}")
    structure = structure.upper()
    if structure not in ("P", "PI", "PD", "PID"):
        raise SynthesisError(f"structure must be P, PI, PD or PID, got {structure!r}")
    wc = float(crossover)
    # plant phase unwrapped from low frequency, so a lag of 300 deg is not read as +60
    wgrid = np.logspace(np.log10(wc) - 4, np.log10(wc), 400)
    resp = np.asarray(ct.frequency_response(G, wgrid).complex).ravel()
    if resp[-1] == 0:
        raise SynthesisError(f"the plant has a zero at the crossover {wc:g} rad/s")
    phase = np.unwrap(np.angle(resp))
    phase += -2 * np.pi * np.round((phase[0] - np.angle(resp[0])) / (2 * np.pi))
    phi = np.radians(-180.0 + phase_margin) - phase[-1]
    phi = phi - 2 * np.pi * np.round(phi / (2 * np.pi)) if abs(phi) > 2 * np.pi else phi
    mag = 1.0 / abs(resp[-1])
    if phi >= np.radians(89.0):
        raise SynthesisError(f"a {structure} controller cannot give {phase_margin:g} deg phase "
                             f"margin at {wc:g} rad/s: it needs {np.degrees(phi):.1f} deg of phase "
                             "lead there (a PID gives less than 90); lower the crossover")
    # more lag than asked is never needed: the margin is then simply larger than the target
    lag_limit = np.radians(-60.0) if structure in ("PI", "PID") else 0.0
    if phi < lag_limit and structure != "P":
        phi = lag_limit
    kp = mag * np.cos(phi)
    ki = kd = 0.0
    if structure == "P":
        # a gain only sets the crossover; the phase margin is whatever the plant gives
        if np.degrees(phi) > 5.0:
            raise SynthesisError(f"a P controller gives {phase_margin - np.degrees(phi):.1f} deg "
                                 f"phase margin at {wc:g} rad/s, below {phase_margin:g}")
        kp = mag
    elif structure == "PI":
        if phi > 0:
            raise SynthesisError(f"a PI controller cannot add phase ({np.degrees(phi):.1f} deg "
                                 f"needed at {wc:g} rad/s); use PD or PID")
        ki = -wc * mag * np.sin(phi)
    elif structure == "PD":
        if phi < 0:
            raise SynthesisError(f"a PD controller cannot remove phase ({np.degrees(phi):.1f} deg "
                                 f"needed at {wc:g} rad/s); use PI or PID")
        kd = mag * np.sin(phi) / wc
    else:
        ki = kp * wc / integral_ratio
        kd = (mag * np.sin(phi) + ki / wc) / wc
        if kd < 0:                       # lag needed: drop the derivative (PI solution)
            kd = 0.0
            ki = -wc * mag * np.sin(phi)
    tf = 1.0 / (filter_ratio * wc) if kd else 0.0
    C = pid_tf(kp, ki, kd, tf)
    L = C * G
    gm, pm, wca = _margins(L)
    # poles a zero cancels are left out (minreal): a pitch-rate model has a zero at the origin
    # (constant elevator, steady attitude), which the integrator meets; that mode is the
    # attitude, which the next loop out observes and holds
    stable = bool(np.all(ct.poles(ct.minreal(ct.feedback(L, 1), verbose=False)).real < 0))
    return PIDGains(kp=float(kp), ki=float(ki), kd=float(kd), tf=float(tf), crossover=wc,
                    gain_margin=gm, phase_margin=pm, crossover_actual=wca, stable=stable)


@dataclass(frozen=True)
class CascadeStage:
    """One loop of a cascade.

    Attributes
    ----------
    name : str
        E.g. ``"rate"``, ``"angle"``.
    plant : LTI
        From this loop's command to its output, *excluding* the inner closed loop
        (first stage: the identified model; outer stages: e.g. 1/s, g/s).
    crossover : float
        rad/s (keep each outer loop 3–5× slower than the inner one).
    phase_margin : float
        deg.
    structure : str
        ``"P"``, ``"PI"``, ``"PD"`` or ``"PID"``.
    """

    name: str
    plant: object
    crossover: float
    phase_margin: float = 60.0
    structure: str = "PID"


@dataclass(frozen=True)
class CascadeResult:
    """Gains per stage and the closed loops from inside out."""

    gains: dict = field(default_factory=dict)
    closed_loops: dict = field(default_factory=dict)


def design_cascade(stages):
    """Design loops from inside out; each outer plant = inner closed loop × stage plant.

    Returns
    -------
    CascadeResult
    """
    gains, loops = {}, {}
    inner = None
    last_wc = None
    for stage in stages:
        if last_wc is not None and stage.crossover > last_wc / 2:
            raise SynthesisError(f"stage {stage.name!r}: crossover {stage.crossover:g} rad/s is "
                                 f"not well below the inner loop's {last_wc:g} rad/s")
        G = ct.tf(stage.plant) if not isinstance(stage.plant, ct.TransferFunction) else stage.plant
        if inner is not None:
            G = ct.minreal(inner * G, verbose=False)
        g = pid_at_crossover(G, stage.crossover, stage.phase_margin, stage.structure)
        C = pid_tf(g.kp, g.ki, g.kd, g.tf)
        inner = ct.minreal(ct.feedback(C * G, 1), verbose=False)
        gains[stage.name], loops[stage.name] = g, inner
        last_wc = stage.crossover
    return CascadeResult(gains=gains, closed_loops=loops)


def _stages(names, structures, kinematics, inner_model, crossover, separation, phase_margin, plants):
    """Stages from inside out; ``plants`` (name → LTI) replaces a stage's kinematic plant."""
    plants = dict(plants or {})
    unknown = sorted(set(plants) - set(names[1:]))
    if unknown:
        raise SynthesisError(f"no outer stage {', '.join(map(repr, unknown))} to give a model to "
                             f"(outer stages: {', '.join(names[1:])})")
    models = [inner_model] + [plants.get(n, k) for n, k in zip(names[1:], kinematics)]
    return [CascadeStage(n, m, crossover / separation ** k, phase_margin, st)
            for k, (n, m, st) in enumerate(zip(names, models, structures))]


def helicopter_cascade(rate_model, rate_crossover, g=9.81, separation=4.0, phase_margin=60.0,
                       plants=None):
    """Rate → angle → velocity → position loops for one helicopter axis.

    The angle loop sees the rate loop and 1/s, the velocity loop the angle loop and
    g/s (small-angle tilt → acceleration), the position loop the velocity loop and 1/s.
    Each crossover is ``separation`` times slower than the one inside it. ``plants``
    (stage name → LTI) replaces a kinematic stage plant by an identified model of that
    stage (from its command to its output, without the loops inside it).
    """
    s = ct.tf("s")
    return design_cascade(_stages(("rate", "angle", "velocity", "position"), ("PID", "P", "PI", "P"),
                                  (1 / s, g / s, 1 / s), rate_model, rate_crossover, separation,
                                  phase_margin, plants))


def plane_pitch_altitude_cascade(pitch_model, airspeed, pitch_crossover, separation=4.0,
                                 phase_margin=60.0):
    """Pitch (θ/δe) and altitude loops: altitude plant = pitch loop × V/s (ḣ ≈ V θ)."""
    s = ct.tf("s")
    return design_cascade([
        CascadeStage("pitch", pitch_model, pitch_crossover, phase_margin, "PID"),
        CascadeStage("altitude", airspeed / s, pitch_crossover / separation, phase_margin, "PI"),
    ])


def plane_cascade(rate_model, airspeed, rate_crossover, separation=4.0, phase_margin=60.0, plants=None):
    """The plane's pitch-rate → pitch → altitude loops, as the emulator flies them.

    ``rate_model``: nose-up elevator (rad) → pitch rate q (rad/s). The pitch loop (a
    gain, ``1/PTCH2SRV_TCONST``) sees the rate loop and 1/s, the altitude loop (PI, as
    TECS's height channel) the pitch loop and V/s (ḣ ≈ V θ at small angles of climb).
    ``plants`` as in :func:`helicopter_cascade`.
    """
    if not (np.isfinite(airspeed) and airspeed > 0):
        raise SynthesisError(f"airspeed must be positive, got {airspeed!r}")
    s = ct.tf("s")
    return design_cascade(_stages(("rate", "pitch", "altitude"), ("PID", "P", "PI"),
                                  (1 / s, airspeed / s), rate_model, rate_crossover, separation,
                                  phase_margin, plants))


# The vehicle's ranges of the names exported below (autopilot/flight/control: heli_attitude,
# heli_position, plane_attitude, tecs; gcs does not import the autopilot): a gain outside
# them would be refused by the PARAM_SET, so the export refuses it first.
VEHICLE_RANGES = {
    "ATC_RAT_RLL_P": (0.0, 50.0), "ATC_RAT_RLL_I": (0.0, 50.0), "ATC_RAT_RLL_D": (0.0, 50.0),
    "ATC_RAT_RLL_FLTD": (0.0, 200.0), "ATC_RAT_PIT_P": (0.0, 50.0), "ATC_RAT_PIT_I": (0.0, 50.0),
    "ATC_RAT_PIT_D": (0.0, 50.0), "ATC_RAT_PIT_FLTD": (0.0, 200.0),
    "ATC_ANG_RLL_P": (0.5, 20.0), "ATC_ANG_PIT_P": (0.5, 20.0),
    "PSC_VELXY_P": (0.0, 50.0), "PSC_VELXY_I": (0.0, 50.0), "PSC_POSXY_P": (0.1, 5.0),
    "PTCH2SRV_P": (0.0, 5.0), "PTCH2SRV_I": (0.0, 5.0), "PTCH2SRV_D": (0.0, 5.0),
    "PTCH2SRV_FLTD": (0.0, 200.0), "PTCH2SRV_TCONST": (0.2, 2.0),
    "TECS_TIME_CONST": (1.0, 20.0), "TECS_INTEG_GAIN": (0.0, 1.0),
}


def _fltd(g):
    """AC_PID's derivative filter cut-off (Hz) for the filter time constant ``tf`` (0: none)."""
    return 1.0 / (2 * np.pi * g.tf) if g.kd and g.tf > 0 else 0.0


def _in_range(params):
    for name, v in params.items():
        lo, hi = VEHICLE_RANGES[name]
        if not (np.isfinite(v) and lo <= v <= hi):
            raise SynthesisError(f"{name} = {v:.4g} is outside the vehicle's range {lo:g}..{hi:g}: "
                                 "change the crossover or the separation")
    return params


def heli_cascade_params(result, axis, g=9.81):
    """ArduPilot names for a :func:`helicopter_cascade` design of ``axis`` ("roll"/"pitch").

    Rate PID → ``ATC_RAT_RLL_*``/``ATC_RAT_PIT_*`` (stick per rad/s; FLTD in Hz), angle
    gain → ``ATC_ANG_*_P`` (1/s), velocity PI → ``PSC_VELXY_P/I`` (the vehicle's
    velocity PID gives an acceleration and leans ``atan(a/g)``: the design's tilt per m/s
    times g), position gain → ``PSC_POSXY_P``. The horizontal loops are shared by both
    axes; the rate loop's feed-forward ``ATC_RAT_*_FF`` is outside the loop and left alone.
    """
    if axis not in ("roll", "pitch"):
        raise SynthesisError(f"axis must be roll or pitch, got {axis!r}")
    ax = "RLL" if axis == "roll" else "PIT"
    r, a, v, p = (result.gains[n] for n in ("rate", "angle", "velocity", "position"))
    return _in_range({f"ATC_RAT_{ax}_P": r.kp, f"ATC_RAT_{ax}_I": r.ki, f"ATC_RAT_{ax}_D": r.kd,
                      f"ATC_RAT_{ax}_FLTD": _fltd(r), f"ATC_ANG_{ax}_P": a.kp,
                      "PSC_VELXY_P": g * v.kp, "PSC_VELXY_I": g * v.ki, "PSC_POSXY_P": p.kp})


def plane_cascade_params(result, airspeed, spdweight=1.0):
    """ArduPilot names for a :func:`plane_cascade` design.

    Rate PID → ``PTCH2SRV_P/I/D/FLTD`` (elevator rad per rad/s at ``SCALING_SPEED`` =
    the design airspeed); pitch gain → ``PTCH2SRV_TCONST`` = 1/kp; altitude PI → TECS's
    height channel: its pitch demand is ``(2 − SPDWEIGHT)·Δh/(V·TIME_CONST)`` plus
    ``INTEG_GAIN`` times that integrated, so ``TIME_CONST = (2 − SPDWEIGHT)/(V·kp)`` and
    ``INTEG_GAIN = ki/kp``.
    """
    if not 0.0 <= spdweight < 2.0:
        raise SynthesisError(f"TECS_SPDWEIGHT {spdweight:g} must be in 0..2 (2: pitch flies speed only)")
    r, th, h = (result.gains[n] for n in ("rate", "pitch", "altitude"))
    if h.kp <= 0:
        raise SynthesisError("the altitude stage has no proportional gain: no TECS_TIME_CONST")
    return _in_range({"PTCH2SRV_P": r.kp, "PTCH2SRV_I": r.ki, "PTCH2SRV_D": r.kd,
                      "PTCH2SRV_FLTD": _fltd(r), "PTCH2SRV_TCONST": 1.0 / th.kp,
                      "TECS_TIME_CONST": (2.0 - spdweight) / (airspeed * h.kp),
                      "TECS_INTEG_GAIN": h.ki / h.kp})
