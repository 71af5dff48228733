"""``gcs synth MODEL.json --method hinf|h2|mixed|preview|pid|cascade ... --out FILE.param``.

Wire-up for ``gcs/cli.py`` (not edited here): ``add_parser(subparsers)`` adds the
``synth`` sub-command and ``run(args)`` executes it. Exit codes follow ``gcs``: 0 done,
1 the design failed the verification gate (nothing written), 2 bad input or an
impossible specification (nothing written). The model file format is described in
`gcs.synth.model`.

Slots (``--slot``; default: what the model file says, else ``plane-altitude``):

================  ======  ======================================================
slot              prefix  loop (input → output of the controller)
================  ======  ======================================================
plane-altitude    SSC_    height error m → pitch demand rad (``SSC_FF``: the
                          climb-rate feed-forward, ``--feedforward``)
heli-roll         SSH_    roll angle error rad → roll rate demand rad/s
                          (``SSH_ENABLE`` = 1: bit 0)
heli-pitch        SSH_    pitch angle error rad → pitch rate demand rad/s
                          (``SSH_ENABLE`` = 2: bit 1)
================  ======  ======================================================

The helicopter's slot holds one SISO controller for the axes ``SSH_ENABLE`` selects;
the export selects only the axis designed for.

A model file says which loop it models with a top-level ``"loop"`` (one of the slots);
a ``skyloop-model`` file whose input is a pitch demand (rad) and output a height (m)
is the plane's altitude loop. For that loop the gate's nonlinear check flies the law
to be exported on the nonlinear plane with the paper's gust and altitude noise
(`gcs.synth.nonlinear`; limits ``--delta`` m and the elevator's travel, or the
``--nl-*`` options); for other loops the report says why it is not applicable.

``--rate-loop`` (plane-altitude, ``hinf|h2|mixed``): the cascade law
``u = K e + F·ṙ + KV·(ṙ − ẏ)`` of `gcs.synth.cascade`, as ``gcs.verify.design`` builds
it: ``SSC_KV`` by ``rate_loop_gain``'s rule (printed with its inner crossover, phase
margin and ``‖Ŵ2·T_in‖∞``, and reported as the ``rate_loop_*`` checks), the outer
controller designed on ``P_in = P/(1 + KV·s·P)`` with the weight ``Ŵ2·|S_in|``, the
feed-forward (``--feedforward``) re-derived on ``P_in``, and the gate (nonlinear check
included) judging the whole law; exported with ``SSC_KV`` inside the checksum.

``--method cascade``: PID loops from inside out (`gcs.synth.pid`) for ``--vehicle
heli`` (rate → angle → velocity → position of ``--axis``) or ``plane`` (pitch rate →
pitch → altitude), the model file the innermost (rate) loop's, ``--stage-model
NAME=FILE`` an identified model for an outer stage; exported as the ArduPilot names
the autopilot reads (``ATC_RAT_*``, ``ATC_ANG_*``, ``PSC_*``; ``PTCH2SRV_*``, ``TECS_*``).
"""

import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import control as ct

from gcs.errors import os_error_text

from .discretize import discretize_controller, discretize_plant
from .errors import GateFailure, SynthesisError
from .export import controller_params, export_controller, export_pid, format_params
from .feedforward import effort_limited_share, rate_feedforward
from .cascade import INNER_RS_MAX, PHASE_MARGIN_MIN, cascade_plant, inner_feedforward
from .gate import Check, GateReport, GateSpec, verify_design
from .h2 import h2_tracking
from .hinf import hinf_mixsyn
from .lmi import mixed_synthesis
from .model import read_model
from .pid import (heli_cascade_params, helicopter_cascade, pid_at_crossover, plane_cascade,
                  plane_cascade_params)
from .preview import preview_gains
from .reduce import reduce_controller
from .regions import parse_region
from .weights import franchek_weights

__all__ = ["add_parser", "run", "SLOTS", "Slot", "model_loop"]

_DEFAULT_REGION = "halfplane:0.002,disc:100,sector:84"


@dataclass(frozen=True)
class Slot:
    """An on-board state-space slot: prefix, ``ENABLE`` value to write (None: leave it),
    the vehicle's output range (``<P>UMIN/UMAX``), whether it has ``<P>FF``."""

    prefix: str
    enable: int | None
    out_limit: float
    feedforward: bool
    units: str


