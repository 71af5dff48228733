"""Verification gate: every design passes these checks before it may be exported.

Checks (each with value, limit, pass): closed-loop stability (continuous, and discrete
at the on-board rate with ZOH plant and Tustin controller), the same for the reduced
controller, poles in the requested region, gain and phase margins, Franchek's
max_ω(|W1 S| + |W2 T|) < 1 (evaluated on a dense grid — it is a bound on a sum, not an
H∞ norm), ‖Ŵ2 T‖∞ < 1 (robust stability), peak |u| for a step of h̄ through G_R ≤ κ,
no nearly cancelled lightly damped plant pole, |pole|·dt of the controller, and an
optional nonlinear-simulation hook supplied by the caller. With a reference-rate
feed-forward (``GateSpec.feedforward``, the 2-DOF law ``u = K e + F ṙ``) the step
checks are repeated for that law (``ff_peak_control``, ``ff_peak_error``) and the
hook is given the gain, so the law exported is the law checked. With an inner rate
loop (``GateSpec.rate_feedback``, the cascade ``u = K e + F ṙ + KV (ṙ − ẏ)`` of
``gcs.synth.cascade``) ``plant`` is the plant itself and the gate judges the whole law:
stability and the pole region on ``P_in`` (the inner loop closed, at 100 Hz sample by
sample for the discrete checks), margins and ‖Ŵ2 T‖∞ on the loop broken at the plant
input ``(K + KV s) P``, the step's control at the plant input (``S_in`` of the law's
output, the reference rate through ``F + KV``).
"""

from dataclasses import dataclass, field

import numpy as np
import control as ct

from ._lti import damping, freqresp_mag, frequency_grid, hinf_norm, loop_functions
from .discretize import discretize_controller, discretize_plant
from .errors import GateFailure, SynthesisError
from .cascade import discrete_loops, inner_plant, inner_sensitivity, input_loop
from .feedforward import reference_step
from .weights import minimum_phase

__all__ = ["Check", "GateSpec", "GateReport", "verify_design"]


@dataclass(frozen=True)
class Check:
    """One gate check: ``value`` must be ``sense`` ``limit`` (``"<"``, ``"<="`` or ``">="``)."""

    name: str
    value: float
    limit: float
    passed: bool
    detail: str = ""
    sense: str = "<="

    def describe(self):
        text = f"{self.name} = {self.value:.4g} (must be {self.sense} {self.limit:.4g})"
        return text + (f": {self.detail}" if self.detail else "")


@dataclass
class GateSpec:
    """Limits of the gate (SI units; angles in degrees).

    Attributes
    ----------
    gain_margin_min : float
        Minimum gain margin as a factor (2 = 6 dB).
    phase_margin_min : float
        deg.
    dt : float, optional
        On-board sample time (s); enables the discrete checks.
    region : PoleRegion, optional
        Required region for the closed-loop poles of the real loop (plant + controller).
    W1, W2, W2hat, G_R : LTI, optional
        Weights and reference dynamics.
    kappa, hbar, delta : float, optional
        Control limit, step magnitude, tracking-error limit.
    crossover : float, optional
        Prewarp frequency for Tustin (default: the measured crossover).
    zeta_light : float
        Plant poles with ζ below this count as lightly damped.
    cancel_tol : float
        A controller zero within cancel_tol·|p| of such a pole cancels it.
    pole_dt_max : float
        Limit on |controller pole|·dt.
    step_time : float, optional
        Simulation length of the step check (default 20 / crossover).
    nonlinear_check : callable, optional
        ``f(controller_continuous, controller_discrete) -> bool | (value, limit, passed) |
        Check``; called ``f(..., feedforward)`` when ``feedforward`` is set.
    feedforward : float, optional
        Gain F of a reference-rate feed-forward (u = K e + F ṙ, ṙ the rate of the
        reference shaped by G_R), in the plant's units: the step checks are repeated
        with it (needs G_R).
    rate_feedback : float, optional
        Gain KV of an inner loop on the output's rate (``u = w − KV ẏ``, the law's
        reference rate term ``KV ṙ`` included), in the plant's units; needs G_R.
    """

    gain_margin_min: float = 2.0
    phase_margin_min: float = 30.0
    dt: float = None
    region: object = None
    W1: object = None
    W2: object = None
    W2hat: object = None
    G_R: object = None
    kappa: float = None
    hbar: float = None
    delta: float = None
    crossover: float = None
    zeta_light: float = 0.3
    cancel_tol: float = 0.1
    pole_dt_max: float = 1.0
    step_time: float = None
    nonlinear_check: object = None
    feedforward: float = None
    rate_feedback: float = None


@dataclass
class GateReport:
    """Every check and the verdict."""

    checks: list = field(default_factory=list)

    @property
    def passed(self):
        return all(c.passed for c in self.checks)

    @property
    def failed(self):
        return [c for c in self.checks if not c.passed]

    def __getitem__(self, name):
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)

    def summary(self):
        """One line per check."""
        return "\n".join(("PASS " if c.passed else "FAIL ") + c.describe() for c in self.checks)

    def raise_if_failed(self):
        """Raise `GateFailure` (a `SynthesisError`) naming every failed check."""
        if not self.passed:
            raise GateFailure(self)


