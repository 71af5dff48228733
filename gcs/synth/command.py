"""``gcs synth MODEL.json --method hinf|h2|mixed|preview|pid ... --out FILE.param``.

Wire-up for ``gcs/cli.py`` (not edited here): ``add_parser(subparsers)`` adds the
``synth`` sub-command and ``run(args)`` executes it. Exit codes follow ``gcs``: 0 done,
1 the design failed the verification gate (nothing written), 2 bad input or an
impossible specification (nothing written). The model file format is described in
`gcs.synth.model`.
"""

import sys

import numpy as np
import control as ct

from .discretize import discretize_controller, discretize_plant
from .errors import GateFailure, SynthesisError
from .export import export_controller, export_pid, format_params
from .gate import Check, GateReport, GateSpec, verify_design
from .h2 import h2_tracking
from .hinf import hinf_mixsyn
from .lmi import mixed_synthesis
from .model import read_model
from .pid import pid_at_crossover
from .preview import preview_gains
from .reduce import reduce_controller
from .regions import parse_region
from .weights import franchek_weights

__all__ = ["add_parser", "run"]

_DEFAULT_REGION = "halfplane:0.002,disc:100,sector:84"


def add_parser(subparsers):
    """Add the ``synth`` sub-command to an argparse sub-parser collection."""
    p = subparsers.add_parser("synth", help="synthesise, verify and export a controller")
    p.add_argument("model", help="model JSON (plant num/den, optional w2hat, g_r, dt)")
    p.add_argument("--method", required=True, choices=["hinf", "h2", "mixed", "preview", "pid"])
    p.add_argument("--out", required=True, metavar="FILE.param")
    p.add_argument("--region", default=_DEFAULT_REGION,
                   help=f"pole region for mixed (default {_DEFAULT_REGION!r})")
    p.add_argument("--kappa", type=float, default=0.6, help="control limit |u| <= kappa")
    p.add_argument("--delta", type=float, default=None, help="tracking-error limit |e| <= delta")
    p.add_argument("--hbar", type=float, default=None, help="scaled step magnitude")
    p.add_argument("--boost", type=float, default=30.0, help="W1 low-frequency boost")
    p.add_argument("--boost-corner", type=float, default=0.1, help="rad/s")
    p.add_argument("--rho", type=float, default=1.0, help="input-disturbance gain")
    p.add_argument("--w3", type=float, default=0.01, help="control weight")
    p.add_argument("--gamma-factor", type=float, default=1.1)
    p.add_argument("--dt", type=float, default=None, help="on-board sample time (s)")
    p.add_argument("--order", type=int, default=None, help="reduced controller order")
    p.add_argument("--crossover", type=float, default=None, help="PID crossover (rad/s)")
    p.add_argument("--pm", type=float, default=60.0, help="PID phase margin (deg)")
    p.add_argument("--pid-names", default="PID_P,PID_I,PID_D,PID_FLTD",
                   help="parameter names for kp,ki,kd,tf")
    p.add_argument("--np", type=int, default=600, help="preview length (samples)")
    p.add_argument("--q", type=float, default=50.0)
    p.add_argument("--r", type=float, default=10.0)
    p.add_argument("--preview-tol", type=float, default=1e-3)
    p.add_argument("--umin", type=float, default=None)
    p.add_argument("--umax", type=float, default=None)
    return p


def _need(args, *names):
    missing = [n for n in names if getattr(args, n) is None]
    if missing:
        raise SynthesisError(f"--method {args.method} needs " + ", ".join(f"--{m}" for m in missing))


def _robust(args, model, dt):
    _need(args, "delta", "hbar")
    if model.w2hat is None:
        raise SynthesisError(f"--method {args.method} needs 'w2hat' in the model file")
    s = ct.tf("s")
    G_R = model.g_r if model.g_r is not None else 1 / (s / 50 + 1) ** 2
    fw = franchek_weights(model.plant, model.w2hat, G_R, args.kappa, args.delta, args.hbar,
                          low_frequency_boost=args.boost, boost_corner=args.boost_corner)
    region = parse_region(args.region) if args.method == "mixed" else None
    spec = GateSpec(dt=dt, region=region, W1=fw.W1, W2=fw.W2, W2hat=model.w2hat, G_R=G_R,
                    kappa=args.kappa, hbar=args.hbar, delta=args.delta)
    if args.method == "h2":
        K = h2_tracking(model.plant, fw.W1, fw.W2, args.w3, rho=args.rho).controller
        info = "H2"
    else:
        hres = hinf_mixsyn(model.plant, fw.W1, fw.W2, args.w3, rho=args.rho,
                           factor=args.gamma_factor)
        info = f"Hinf gamma_opt {hres.gamma_opt:.4g}, gamma {hres.gamma:.4g}"
        K = hres.controller
        if args.method == "mixed":
            mres = mixed_synthesis(model.plant, hres.gamma, fw.W1, fw.W2, args.w3, args.rho,
                                   region, h2_noise=0.1)
            info += (f"; mixed: Hinf {mres.hinf_norm:.4g}, H2 {mres.h2_norm:.4g} "
                     f"(bound {mres.h2_bound:.4g})")
            K = mres.controller
    red = reduce_controller(K, args.order, max_pole=1.0 / dt)   # the gate's |p|·dt limit
    report = verify_design(model.plant, K, spec, reduced=red.controller)
    return red.controller, report, info, spec


def run(args):
    """Execute ``gcs synth``; returns the exit code (nothing is written on failure)."""
    try:
        model = read_model(args.model)
        dt = args.dt or model.dt
        if args.method in ("hinf", "h2", "mixed"):
            Kr, report, info, spec = _robust(args, model, dt)
            print(info)
            print(report.summary())
            lim = args.kappa
            umin = args.umin if args.umin is not None else -lim
            umax = args.umax if args.umax is not None else lim
            Kd = discretize_controller(Kr, dt, _crossover(model.plant, Kr))
            export_controller(args.out, Kd, report, umin, umax)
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
        print(f"gcs synth: cannot access {getattr(exc, 'filename', '') or ''}: {exc.strerror or exc}",
              file=sys.stderr)
        return 2
    print(f"wrote {args.out}")
    return 0


def _crossover(P, K):
    _gm, _pm, _sm, _wg, wc, _ws = ct.stability_margins(ct.series(ct.ss(K), ct.ss(P)))
    return float(wc) if np.isfinite(wc) and wc > 0 else None