SLOTS = {
    "plane-altitude": Slot("SSC", None, 1.0, True, "height error m -> pitch demand rad"),
    "heli-roll": Slot("SSH", 1, 10.0, False, "roll angle error rad -> roll rate demand rad/s"),
    "heli-pitch": Slot("SSH", 2, 10.0, False, "pitch angle error rad -> pitch rate demand rad/s"),
}


def add_parser(subparsers):
    """Add the ``synth`` sub-command to an argparse sub-parser collection."""
    p = subparsers.add_parser("synth", help="synthesise, verify and export a controller")
    p.add_argument("model", help="model JSON (plant num/den, optional w2hat, g_r, dt, loop)")
    p.add_argument("--method", required=True,
                   choices=["hinf", "h2", "mixed", "preview", "pid", "cascade"])
    p.add_argument("--out", required=True, metavar="FILE.param")
    p.add_argument("--slot", choices=sorted(SLOTS), default=None,
                   help="on-board slot to export for (default: the model file's loop, else "
                        "plane-altitude)")
    p.add_argument("--region", default=_DEFAULT_REGION,
                   help=f"pole region for mixed (default {_DEFAULT_REGION!r})")
    p.add_argument("--kappa", type=float, default=0.6, help="control limit |u| <= kappa")
    p.add_argument("--delta", type=float, default=None, help="tracking-error limit |e| <= delta")
    p.add_argument("--hbar", type=float, default=None, help="scaled step magnitude")
    p.add_argument("--scale", type=float, default=1.0,
                   help="design output unit (1/scale plant units): plant, hbar and delta are "
                        "scaled by it for the synthesis, the controller back")
    p.add_argument("--boost", type=float, default=30.0, help="W1 low-frequency boost")
    p.add_argument("--boost-corner", type=float, default=0.1, help="rad/s")
    p.add_argument("--rho", type=float, default=1.0, help="input-disturbance gain")
    p.add_argument("--w3", type=float, default=0.01, help="control weight")
    p.add_argument("--w3-corner", type=float, default=None,
                   help="rad/s above which the control weight rises by --w3-rise")
    p.add_argument("--w3-rise", type=float, default=1.0)
    p.add_argument("--h2-noise", type=float, default=0.1, help="mixed: H2 measurement-noise gain")
    p.add_argument("--gamma-factor", type=float, default=1.1)
    p.add_argument("--gamma", type=float, default=None,
                   help="required H-infinity gamma (default: --gamma-factor x the optimum)")
    p.add_argument("--franchek", choices=["gate", "report"], default="gate",
                   help="gate on max(|W1 S| + |W2 T|) < 1, or only report it (the step "
                        "specifications it is sufficient for are gated directly)")
    p.add_argument("--feedforward", action="store_true",
                   help="plane-altitude: also the climb-rate feed-forward SSC_FF (2-DOF)")
    p.add_argument("--rate-loop", action="store_true",
                   help="plane-altitude, hinf|h2|mixed: the cascade law, an inner climb-rate loop "
                        "SSC_KV by its rule, the controller designed on the inner-loop-closed plant")
    p.add_argument("--dt", type=float, default=None, help="on-board sample time (s)")
    p.add_argument("--order", type=int, default=None, help="reduced controller order")
    p.add_argument("--crossover", type=float, default=None,
                   help="PID crossover, or the cascade's innermost crossover (rad/s)")
    p.add_argument("--pm", type=float, default=60.0, help="PID phase margin (deg)")
    p.add_argument("--pid-names", default="PID_P,PID_I,PID_D,PID_FLTD",
                   help="parameter names for kp,ki,kd,tf")
    p.add_argument("--vehicle", choices=["heli", "plane"], default=None, help="cascade: the vehicle")
    p.add_argument("--axis", choices=["roll", "pitch"], default="roll", help="cascade (heli): the axis")
    p.add_argument("--separation", type=float, default=4.0,
                   help="cascade: each crossover this many times below the one inside it")
    p.add_argument("--airspeed", type=float, default=25.0, help="plane: design airspeed (m/s)")
    p.add_argument("--spdweight", type=float, default=1.0, help="cascade (plane): TECS_SPDWEIGHT")
    p.add_argument("--stage-model", action="append", default=[], metavar="STAGE=FILE",
                   help="cascade: identified model of an outer stage (repeatable)")
    p.add_argument("--np", type=int, default=600, help="preview length (samples)")
    p.add_argument("--q", type=float, default=50.0)
    p.add_argument("--r", type=float, default=10.0)
    p.add_argument("--preview-tol", type=float, default=1e-3)
    p.add_argument("--umin", type=float, default=None)
    p.add_argument("--umax", type=float, default=None)
    nl = p.add_argument_group("nonlinear check (plane-altitude)")
    nl.add_argument("--nl-step", type=float, default=None, help="step (m; default --hbar)")
    nl.add_argument("--nl-max-error", type=float, default=None, help="max |e| (m; default --delta)")
    nl.add_argument("--nl-max-elevator", type=float, default=None,
                    help="max |elevator| (rad; default: never at the travel limit)")
    nl.add_argument("--nl-gust", type=float, default=None, help="gust amplitude (m/s; default 10)")
    nl.add_argument("--nl-noise", type=float, default=None,
                    help="altitude-noise variance (m^2 per sample; default 0.9)")
    return p


