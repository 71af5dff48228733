"""The gate's nonlinear check for the plane's altitude loop (``GateSpec.nonlinear_check``).

The law to be exported — the discrete ``SSC_*`` controller, its output limits and its
climb-rate feed-forward ``SSC_FF``, float32 as the vehicle holds them — flies the full
nonlinear Aerosonde (``sim.fixedwing`` through the batched simulator of
``gcs.verify.batchsim``: the emulator's attitude loops and autothrottle, the servo model
and elevator travel of the paper's scenario) for a short run: level at 100 m, a step of
``step`` m through TECS's demand shaping, then the scenario's 1 − cosine gust on the body
w axis and, throughout, its white altitude-measurement noise. It passes when the
tracking error (against the shaped reference the slot tracks) stays within
``max_error`` and the elevator within ``max_elevator`` (default: never at its travel
limit). About 30 s of flight, 1–2 s of wall time.

Only the plane's altitude loop can be flown this way: the simulator has no helicopter
attitude loops (:data:`NOT_APPLICABLE` says why for the other slots).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .errors import SynthesisError
from .gate import Check

__all__ = ["AltitudeRun", "altitude_check", "NOT_APPLICABLE"]

NOT_APPLICABLE = ("the batched nonlinear simulator (gcs.verify.batchsim) flies only the plane's "
                  "altitude loop, not the helicopter's attitude loops")


@dataclass(frozen=True)
class AltitudeRun:
    """What the nonlinear run flies and what it must meet (SI units, the plant's units: m, rad).

    ``gust`` (m/s) and ``noise_variance`` (m² per 100 Hz sample) default to the
    scenario's (the paper's 10 m/s and 0.9 m²); ``max_elevator`` None: the elevator
    must never reach its travel limit; ``airspeed`` the speed flown (m/s).
    """

    step: float
    max_error: float
    umin: float
    umax: float
    max_elevator: float | None = None
    gust: float | None = None
    noise_variance: float | None = None
    scenario: str = "paper_staircase"
    level: float = 100.0
    step_at: float = 2.0
    gust_at: float = 20.0
    settle: float = 10.0
    airspeed: float = 25.0
    seed: int = 0

    def __post_init__(self):
        for name in ("step", "max_error", "umin", "umax"):
            if not np.isfinite(getattr(self, name)):
                raise SynthesisError(f"nonlinear check: {name} must be finite")
        if self.max_error <= 0:
            raise SynthesisError(f"nonlinear check: the error limit must be > 0, got {self.max_error:g}")
        if self.gust is not None and not (np.isfinite(self.gust) and self.gust >= 0):
            raise SynthesisError(f"nonlinear check: gust amplitude must be >= 0 m/s, got {self.gust!r}")
        if self.noise_variance is not None and not (np.isfinite(self.noise_variance)
                                                    and self.noise_variance >= 0):
            raise SynthesisError("nonlinear check: altitude-noise variance must be >= 0 m^2, got "
                                 f"{self.noise_variance!r}")
        if self.max_elevator is not None and not (np.isfinite(self.max_elevator) and self.max_elevator > 0):
            raise SynthesisError(f"nonlinear check: elevator limit must be > 0 rad, got {self.max_elevator!r}")


def altitude_check(run: AltitudeRun, plant, discretise, scale=1.0, kv=0.0):
    """The hook for ``GateSpec.nonlinear_check``: ``f(K, Kd, [ff]) -> Check``.

    Parameters
    ----------
    run : AltitudeRun
    plant : LTI
        The identified model in the plant's units (pitch demand rad → height m): the
        simulator's controller check needs the closed loop it was designed for.
    discretise : callable
        ``discretise(K_continuous) -> K_discrete``, the same discretisation the export
        uses (so the law flown is the law written).
    scale : float
        The design's output unit (``u = scale·K e`` with e in metres; the feed-forward
        the gate passes is in design units too).
    kv : float
        A cascade's inner climb-rate gain ``SSC_KV`` (rad per m/s, plant units; 0: none),
        flown with the law.
    """
    import control as ct

    from gcs.verify.batchsim import GustSpec, RunDraws, SimSetup, simulate
    from gcs.verify.design import robust_controller
    from gcs.verify.errors import VerifyError
    from gcs.verify.reference import staircase_reference
    from gcs.verify.scenario import load_scenario

    scenario = load_scenario(run.scenario)
    loops = scenario.loop_params()
    airframe = scenario.airframe_params()
    dt = scenario.control_dt
    gust_amp = scenario.gust.amplitude if run.gust is None else run.gust
    variance = scenario.noise.variance if run.noise_variance is None else run.noise_variance
    duration = run.gust_at + 2 * scenario.gust.length / run.airspeed + run.settle
    reference = staircase_reference(duration, dt, run.level, (run.level + run.step,), run.step_at,
                                    duration, loops.tecs, extra=1.0)
    g = scenario.gust
    setup = SimSetup(duration=duration, reference=reference, airspeed=run.airspeed, altitude=run.level,
                     control_dt=dt, substeps=scenario.substeps, loops=loops,
                     noise_std=float(np.sqrt(variance)),
                     gust=GustSpec(length=g.length, speed=run.airspeed, shape=g.shape, axis=g.axis))
    draws = RunDraws([airframe], np.array([run.gust_at]), np.array([gust_amp]),
                     [np.random.SeedSequence(run.seed)])
    elevator_limit = airframe.max_elevator if run.max_elevator is None else run.max_elevator
    how = (f"a {run.step:g} m step through TECS's shaping, then a {gust_amp:g} m/s 1 - cosine gust "
           f"(body w, {g.length:.3g} m), altitude noise {variance:g} m^2, on the nonlinear plane")

    def check(Kc, _Kd=None, ff_design=0.0):
        Kd = discretise(ct.ss(Kc) * scale)
        ff = float(ff_design) * scale
        ctrl = robust_controller(Kd, ct.tf(plant), max(abs(run.umin), abs(run.umax)),
                                 name="gcs synth nonlinear check", airspeed=run.airspeed, ff=ff, kv=kv)
        ctrl = dataclasses.replace(ctrl, umin=float(np.float32(run.umin)), umax=float(np.float32(run.umax)))
        try:
            res = simulate(setup, ctrl, draws)
        except VerifyError as exc:      # does not fit the loop, or diverged: refused, with why
            return Check("nonlinear", np.inf, run.max_error, False, f"{how}: {exc}")
        f = {k: float(v[0]) for k, v in res.figures.items()}
        e_ok = f["max_error"] <= run.max_error
        if run.max_elevator is None:
            de_ok = f["saturated_time"] == 0.0
            de_text = (f"max |de| {f['max_elevator']:.3f} rad, {f['saturated_time']:.2f} s at the "
                       f"{elevator_limit:g} rad travel limit (must be 0)")
        else:
            de_ok = f["max_elevator"] <= run.max_elevator
            de_text = f"max |de| {f['max_elevator']:.3f} rad (must be <= {run.max_elevator:g})"
        why = [] if e_ok else [f"max |e| {f['max_error']:.3g} m above {run.max_error:g} m"]
        if not de_ok:
            why.append("elevator beyond its limit")
        detail = (("; ".join(why) + " — " if why else "") + f"{how}: max |e| (m); {de_text}; "
                  f"RMS e {f['rms_error']:.3g} m; FF {ff:.4g} rad per m/s"
                  + (f", KV {kv:.4g} rad per m/s" if kv else ""))
        return Check("nonlinear", f["max_error"], run.max_error, bool(e_ok and de_ok), detail)

    return check
