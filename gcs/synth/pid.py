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
           "helicopter_cascade", "plane_pitch_altitude_cascade"]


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
    stable = bool(np.all(ct.poles(ct.feedback(L, 1)).real < 0))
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


def helicopter_cascade(rate_model, rate_crossover, g=9.81, separation=4.0, phase_margin=60.0):
    """Rate → angle → velocity → position loops for one helicopter axis.

    The angle loop sees the rate loop and 1/s, the velocity loop the angle loop and
    g/s (small-angle tilt → acceleration), the position loop the velocity loop and 1/s.
    Each crossover is ``separation`` times slower than the one inside it.
    """
    s = ct.tf("s")
    w = [rate_crossover / separation ** k for k in range(4)]
    return design_cascade([
        CascadeStage("rate", rate_model, w[0], phase_margin, "PID"),
        CascadeStage("angle", 1 / s, w[1], phase_margin, "P"),
        CascadeStage("velocity", g / s, w[2], phase_margin, "PI"),
        CascadeStage("position", 1 / s, w[3], phase_margin, "P"),
    ])


def plane_pitch_altitude_cascade(pitch_model, airspeed, pitch_crossover, separation=4.0,
                                 phase_margin=60.0):
    """Pitch (θ/δe) and altitude loops: altitude plant = pitch loop × V/s (ḣ ≈ V θ)."""
    s = ct.tf("s")
    return design_cascade([
        CascadeStage("pitch", pitch_model, pitch_crossover, phase_margin, "PID"),
        CascadeStage("altitude", airspeed / s, pitch_crossover / separation, phase_margin, "PI"),
    ])