def _need(args, *names):
    missing = [n for n in names if getattr(args, n) is None]
    if missing:
        raise SynthesisError(f"--method {args.method} needs " + ", ".join(f"--{m}" for m in missing))


# ------------------------------------------------------------------ which loop
_PITCH = re.compile(r"pitch|nav_?pitch|ptch", re.I)
_HEIGHT = re.compile(r"height|hgt|alt", re.I)


def model_loop(path):
    """The loop a model file says it models (a `SLOTS` key), or None when it does not say."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None                         # read_model has already diagnosed the file
    if not isinstance(doc, dict):
        return None
    loop = doc.get("loop")
    if loop is not None:
        if loop not in SLOTS:
            raise SynthesisError(f"{path}: loop {loop!r} is not one of {', '.join(sorted(SLOTS))}")
        return loop
    ins, outs = doc.get("inputs"), doc.get("outputs")
    if doc.get("format") and isinstance(ins, list) and isinstance(outs, list) and len(ins) == len(outs) == 1:
        i, o = ins[0], outs[0]
        if isinstance(i, dict) and isinstance(o, dict) and i.get("unit") == "rad" and o.get("unit") == "m" \
                and _PITCH.search(str(i.get("name", ""))) and _HEIGHT.search(str(o.get("name", ""))):
            return "plane-altitude"
    return None


def _slot(args):
    said = model_loop(args.model)
    if args.slot is not None and said is not None and args.slot != said:
        raise SynthesisError(f"--slot {args.slot} but the model file is the {said} loop")
    name = args.slot or said or "plane-altitude"
    # the nonlinear simulation flies only what is known to be the plane's altitude loop
    return name, SLOTS[name], (args.slot or said) == "plane-altitude"


def _limits(args, slot):
    umin = args.umin if args.umin is not None else -args.kappa
    umax = args.umax if args.umax is not None else args.kappa
    if not (np.isfinite(umin) and np.isfinite(umax) and umin < umax):
        raise SynthesisError(f"need finite --umin < --umax, got {umin:g}, {umax:g}")
    if max(abs(umin), abs(umax)) > slot.out_limit:
        raise SynthesisError(f"output limits {umin:g}..{umax:g} exceed the {slot.prefix} slot's range "
                             f"+-{slot.out_limit:g} ({slot.units})")
    return umin, umax


# ------------------------------------------------------------------ robust designs
def _w3(args):
    if args.w3_corner is None or args.w3_rise == 1.0:
        return args.w3
    if not (args.w3_corner > 0 and args.w3_rise > 0):
        raise SynthesisError("--w3-corner and --w3-rise must be positive")
    a = args.w3_corner
    return args.w3 * ct.tf([1.0 / a, 1.0], [1.0 / (args.w3_rise * a), 1.0])


def _integrator(plant, option="--feedforward", why="a climb-rate feed-forward inverts its velocity gain"):
    """Where the plant's integrator (or the slow stand-in pole of one) sits, as ``velocity_gain`` wants it."""
    poles = ct.poles(plant)
    real = poles[np.abs(poles.imag) < 1e-9].real
    if real.size == 0 or np.min(np.abs(real)) > 0.2:
        raise SynthesisError(f"{option} needs a plant that integrates (a pole at or near the "
                             f"origin, within 0.2 rad/s): {why}")
    return float(-real[np.argmin(np.abs(real))])