def _margins(L):
    import warnings
    with warnings.catch_warnings():      # discrete loops warn about sampled margins
        warnings.simplefilter("ignore")
        gm, pm, *_ = ct.stability_margins(L)
    gm = float(gm) if np.isfinite(gm) else np.inf
    return gm, float(pm)


def _max_re(poles):
    return float(np.max(np.real(poles))) if np.size(poles) else -np.inf


def _stability_checks(label, P, K, spec, prewarp, out, Pd=None):
    lf = loop_functions(P, K)
    cl = ct.poles(lf["T"])
    out.append(Check(f"{label}stable", _max_re(cl), 0.0, _max_re(cl) < 0,
                     "max Re of closed-loop poles (1/s)", "<"))
    if spec.dt:
        Kd = discretize_controller(K, spec.dt, prewarp)
        Pd = discretize_plant(P, spec.dt) if Pd is None else Pd
        cld = ct.poles(ct.feedback(ct.series(Kd, Pd), 1))
        m = float(np.max(np.abs(cld))) if cld.size else 0.0
        out.append(Check(f"{label}discrete_stable", m, 1.0, m < 1.0,
                         f"max |z| of the discrete closed loop at dt = {spec.dt:g} s", "<"))
    return lf


def verify_design(plant, controller, spec, reduced=None):
    """Run the gate on ``controller`` (u = K e) for ``plant``.

    Parameters
    ----------
    plant : LTI
        Continuous SISO plant.
    controller : LTI
        Continuous controller (full order).
    spec : GateSpec
    reduced : LTI, optional
        Reduced controller to be exported; it gets the stability, margin and effort
        checks too.

    Returns
    -------
    GateReport
    """
    report = GateReport()
    out = report.checks
    P, K = ct.ss(plant), ct.ss(controller)
    kv = spec.rate_feedback
    P0 = P
    if kv is not None:
        if not (np.isfinite(kv) and kv >= 0):
            raise SynthesisError(f"GateSpec.rate_feedback {kv!r} must be finite and >= 0")
        if spec.G_R is None:
            raise SynthesisError("GateSpec.rate_feedback needs G_R (the law feeds the reference's rate)")
        P = ct.ss(inner_plant(plant, kv))            # what the outer controller sees
        Pd_in, Pd0, Pd_rate = discrete_loops(plant, kv, spec.dt) if spec.dt else (None, None, None)
    else:
        Pd_in = None
    # the loop broken at the plant input: K P, or (K + KV s) P with the rate loop
    loop_u = (lambda Kx: input_loop(P0, Kx, kv)) if kv is not None else (lambda Kx: ct.series(ct.ss(Kx), P))
    L = loop_u(K)
    gm, pm, _sm, _wg, wc, _ws = ct.stability_margins(L)
    gm = float(gm) if np.isfinite(gm) else np.inf
    # Tustin is prewarped at the crossover so the discrete loop keeps it
    prewarp = spec.crossover or (float(wc) if np.isfinite(wc) and wc > 0 else None)
    if spec.dt and prewarp and prewarp >= np.pi / spec.dt:
        prewarp = None
    lf = _stability_checks("", P, K, spec, prewarp, out, Pd_in)
    out.append(Check("gain_margin", gm, spec.gain_margin_min, gm >= spec.gain_margin_min,
                     "gain margin (factor)", ">="))
    out.append(Check("phase_margin", float(pm), spec.phase_margin_min,
                     bool(pm >= spec.phase_margin_min),
                     f"phase margin (deg); crossover {wc:.4g} rad/s", ">="))
    if spec.dt:
        # the margins at the on-board rate are those of what runs there: the exported
        # (reduced) controller; the full order never runs discretely and its fast poles,
        # which reduction removes, would map badly under Tustin
        exported = ct.ss(reduced) if reduced is not None else K
        Kd = discretize_controller(exported, spec.dt, prewarp)
        Pd = discretize_plant(P, spec.dt)
        gmd, pmd = _margins(ct.series(Kd, Pd) if kv is None else
                            ct.parallel(ct.series(Kd, Pd0), ct.ss(kv * Pd_rate)))
        out.append(Check("discrete_phase_margin", pmd, spec.phase_margin_min,
                         bool(pmd >= spec.phase_margin_min),
                         f"deg at dt = {spec.dt:g} s (exported controller)", ">="))
        out.append(Check("discrete_gain_margin", gmd, spec.gain_margin_min,
                         gmd >= spec.gain_margin_min, "factor", ">="))
        kpoles = ct.poles(exported)
        m = float(np.max(np.abs(kpoles)) * spec.dt) if kpoles.size else 0.0
        out.append(Check("controller_pole_dt", m, spec.pole_dt_max, m <= spec.pole_dt_max,
                         "max |pole| x dt of the exported controller (fast poles map badly)"))
    cl_poles = ct.poles(lf["T"])
    if spec.region is not None:
        inside = spec.region.contains(cl_poles, tol=1e-6 * max(1.0, np.abs(cl_poles).max()))
        bad = cl_poles[~inside]
        out.append(Check("poles_in_region", float(bad.size), 0.0, bad.size == 0,
                         f"{spec.region.describe()}" + (f"; outside: {', '.join(f'{p:.4g}' for p in bad)}" if bad.size else "")))
    omega = frequency_grid(P, K, spec.W1, spec.W2, points=4000)
    if spec.W1 is not None and spec.W2 is not None:
        total = freqresp_mag(ct.series(lf["S"], ct.ss(spec.W1)), omega) + \
            freqresp_mag(ct.series(lf["T"], ct.ss(spec.W2)), omega)
        i = int(np.argmax(total))
        out.append(Check("franchek_sum", float(total[i]), 1.0, total[i] < 1.0,
                         f"max |W1 S| + |W2 T| over the grid, at {omega[i]:.4g} rad/s", "<"))
    if spec.W2hat is not None:
        T_u = lf["T"] if kv is None else ct.feedback(L, 1)
        v = hinf_norm(ct.series(T_u, ct.ss(minimum_phase(spec.W2hat))))
        out.append(Check("robust_stability", v, 1.0, v < 1.0,
                         "||W2hat T||inf (multiplicative uncertainty)", "<"))
    controllers = [("", K)] + ([("reduced_", ct.ss(reduced))] if reduced is not None else [])
    if reduced is not None:
        lfr = _stability_checks("reduced_", P, ct.ss(reduced), GateSpec(dt=spec.dt), prewarp, out, Pd_in)
        gmr, pmr = _margins(lfr["L"] if kv is None else loop_u(reduced))
        out.append(Check("reduced_phase_margin", pmr, spec.phase_margin_min,
                         bool(pmr >= spec.phase_margin_min), "deg", ">="))
        out.append(Check("reduced_gain_margin", gmr, spec.gain_margin_min,
                         gmr >= spec.gain_margin_min, "factor", ">="))
    ff = spec.feedforward
    if ff is not None and not np.isfinite(ff):
        raise SynthesisError(f"GateSpec.feedforward {ff!r} is not finite")
    if ff is not None and spec.G_R is None:
        raise SynthesisError("GateSpec.feedforward needs G_R (the reference's rate comes from it)")
    if spec.kappa is not None and spec.hbar is not None:
        tend = spec.step_time or (20.0 / max(wc if np.isfinite(wc) and wc > 0 else 0.1, 1e-3))
        t = np.linspace(0.0, tend, 20001)
        laws = [("", 0.0, "")] + ([("ff_", ff, f" with the rate feed-forward F = {ff:.4g} (2-DOF)")]
                                  if ff is not None else [])
        for label, Kx in controllers:
            for tag, gain, how in laws:
                u, e = reference_step(P, Kx, spec.G_R, spec.hbar, t, gain + (kv or 0.0),
                                      None if kv is None else inner_sensitivity(plant, kv))
                peak = float(np.max(np.abs(u)))
                out.append(Check(f"{label}{tag}peak_control", peak, spec.kappa, peak <= spec.kappa,
                                 f"max |u| for a step of {spec.hbar:g} through G_R over {tend:.3g} s{how}"))
                if spec.delta is not None:
                    emax = float(np.max(np.abs(e)))
                    out.append(Check(f"{label}{tag}peak_error", emax, spec.delta, emax <= spec.delta,
                                     f"max |e| for the same step{how}"))
    # lightly damped plant poles nearly cancelled by controller zeros
    pp = ct.poles(P)
    zeta, wn = damping(pp)
    kz = ct.zeros(K)
    worst, detail = np.inf, "no lightly damped plant poles"
    for p, z_, w_ in zip(pp, zeta, wn):
        if z_ >= spec.zeta_light or w_ == 0:
            continue
        d = float(np.min(np.abs(kz - p)) / abs(p)) if kz.size else np.inf
        if d < worst:
            worst, detail = d, f"plant pole {p:.4g} (zeta {z_:.3g}); nearest controller zero at {d:.3g} x |p|"
    out.append(Check("no_cancellation", worst, spec.cancel_tol, worst > spec.cancel_tol, detail, ">"))
    if spec.nonlinear_check is not None:
        Kd = discretize_controller(K, spec.dt, prewarp) if spec.dt else None
        args = (ct.ss(reduced) if reduced is not None else K, Kd) + ((ff,) if ff is not None else ())
        res = spec.nonlinear_check(*args)
        if isinstance(res, Check):
            out.append(res)
        elif isinstance(res, tuple):
            v, lim, ok = res
            out.append(Check("nonlinear", float(v), float(lim), bool(ok), "caller's nonlinear simulation"))
        else:
            out.append(Check("nonlinear", float(bool(res)), 1.0, bool(res), "caller's nonlinear simulation"))
    return report
