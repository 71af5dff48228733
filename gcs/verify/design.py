"""The altitude-loop design chain: identification experiment → model → controllers.

1. :func:`sweep_batch`: a closed-loop chirp flown by the batched simulator (the
   plane's full nonlinear model with the emulator's attitude loops and autothrottle):
   a stabilising proportional gain ``K_ID`` flies the altitude loop (the seed paper
   identifies h from δe in closed loop with k = −0.002 because the open loop is
   unstable), the chirp is added to its input as the SID axis-23 offset is, and the
   loop input, the pitch demand and the height are recorded. The same experiment flown
   by the emulator (``tests/system/altitude_design.sweep``) gives the same rows' shape;
2. :func:`identify`: the pitch-demand → height frequency response by the indirect
   method (H_r→h / H_r→θ, unbiased by the feedback), a transfer-function fit with a
   slow pole at −ε standing for the integrator (H∞ synthesis needs no pole on the
   imaginary axis), and a multiplicative uncertainty weight W2hat bounding the fit
   error in the band and a 0.1 s lag beyond;
3. :func:`synthesise`: Franchek weights, H∞ (mixsyn) for γ, then the mixed H2/H∞ LMI
   design with a pole region, reduction, the verification gate and Tustin at 100 Hz;
   with ``feedforward=True`` also the 2-DOF climb-rate feed-forward ``SSC_FF``: the
   inverse of the model's velocity gain (``gcs.synth.feedforward``), the share of it
   the effort limit κ leaves for a step of h̄ through G_R, gated with the law
   (``ff_peak_*``) and flown on the nonlinear plane (the gate's ``nonlinear`` check);
   :func:`preview_design`: the preview LQR on the same identified model (integrator
   restored) with a Kalman filter on the measured height.

:func:`paper_controllers` returns the controllers of the seed paper's comparison,
from the cached design file (``data/paper_design.json``) or designed afresh
(``redo=True``, about half a minute); :func:`write_design` writes that file.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields, replace
from importlib import resources
from pathlib import Path

import numpy as np

from .errors import VerifyError

__all__ = ["DT", "K_ID", "BAND", "EPS", "Design", "DESIGN", "PAPER_DESIGN", "identification_params",
           "controller_file", "identify", "frequency_response", "synthesise", "chirp", "sweep_batch",
           "robust_controller", "integrator_model", "height_rate_model", "design_paper", "with_design",
           "preview_design", "paper_controllers", "write_design", "read_design", "DESIGN_FILE",
           "PaperDesign", "ROBUST_NAME", "ROBUST_2DOF_NAME", "ROBUST_CASCADE_NAME", "CASCADE_FILE"]

DT = 0.01
K_ID = 0.02          # rad of pitch demand per m of height error: the identification loop
BAND = (0.2, 4.5)    # rad/s: what a 150 s chirp of 0.02-1 Hz supports
EPS = 0.05           # rad/s: the integrator's stand-in pole
DESIGN_FILE = "paper_design.json"
CASCADE_FILE = "paper_cascade.json"
_FORMAT = "skyloop-altitude-design"


@dataclass(frozen=True)
class Design:
    """Specifications and design choices of the altitude controller.

    kappa : pitch-demand limit (rad) = TECS_PITCH_MAX; delta, hbar : error limit and
    step (m) of the step-through-G_R specification; G_R a 3 s first-order approach with
    a 0.5 s lag (the TECS reference shaping); boost/corner : W1 low-frequency boost;
    scale : design output unit (1/scale m) which sets the weight of the control-effort
    (w3) and input-disturbance (rho) channels against the plant; region : closed-loop
    pole region; gamma_factor : γ over the H∞ optimum for the mixed design;
    w3_corner/w3_rise : when set, the control-effort weight rises from w3 by the factor
    w3_rise above w3_corner rad/s (first order, a pole at w3_rise·w3_corner inside the
    region), which rolls the controller off where only measurement noise lives;
    h2_noise : gain of the measurement-noise input of the H2 channel.
    """

    kappa: float = 0.26
    delta: float = 10.0
    hbar: float = 20.0
    boost: float = 10.0
    corner: float = 0.3
    scale: float = 0.03
    w3: float = 0.01
    rho: float = 1.0
    region: str = "halfplane:0.002,disc:50"
    gamma_factor: float = 2.0
    w3_corner: float | None = None
    w3_rise: float = 1.0
    h2_noise: float = 0.1


DESIGN = Design()
# For the seed paper's benchmark: the same specifications, with the control effort
# weighted up above the loop's bandwidth so 0.9 m² of white altitude noise per 100 Hz
# sample does not reach the elevator (a controller with a 1.2 rad/m feed-through
# would turn σ ≈ 0.95 m into a pitch demand pinned at its limits).
PAPER_DESIGN = Design(w3_corner=0.2, w3_rise=200.0)


def identification_params(gain=K_ID, umax=0.26):
    """A static-gain SSC set (order 0, D = gain), as ``gcs.synth.export`` writes it."""
    import control as ct

    from gcs.synth.export import controller_params

    return controller_params(ct.ss([], [], [], [[gain]], DT), -umax, umax)


def controller_file(path, Kd, report, kappa=DESIGN.kappa):
    """Export through the gate (``gcs.synth.export.export_controller``); returns the dict."""
    from gcs.synth.export import export_controller

    return export_controller(path, Kd, report, -kappa, kappa)


def frequency_response(rows):
    """Pitch demand → height response of a closed-loop sweep by the indirect method (H_r→h / H_r→θ)."""
    from gcs.ident.frequency import FrequencyResponse, SpectralOptions, frequency_responses

    r, theta, h = np.asarray(rows, float).T
    frs = frequency_responses((r - r.mean())[:, None], np.column_stack([theta - theta.mean(),
                                                                        h - h.mean()]),
                              DT, input_names=["r"], output_names=["theta", "h"],
                              options=SpectralOptions(band=(BAND[0], 6.0)))
    frt, frh = frs[("r", "theta")], frs[("r", "h")]
    return FrequencyResponse(omega=frt.omega, response=frh.response / frt.response,
                             coherence=np.minimum(frt.coherence, frh.coherence),
                             random_error=np.maximum(frt.random_error, frh.random_error),
                             averages=frt.averages, input_name="pitch_demand", output_name="height",
                             input_unit="rad", output_unit="m", kind="composite")


def identify(rows):
    """Nominal plant P0 (pitch demand rad → height m) and uncertainty weight W2hat.

    ``rows``: (loop-input offset m, pitch demand rad, height m) per 100 Hz sample.
    Returns (P0, W2hat, frequency response, fit).
    """
    import control as ct

    from gcs.ident.tffit import fit_transfer_function
    from gcs.ident.uncertainty import fit_multiplicative_weight

    fr = frequency_response(rows)
    fit = fit_transfer_function(fr, 0, 1, band=BAND, n_points=30,
                                known_factor=lambda w: 1.0 / (1j * w + EPS))
    P0 = ct.tf(fit.num, np.polymul([1.0, EPS], fit.den))
    w = fr.omega
    ok = fr.good(0.6) & (w <= BAND[1])
    rel = np.abs(fr.response[ok] / np.array([complex(P0(1j * x)) for x in w[ok]]) - 1.0)
    above = np.geomspace(5.0, 100.0, 12)
    envelope = np.concatenate([np.maximum(rel, 0.1),
                               np.maximum(rel.max(), 1.5 * np.abs(np.exp(-1j * above * 0.1) - 1))])
    W2hat = fit_multiplicative_weight(np.concatenate([w[ok], above]), envelope, order=1)[0]
    return P0, W2hat, fr, fit


def _w3(design):
    import control as ct

    if design.w3_corner is None or design.w3_rise == 1.0:
        return design.w3
    a = design.w3_corner
    return design.w3 * ct.tf([1.0 / a, 1.0], [1.0 / (design.w3_rise * a), 1.0])


def synthesise(P0, W2hat, design=DESIGN, feedforward=False, cascade=False):
    """Mixed H2/H∞ altitude controller; returns (discrete controller in m → rad, GateReport, info).

    ``cascade``: first close an inner climb-rate loop, pitch ``KV·(ḣ_ref − ḣ)`` (``SSC_KV``,
    the gain by ``gcs.synth.cascade.rate_loop_gain``'s rule on P0 and W2hat), then design
    the same way on ``P_in = P0/(1 + KV s P0)`` with the weight ``W2hat·S_in``
    (``inner_weight``); the feed-forward (with ``feedforward``) is P_in's inverse velocity
    gain less the ``KV`` the law already feeds, its share limited by κ at the plant input
    (``S_in`` of the law's output); the gate judges the whole law (``rate_feedback``).
    ``info["kv"]`` holds KV (0 without the cascade).

    ``feedforward``: also design the climb-rate feed-forward (rad per m/s; ``info``
    holds it as ``feedforward``, with ``feedforward_inverse`` 1/velocity gain and
    ``feedforward_share`` the part κ allows) and gate the 2-DOF law with it, on the
    linear step and on the nonlinear plane. Without it ``info["feedforward"]`` is 0.
    """
    import control as ct

    from gcs.synth import (GateSpec, discretize_controller, effort_limited_share, franchek_weights,
                           hinf_mixsyn, mixed_synthesis, parse_region, rate_feedforward,
                           reduce_controller, verify_design)
    from gcs.synth._lti import freqresp_mag
    from gcs.synth.gate import loop_functions

    s = ct.tf("s")
    G_R = 1 / ((3 * s + 1) * (0.5 * s + 1))
    lam = design.scale
    kv, inner, W_design, P_design = 0.0, {}, W2hat, P0
    if cascade:
        from gcs.synth.cascade import cascade_plant

        cp = cascade_plant(P0, W2hat, integrator=EPS)
        rl, kv = cp.rate, cp.rate.kv
        P_design, W_design = cp.plant, cp.weight
        inner = dict(inner_crossover=rl.crossover, inner_phase_margin=rl.phase_margin,
                     inner_robust=rl.robust, inner_bandwidth=rl.bandwidth)
    Ps = P_design * lam
    hbar, delta = design.hbar * lam, design.delta * lam
    fw = franchek_weights(Ps, W_design, G_R, design.kappa, delta, hbar,
                          low_frequency_boost=design.boost, boost_corner=design.corner)
    w3 = _w3(design)
    hres = hinf_mixsyn(Ps, fw.W1, fw.W2, w3, rho=design.rho, factor=design.gamma_factor)
    region = parse_region(design.region)
    mres = mixed_synthesis(Ps, hres.gamma, fw.W1, fw.W2, w3, design.rho, region,
                           h2_noise=design.h2_noise)
    red = reduce_controller(mres.controller, None, max_pole=1.0 / DT)
    # Franchek's |W1 S| + |W2 T| < 1 is a sufficient condition for the step specs; the
    # gate checks those specs directly (peak_control, peak_error), so the weights are
    # not passed and the sum is reported in `info` instead
    spec = GateSpec(dt=DT, region=region, W2hat=W2hat, G_R=G_R, kappa=design.kappa, hbar=hbar,
                    delta=delta)
    K = red.controller * lam        # u = K e with e in metres
    _gm, _pm, _sm, _wg, wc, _ws = ct.stability_margins(ct.series(ct.ss(K), ct.ss(P_design)))
    prewarp = float(wc) if np.isfinite(wc) and 0 < wc < np.pi / DT else None
    if cascade:
        # the gate is given the plant itself and judges the whole law (inner loop included);
        # Tustin prewarped at the outer loop's crossover, as exported
        spec.rate_feedback, spec.crossover = kv / lam, prewarp
    Kd = discretize_controller(K, DT, prewarp)
    ff = dict(feedforward=0.0)
    if feedforward:
        # the static inverse of the model's velocity gain (its integrator is the −EPS stand-in),
        # then the share of it a step of hbar through G_R leaves within kappa, for the full and
        # the reduced controller, on the gate's own time grid; in design units u per (m·lam)/s
        if cascade:
            from gcs.synth.cascade import inner_feedforward

            inverse, S_in = inner_feedforward(P0, kv), cp.sensitivity
        else:
            inverse, S_in = rate_feedforward(P0, integrator=EPS), None
        wc_full = ct.stability_margins(ct.series(ct.ss(mres.controller), ct.ss(Ps)))[4]
        t = np.linspace(0.0, 20.0 / max(wc_full if np.isfinite(wc_full) and wc_full > 0 else 0.1, 1e-3),
                        20001)
        share = min(effort_limited_share(Ps, Kx, inverse / lam, G_R, hbar, design.kappa, t,
                                         base=kv / lam, input_filter=S_in)
                    for Kx in (mres.controller, red.controller))
        ff = dict(feedforward=share * inverse, feedforward_inverse=inverse, feedforward_share=share)
        spec.feedforward = share * inverse / lam
        spec.nonlinear_check = _nonlinear_step_check(P0, lam, prewarp, design, kv=kv)
    report = verify_design(P0 * lam if cascade else Ps, mres.controller, spec, reduced=red.controller)
    lf = loop_functions(ct.ss(Ps), red.controller)
    omega = np.geomspace(1e-3, 1e3, 4000)
    franchek = float(np.max(freqresp_mag(ct.series(lf["S"], ct.ss(fw.W1)), omega)
                            + freqresp_mag(ct.series(lf["T"], ct.ss(fw.W2)), omega)))
    info = dict(gamma_opt=hres.gamma_opt, gamma=hres.gamma, hinf=mres.hinf_norm, h2=mres.h2_norm,
                order=red.order, crossover=float(wc), franchek_sum=franchek, kv=kv, **inner, **ff)
    return Kd, report, info


def _nonlinear_step_check(P0, lam, prewarp, design, hold=30.0, kv=0.0):
    """The gate's nonlinear hook: the exported 2-DOF law (with ``kv``: the cascade) on the
    full nonlinear plane.

    A step of h̄ up and back down (TECS's shaping, calm air, the nominal airframe, the
    batched simulator): max |e| ≤ δ, and the elevator never at its travel limit.
    """
    import control as ct

    from gcs.synth import Check, discretize_controller

    from .batchsim import RunDraws, SimSetup, simulate
    from .loops import PlaneLoopParams
    from .reference import staircase_reference

    def check(Kc, _Kd, ff_design):
        from sim.fixedwing import FixedWingParams

        Kd = discretize_controller(ct.ss(Kc) * lam, DT, prewarp)
        ff = ff_design * lam       # rad per m/s
        ctrl = robust_controller(Kd, P0, design.kappa, name="2-DOF gate check", ff=ff, kv=kv)
        duration = 5.0 + 2 * hold
        ref = staircase_reference(duration, DT, 100.0, (100.0 + design.hbar, 100.0), 5.0, hold,
                                  PlaneLoopParams().tecs, extra=1.0)
        airframe = FixedWingParams()
        draws = RunDraws([airframe], np.array([np.inf]), np.zeros(1), [np.random.SeedSequence(0)])
        f = {k: float(v[0]) for k, v in simulate(SimSetup(duration=duration, reference=ref), ctrl,
                                                 draws).figures.items()}
        ok = f["max_error"] <= design.delta and f["saturated_time"] == 0.0
        return Check("nonlinear", f["max_error"], design.delta, bool(ok),
                     f"2-DOF law (FF {ff:.4g}, KV {kv:.4g} rad per m/s) on the nonlinear plane, a {design.hbar:g} m "
                     f"step up and down through TECS's shaping: max |e| (m); max |de| "
                     f"{f['max_elevator']:.3f} of {airframe.max_elevator:g} rad, "
                     f"{f['saturated_time']:.2f} s at the limit")

    return check


# ------------------------------------------------------------------ identification flight
def chirp(t, magnitude, f_start, f_stop, record, fade_in, fade_out):
    """ArduPilot's exponential chirp (two dwell cycles at ``f_start``, raised-cosine fades)."""
    t = np.asarray(t, float)
    tc = 2.0 / f_start
    w0, w1 = 2 * math.pi * f_start, 2 * math.pi * f_stop
    B = math.log(w1 / w0)
    span = record - tc
    win = np.where(t <= fade_in, 0.5 - 0.5 * np.cos(math.pi * np.clip(t, 0, fade_in) / fade_in), 1.0)
    tail = t - (record - fade_out)
    win = np.where(tail > 0, 0.5 - 0.5 * np.cos(math.pi * np.clip(tail, 0, fade_out) / fade_out + math.pi),
                   win)
    phase = np.where(t <= tc, w0 * (t - tc), (w0 * span / B) * (np.exp(B * np.maximum(t - tc, 0) / span) - 1))
    return np.where((t <= 0) | (t > record), 0.0, magnitude * win * np.sin(phase))


def sweep_batch(duration=150.0, magnitude=4.0, f_start=0.02, f_stop=1.0, settle=10.0, params=None):
    """The closed-loop chirp flown by the batched simulator; rows (offset, pitch demand, height).

    The SSC identification set (static gain ``K_ID``, limits ±0.26 rad) flies level at
    100 m and 25 m/s; after ``settle`` s the chirp (SID_MAGNITUDE 4 m, 0.02–1 Hz, 5 s
    fade-in, 2 s fade-out, as the emulator's sweep) is added to the loop input.
    ``params``: a list of airframe parameter sets flown in one batch (a list of row
    arrays is returned); default the nominal airframe (one array).
    """
    from sim.fixedwing import FixedWingParams

    from .batchsim import RunDraws, SimSetup, simulate
    from .controllers import StateSpaceController
    from .reference import Reference

    steps = int(round((settle + duration) / DT))
    t = np.arange(steps + 2) * DT
    offset = chirp(t - settle, magnitude, f_start, f_stop, duration, 5.0, 2.0)
    flat = np.full(t.size, 100.0)
    # the offset enters after shaping, and not the climb-rate reference (as on board)
    ref = Reference("time", 0.0, DT, flat, flat + offset, np.zeros(t.size))
    ident = StateSpaceController("identification gain", np.zeros((0, 0)), np.zeros(0), np.zeros(0),
                                 K_ID, DT, -0.26, 0.26)
    setup = SimSetup(duration=settle + duration, reference=ref)
    runs = [FixedWingParams()] if params is None else list(params)
    n = len(runs)
    draws = RunDraws(runs, np.full(n, np.inf), np.zeros(n), [np.random.SeedSequence(0)] * n)
    traces = simulate(setup, ident, draws, trace=range(n)).traces
    k0 = int(round(settle / DT))
    rows = [np.column_stack([offset[:steps], traces[i]["pitch_demand"], traces[i]["height"]])[k0:]
            for i in range(n)]
    return rows[0] if params is None else rows


# ------------------------------------------------------------------ controllers
ROBUST_NAME = "robust (mixed H2/Hinf)"
ROBUST_2DOF_NAME = "robust 2-DOF (+ climb-rate FF)"
ROBUST_CASCADE_NAME = "robust cascade (climb-rate loop + H2/Hinf)"


def robust_controller(Kd, P0, kappa, info=None, name=ROBUST_NAME, airspeed=25.0, ff=0.0, kv=0.0):
    """The discrete design as the ``SSC_*`` slot flies it (values float32, as the vehicle holds them).

    ``ff``: the climb-rate feed-forward ``SSC_FF`` (rad per m/s; 0: the 1-DOF law);
    ``kv``: the cascade's inner climb-rate gain ``SSC_KV`` (rad per m/s; 0: none).
    """
    import control as ct

    from .controllers import StateSpaceController

    K = ct.ss(Kd)
    f32 = lambda m: np.asarray(m, np.float32).astype(float)  # noqa: E731
    n = K.nstates
    return StateSpaceController(
        name, f32(K.A).reshape(n, n), f32(K.B).reshape(n), f32(K.C).reshape(n), float(f32(K.D).ravel()[0]),
        float(K.dt), float(f32(-kappa)), float(f32(kappa)), airspeed=airspeed,
        plant_num=tuple(float(v) for v in np.ravel(P0.num[0][0])),
        plant_den=tuple(float(v) for v in np.ravel(P0.den[0][0])), ff=float(np.float32(ff)),
        kv=float(np.float32(kv)), info=dict(info or {}))


def integrator_model(P0):
    """P0 with its −ε stand-in pole put back on the origin (what the preview LQR is designed on)."""
    import control as ct

    num = np.ravel(P0.num[0][0])
    den = np.ravel(P0.den[0][0])
    q, r = np.polydiv(den, [1.0, EPS])
    if np.max(np.abs(r)) > 1e-6 * np.max(np.abs(den)):
        raise VerifyError("the model has no -EPS stand-in pole to restore as an integrator")
    return ct.tf(num, np.polymul([1.0, 0.0], q))


def height_rate_model(P):
    """``b0 / (s² + a1 s + a0)`` realised with the states height and climb rate."""
    import control as ct

    num = np.trim_zeros(np.ravel(P.num[0][0]), "f")
    den = np.ravel(P.den[0][0])
    if num.size != 1 or den.size != 3:
        raise VerifyError("a measured-state preview needs a model b0/(s^2 + a1 s + a0) "
                          f"(states height and climb rate); the model has numerator {num} and "
                          f"denominator {den}")
    a2, a1, a0 = den
    return ct.ss([[0.0, 1.0], [-a0 / a2, -a1 / a2]], [[0.0], [num[0] / a2]], [[1.0, 0.0]], [[0.0]])


def preview_design(P0, Np=600, Q=50.0, R=10.0, tol=None, state="measured", noise_var=0.9,
                   bias_var=1e-6, input_var=1e-4, kappa=0.26, name=None, airspeed=25.0):
    """Preview LQR (``gcs.synth.preview``) on the identified model.

    The model is P0 with the integrator restored, discretised by ZOH at ``DT``.
    ``state="measured"``: realised in height and climb rate, which the controller reads
    (the measured height, noise and all: the seed paper's full-state feedback);
    ``state="kalman"``: a Kalman filter estimates the state and a constant input bias
    (trim) from the measured height, ``noise_var`` m² per sample, the process noise an
    input disturbance of ``input_var`` rad² and a bias walk of ``bias_var`` rad² per
    sample. ``tol`` truncates the horizon where |K2| falls below ``tol`` × its peak for
    good (the tuned horizon).
    """
    import control as ct
    from scipy.linalg import solve_discrete_are

    from gcs.synth import discretize_plant, preview_gains

    from .controllers import PreviewController

    model = integrator_model(P0)
    Pd = ct.ss(discretize_plant(height_rate_model(model) if state == "measured" else model, DT))
    pg = preview_gains(Pd, Np, Q, R, tol=tol)
    A, B, C = Pd.A, Pd.B, Pd.C
    nx = A.shape[0]
    horizon = f"Np {Np}" if tol is None else f"tuned, {pg.horizon}"
    if state == "measured":
        return PreviewController(name or f"preview ({horizon})", A, B, C, pg.K1, pg.K2.ravel(),
                                 np.zeros(0), DT, -kappa, kappa, int(Np), float(Q), float(R),
                                 int(pg.horizon), state="measured", airspeed=airspeed,
                                 info=dict(poles=[complex(p) for p in pg.closed_loop_poles]))
    Aa = np.block([[A, B], [np.zeros((1, nx)), np.ones((1, 1))]])
    Ca = np.hstack([C, np.zeros((1, 1))])
    Ba = np.vstack([B, np.zeros((1, 1))])
    W = input_var * (Ba @ Ba.T)
    W[nx, nx] += bias_var
    W += 1e-12 * np.eye(nx + 1)
    P = solve_discrete_are(Aa.T, Ca.T, W, np.array([[noise_var]]))
    L = (P @ Ca.T) @ np.linalg.inv(Ca @ P @ Ca.T + noise_var)
    return PreviewController(name or f"preview + Kalman ({horizon})", A, B, C, pg.K1, pg.K2.ravel(),
                             L.ravel(), DT, -kappa, kappa, int(Np), float(Q), float(R),
                             int(pg.horizon), state="kalman", airspeed=airspeed,
                             info=dict(poles=[complex(p) for p in pg.closed_loop_poles]))


# ------------------------------------------------------------------ the cached design
@dataclass(frozen=True)
class PaperDesign:
    """What the comparison needs: the identified model and the robust design, with provenance.

    ``K_FF``: the 2-DOF law's climb-rate feed-forward (rad per m/s, ``SSC_FF``);
    ``K_KV``: the cascade's inner climb-rate gain (rad per m/s, ``SSC_KV``; 0, and
    optional in the file, for a design without the inner loop).
    """

    plant_num: tuple
    plant_den: tuple
    w2hat_num: tuple
    w2hat_den: tuple
    K_A: tuple
    K_B: tuple
    K_C: tuple
    K_D: float
    K_FF: float
    dt: float
    kappa: float
    design: dict
    info: dict
    gate: str
    source: str
    K_KV: float = 0.0

    def plant(self):
        import control as ct

        return ct.tf(list(self.plant_num), list(self.plant_den))

    def w2hat(self):
        import control as ct

        return ct.tf(list(self.w2hat_num), list(self.w2hat_den))

    def discrete(self):
        import control as ct

        n = len(self.K_B)
        return ct.ss(np.array(self.K_A, float).reshape(n, n), np.array(self.K_B, float).reshape(n, 1),
                     np.array(self.K_C, float).reshape(1, n), [[self.K_D]], self.dt)


def _tf_lists(sys):
    return (tuple(float(v) for v in np.ravel(sys.num[0][0])), tuple(float(v) for v in np.ravel(sys.den[0][0])))


def design_paper(design=PAPER_DESIGN, cascade=False, identified=None) -> PaperDesign:
    """Redo the whole chain: batched identification flight, identification, synthesis, gate.

    ``cascade``: the cascade law (inner climb-rate loop, then the 2-DOF design on P_in);
    ``identified``: (P0, W2hat, fit) of an identification already flown (shared by both).
    """
    import control as ct

    from gcs.synth import GateFailure

    if identified is None:
        P0, W2hat, _fr, fit = identify(sweep_batch())
    else:
        P0, W2hat, fit = identified
    Kd, report, info = synthesise(P0, W2hat, design, feedforward=True, cascade=cascade)
    if not report.passed:
        raise GateFailure(report)
    K = ct.ss(Kd)
    pn, pd = _tf_lists(P0)
    wn, wd = _tf_lists(W2hat)
    info = dict(info, fit_cost=float(fit.cost))
    return PaperDesign(pn, pd, wn, wd, tuple(float(v) for v in np.ravel(K.A)),
                       tuple(float(v) for v in np.ravel(K.B)), tuple(float(v) for v in np.ravel(K.C)),
                       float(np.ravel(K.D)[0]), float(info["feedforward"]), float(K.dt), design.kappa,
                       asdict(design),
                       {k: float(v) for k, v in info.items()}, report.summary(),
                       "batched closed-loop chirp (gcs.verify.design.sweep_batch) -> identify -> synthesise"
                       + (" (cascade: climb-rate loop, then on P_in)" if cascade else ""),
                       K_KV=float(info["kv"]))


def write_design(path, pd: PaperDesign) -> None:
    doc = dict(format=_FORMAT, version=2, **asdict(pd))
    Path(path).write_text(json.dumps(doc, indent=1) + "\n")


def read_design(path=None, packaged=DESIGN_FILE) -> PaperDesign:
    """The cached design (default: the packaged ``data/<packaged>``, the 2-DOF design;
    :data:`CASCADE_FILE` the cascade); strict reading."""
    from .scenario import strict_fields

    if path is None:
        text = resources.files("gcs.verify").joinpath("data").joinpath(packaged).read_text()
        source = f"gcs/verify/data/{packaged}"
    else:
        try:
            text = Path(path).read_text()
        except OSError as exc:
            raise VerifyError(f"{path}: cannot read the design file ({exc.strerror or exc})") from None
        source = str(path)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise VerifyError(f"{source}: not JSON ({exc.msg}, line {exc.lineno})") from None
    if not isinstance(doc, dict) or doc.get("format") != _FORMAT:
        raise VerifyError(f"{source}: not a {_FORMAT} file")
    body = {k: v for k, v in doc.items() if k not in ("format", "version")}
    names = [f.name for f in fields(PaperDesign)]
    strict_fields(source, "", body, names, [n for n in names if n != "K_KV"])
    tuples = {k: tuple(v) if isinstance(v, list) else v for k, v in body.items()}
    return PaperDesign(**tuples)


def paper_controllers(redo=False, design_path=None, tuned_tol=1e-3, airspeed=25.0, cascade_path=None):
    """The compared designs and the :class:`PaperDesign` behind them.

    Returns ((robust 1-DOF, robust 2-DOF, robust cascade, preview Np 600, preview tuned
    horizon, preview + Kalman Np 600), design); the two robust laws share the feedback,
    the 2-DOF one adds the design's climb-rate feed-forward ``K_FF``; the cascade is its
    own design (``data/paper_cascade.json``: an inner climb-rate loop ``K_KV``, then the
    2-DOF design on the inner-loop-closed plant, from the same identification; with
    another ``design_path`` and no ``cascade_path``, designed on that file's model).
    """
    if redo:
        P0, W2hat, _fr, fit = identify(sweep_batch())
        pd = design_paper(identified=(P0, W2hat, fit))
        pc = design_paper(cascade=True, identified=(P0, W2hat, fit))
    else:
        pd = read_design(design_path)
        if cascade_path or design_path is None:
            pc = read_design(cascade_path, packaged=CASCADE_FILE)
        else:
            # another design file: the cascade designed on that file's model (a few seconds)
            from types import SimpleNamespace

            pc = design_paper(cascade=True, identified=(pd.plant(), pd.w2hat(),
                                                        SimpleNamespace(cost=pd.info.get("fit_cost", math.nan))))
    P0 = pd.plant()
    robust = robust_controller(pd.discrete(), P0, pd.kappa, pd.info, airspeed=airspeed)
    robust2 = robust_controller(pd.discrete(), P0, pd.kappa, pd.info, name=ROBUST_2DOF_NAME,
                                airspeed=airspeed, ff=pd.K_FF)
    casc = robust_controller(pc.discrete(), pc.plant(), pc.kappa, pc.info, name=ROBUST_CASCADE_NAME,
                             airspeed=airspeed, ff=pc.K_FF, kv=pc.K_KV)
    preview = preview_design(P0, 600, 50.0, 10.0, kappa=pd.kappa, airspeed=airspeed)
    tuned = preview_design(P0, 600, 50.0, 10.0, tol=tuned_tol, kappa=pd.kappa, airspeed=airspeed)
    kalman = preview_design(P0, 600, 50.0, 10.0, state="kalman", kappa=pd.kappa, airspeed=airspeed)
    return (robust, robust2, casc, preview, tuned, kalman), pd


def with_design(**changes) -> Design:
    """:data:`PAPER_DESIGN` with ``changes`` (for experiments and the bench's options)."""
    return replace(PAPER_DESIGN, **changes)