def _robust(args, model, dt, slot, umin, umax, nonlinear):
    _need(args, "delta", "hbar")
    if model.w2hat is None:
        raise SynthesisError(f"--method {args.method} needs 'w2hat' in the model file")
    lam = args.scale
    if not (np.isfinite(lam) and lam > 0):
        raise SynthesisError(f"--scale must be positive, got {lam!r}")
    if args.feedforward and not slot.feedforward:
        raise SynthesisError(f"--feedforward: the {slot.prefix} slot has no feed-forward gain")
    s = ct.tf("s")
    G_R = model.g_r if model.g_r is not None else 1 / (s / 50 + 1) ** 2
    cp, kv, rate_info = None, None, ""
    P_design, W_design = model.plant, model.w2hat
    if args.rate_loop:
        # the inner loop first (gcs.synth.cascade's rule), then the outer design on what it leaves
        cp = cascade_plant(model.plant, model.w2hat, integrator=_integrator(
            model.plant, "--rate-loop", "the rate loop's rule tells the attitude-loop pole from it"))
        rl, kv = cp.rate, cp.rate.kv
        P_design, W_design = cp.plant, cp.weight
        rate_info = (f"rate loop SSC_KV {kv:.4g} rad per m/s ({rl.binding} binds): inner crossover "
                     f"{rl.crossover:.4g} rad/s (<= {rl.bandwidth:.4g}), phase margin "
                     f"{rl.phase_margin:.1f} deg, ||W2hat T_in||inf {rl.robust:.3g}\n")
    Ps, hbar, delta = P_design * lam, args.hbar * lam, args.delta * lam
    fw = franchek_weights(Ps, W_design, G_R, args.kappa, delta, hbar,
                          low_frequency_boost=args.boost, boost_corner=args.boost_corner)
    region = parse_region(args.region) if args.method == "mixed" else None
    gated = args.franchek == "gate"
    spec = GateSpec(dt=dt, region=region, W1=fw.W1 if gated else None, W2=fw.W2 if gated else None,
                    W2hat=model.w2hat, G_R=G_R, kappa=args.kappa, hbar=hbar, delta=delta)
    w3 = _w3(args)
    if args.method == "h2":
        K = h2_tracking(Ps, fw.W1, fw.W2, w3, rho=args.rho).controller
        info = "H2"
    else:
        hres = hinf_mixsyn(Ps, fw.W1, fw.W2, w3, rho=args.rho, gamma=args.gamma,
                           factor=args.gamma_factor)
        info = f"Hinf gamma_opt {hres.gamma_opt:.4g}, gamma {hres.gamma:.4g}"
        K = hres.controller
        if args.method == "mixed":
            mres = mixed_synthesis(Ps, hres.gamma, fw.W1, fw.W2, w3, args.rho, region,
                                   h2_noise=args.h2_noise)
            info += (f"; mixed: Hinf {mres.hinf_norm:.4g}, H2 {mres.h2_norm:.4g} "
                     f"(bound {mres.h2_bound:.4g})")
            K = mres.controller
    red = reduce_controller(K, args.order, max_pole=1.0 / dt)   # the gate's |p|·dt limit
    Kr = red.controller

    if cp is None:
        def discretise(Kc):       # what is exported (controller in plant units) is what is checked
            return discretize_controller(Kc, dt, _crossover(model.plant, Kc))
    else:
        # the gate is given the plant itself and judges the whole law; Tustin prewarped at the
        # outer loop's crossover (on P_in), the same for the gate, the nonlinear run and the export
        wc = _crossover(P_design, Kr * lam)
        prewarp = wc if wc is not None and wc < np.pi / dt else None
        spec.rate_feedback, spec.crossover = kv / lam, prewarp

        def discretise(Kc):
            return discretize_controller(Kc, dt, prewarp)

    ff = None
    if args.feedforward:
        # the inverse of the plant's velocity gain, the share of it a step of hbar through G_R
        # leaves within kappa (full and reduced controller), on the gate's own time grid
        if cp is None:
            inverse, S_in = rate_feedforward(model.plant, integrator=_integrator(model.plant)), None
        else:       # P_in's inverse velocity gain less the KV the law already feeds
            inverse, S_in = inner_feedforward(model.plant, kv), cp.sensitivity
        wc = ct.stability_margins(ct.series(ct.ss(K), ct.ss(Ps)))[4]
        t = np.linspace(0.0, 20.0 / max(wc if np.isfinite(wc) and wc > 0 else 0.1, 1e-3), 20001)
        share = min(effort_limited_share(Ps, Kx, inverse / lam, G_R, hbar, args.kappa, t,
                                         base=(kv or 0.0) / lam, input_filter=S_in)
                    for Kx in (K, Kr))
        ff = share * inverse
        spec.feedforward = ff / lam
        info += f"; climb-rate feed-forward {ff:.4g} ({share:.3f} of 1/velocity gain {inverse:.4g})"
    if nonlinear:
        from .nonlinear import AltitudeRun, altitude_check
        run = AltitudeRun(step=args.nl_step if args.nl_step is not None else args.hbar,
                          max_error=args.nl_max_error if args.nl_max_error is not None else args.delta,
                          umin=umin, umax=umax, max_elevator=args.nl_max_elevator, gust=args.nl_gust,
                          noise_variance=args.nl_noise, airspeed=args.airspeed)
        spec.nonlinear_check = altitude_check(run, model.plant, discretise, lam, kv=kv or 0.0)
    report = verify_design(Ps if cp is None else model.plant * lam, K, spec, reduced=Kr)
    if cp is not None:
        report.checks[:0] = _rate_loop_checks(cp.rate)
    Kd = discretise(Kr * lam)
    return Kd, report, rate_info + info, ff, kv


def _rate_loop_checks(rl):
    """The inner loop's rule as gate lines (``rate_loop_gain`` chose KV to meet them)."""
    return [Check("rate_loop_crossover", rl.crossover, rl.bandwidth, rl.crossover <= rl.bandwidth,
                  f"rad/s: inner climb-rate loop (KV {rl.kv:.4g}) at most the attitude loop's bandwidth"),
            Check("rate_loop_phase_margin", rl.phase_margin, PHASE_MARGIN_MIN,
                  rl.phase_margin >= PHASE_MARGIN_MIN, "deg, inner loop", ">="),
            Check("rate_loop_robust", rl.robust, INNER_RS_MAX, rl.robust <= INNER_RS_MAX,
                  "||W2hat T_in||inf: half the robust-stability margin left to the outer loop")]


# ------------------------------------------------------------------ cascade
def _cascade(args, model):
    _need(args, "crossover", "vehicle")
    plants = {}
    for item in args.stage_model:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise SynthesisError(f"--stage-model {item!r}: expected STAGE=FILE")
        plants[name] = read_model(path).plant
    if args.vehicle == "heli":
        res = helicopter_cascade(model.plant, args.crossover, separation=args.separation,
                                 phase_margin=args.pm, plants=plants)
    else:
        res = plane_cascade(model.plant, args.airspeed, args.crossover, separation=args.separation,
                            phase_margin=args.pm, plants=plants)
    checks = []
    for name, g in res.gains.items():
        print(f"stage {name:<9} kp {g.kp:.5g} ki {g.ki:.5g} kd {g.kd:.5g} tf {g.tf:.4g}: crossover "
              f"{g.crossover_actual:.4g} rad/s (target {g.crossover:.4g}), phase margin "
              f"{g.phase_margin:.1f} deg, gain margin {g.gain_margin:.3g}")
        checks += [Check(f"{name}_stable", float(g.stable), 1.0, g.stable, "closed loop", ">="),
                   Check(f"{name}_phase_margin", g.phase_margin, 30.0, g.phase_margin >= 30.0, "deg", ">="),
                   Check(f"{name}_gain_margin", g.gain_margin, 2.0, g.gain_margin >= 2.0, "factor", ">=")]
    report = GateReport(checks)
    print(report.summary())
    report.raise_if_failed()
    params = (heli_cascade_params(res, args.axis) if args.vehicle == "heli"
              else plane_cascade_params(res, args.airspeed, args.spdweight))
    return params, report


def run(args):
    """Execute ``gcs synth``; returns the exit code (nothing is written on failure)."""
    try:
        model = read_model(args.model)
        dt = args.dt or model.dt
        if args.rate_loop and args.method not in ("hinf", "h2", "mixed"):
            raise SynthesisError(f"--rate-loop needs --method hinf, h2 or mixed, not {args.method}")
        if args.method in ("hinf", "h2", "mixed"):
            name, slot, nonlinear = _slot(args)
            if args.rate_loop and not nonlinear:
                raise SynthesisError(f"--rate-loop is for the plane-altitude slot (SSC_KV), not {name}"
                                     if name.startswith("heli") else
                                     "--rate-loop needs a model known to be the plane's altitude loop "
                                     "(--slot plane-altitude, or \"loop\" in the model file)")
            umin, umax = _limits(args, slot)
            Kd, report, info, ff, kv = _robust(args, model, dt, slot, umin, umax, nonlinear)
            print(info)
            print(report.summary())
            if not nonlinear:
                why = ("heli attitude: " if name.startswith("heli") else
                       "the model file does not say it is the plane's altitude loop (\"loop\": "
                       "\"plane-altitude\", or --slot): ")
                from .nonlinear import NOT_APPLICABLE
                print(f"nonlinear check: not applicable ({why}"
                      + (NOT_APPLICABLE if name.startswith("heli") else "its units are unknown") + ")")
            report.raise_if_failed()
            if slot.enable is None:
                export_controller(args.out, Kd, report, umin, umax, slot.prefix, ff, kv)
            else:                           # select the axis designed for (ENABLE is not in the CRC)
                params = {f"{slot.prefix}_ENABLE": slot.enable,
                          **controller_params(Kd, umin, umax, slot.prefix, ff)}
                export_pid(args.out, params, report)
            print(f"slot {name}: {slot.prefix}_* ({slot.units})")
        elif args.method == "cascade":
            params, report = _cascade(args, model)
            export_pid(args.out, params, report)
            print(", ".join(f"{n} {v:.4g}" for n, v in params.items()))
        elif args.method == "pid":
            _need(args, "crossover")
            g = pid_at_crossover(model.plant, args.crossover, args.pm)
            names = [n.strip() for n in args.pid_names.split(",")]
            if len(names) != 4:
                raise SynthesisError("--pid-names needs four names: kp,ki,kd,tf")
            report = GateReport([
                Check("stable", float(g.stable), 1.0, g.stable, "closed loop", ">="),
                Check("phase_margin", g.phase_margin, 30.0, g.phase_margin >= 30.0, "deg", ">="),
                Check("gain_margin", g.gain_margin, 2.0, g.gain_margin >= 2.0, "factor", ">=")])
            print(f"PID kp {g.kp:.5g} ki {g.ki:.5g} kd {g.kd:.5g} tf {g.tf:.4g}")
            print(report.summary())
            export_pid(args.out, dict(zip(names, (g.kp, g.ki, g.kd, g.tf))), report)
        else:   # preview
            Pd = discretize_plant(model.plant, dt)
            pg = preview_gains(Pd, args.np, args.q, args.r, tol=args.preview_tol)
            ok = bool(np.all(np.abs(pg.closed_loop_poles) < 1))
            report = GateReport([Check("discrete_stable", float(np.max(np.abs(pg.closed_loop_poles))),
                                       1.0, ok, "max |eig(A - B K1)|", "<")])
            params = {"PRV_N": pg.horizon, "PRV_DT": dt}
            params.update({f"PRV_K1_{i}": float(v) for i, v in enumerate(pg.K1.ravel())})
            params.update({f"PRV_K2_{i}": float(v) for i, v in enumerate(pg.K2.ravel())})
            format_params(params)   # validates names before anything is written
            print(f"preview: horizon {pg.horizon} of {args.np}; poles "
                  + ", ".join(f"{p:.4g}" for p in pg.closed_loop_poles))
            print(report.summary())
            export_pid(args.out, params, report)
    except GateFailure as exc:
        print(f"gcs synth: {exc}", file=sys.stderr)
        return 1
    except SynthesisError as exc:
        print(f"gcs synth: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"gcs synth: {os_error_text(exc)}", file=sys.stderr)
        return 2
    print(f"wrote {args.out}")
    return 0


def _crossover(P, K):
    _gm, _pm, _sm, _wg, wc, _ws = ct.stability_margins(ct.series(ct.ss(K), ct.ss(P)))
    return float(wc) if np.isfinite(wc) and wc > 0 else None
