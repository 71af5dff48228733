"""Synthesis speed on the seed paper's P0 / W2hat problem (8-state weighted plant).

Times, per design type: the Riccati H∞ controller at a fixed suboptimal γ (sb10ad
job=4), the full H∞ design (γ_opt bisection + controller + verification), python-control's
`hinfsyn` on the same generalised plant (the ratios are against it), the mixed H2/H∞
LMI design with a pole region (Clarabel), preview gains (Np = 600) by the recursion and
by a brute-force DARE of the augmented system, and reduction + verification gate.
Prints a table, then one JSON line with every figure.

    python -m bench.synth_speed [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
import warnings

import numpy as np
import control as ct

from gcs.synth import (Disc, GateSpec, HalfPlane, PoleRegion, Sector, discretize_plant,
                       franchek_weights, hinf_mixsyn, mixed_h2hinf, mixed_plant, preview_gains,
                       preview_gains_dare, reduce_controller, tracking_plant, verify_design)
from gcs.synth.hinf import hinf_controller

__all__ = ["main"]


def _best(fn, repeat):
    """Fastest of ``repeat`` runs (s) and the last result."""
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    s = ct.tf("s")
    P0 = ct.tf([8, 22.16], [2, 51.2, 34.5, 112.5])
    W2hat = ct.tf(np.polymul([0.25, 0.7033, 0.4688], [1, -20]), np.polymul([0.002, 0.09, 1], [1, 20]))
    G_R = 1 / (s / 50 + 1) ** 2
    fw = franchek_weights(P0, W2hat, G_R, 0.6, 0.03, 0.01, low_frequency_boost=30, boost_corner=0.1)
    gp = tracking_plant(P0, fw.W1, fw.W2, 0.01, rho=1.0)
    region = PoleRegion((HalfPlane(0.002), Disc(100.0), Sector(np.radians(84))))
    r = args.repeat

    t_full, hres = _best(lambda: hinf_mixsyn(P0, fw.W1, fw.W2, 0.01, rho=1.0), r)
    t_fixed, _ = _best(lambda: hinf_controller(gp, hres.gamma), max(r, 20))
    t_hinfsyn, ct_out = _best(lambda: ct.hinfsyn(gp.P, 1, 1), r)
    mp = mixed_plant(P0, fw.W1, fw.W2, 0.01, rho=1.0, h2_noise=0.1)
    t_mixed, mres = _best(lambda: mixed_h2hinf(mp, hres.gamma, region), 1)
    Pd = discretize_plant(P0, 0.01)
    t_rec, pg = _best(lambda: preview_gains(Pd, 600, 50.0, 10.0), r)
    t_dare, (K1, K2) = _best(lambda: preview_gains_dare(Pd, 600, 50.0, 10.0), 1)
    spec = GateSpec(dt=0.01, region=region, W1=fw.W1, W2=fw.W2, W2hat=W2hat, G_R=G_R,
                    kappa=0.6, hbar=0.01, delta=0.03)

    def reduce_and_gate():
        red = reduce_controller(mres.controller, max_pole=50.0)
        return verify_design(P0, mres.controller, spec, reduced=red.controller)

    t_gate, rep = _best(reduce_and_gate, r)
    fig = {
        "machine": platform.processor() or platform.machine(),
        "gamma_opt": hres.gamma_opt, "gamma": hres.gamma, "hinf_norm": hres.hinf_norm,
        "hinfsyn_gamma": float(ct_out[2]),
        "hinfsyn_max_controller_pole": float(np.abs(ct.poles(ct_out[0])).max()),
        "hinf_max_controller_pole": float(np.abs(ct.poles(hres.controller)).max()),
        "mixed_hinf_norm": mres.hinf_norm, "mixed_h2_norm": mres.h2_norm,
        "mixed_h2_bound": mres.h2_bound, "gate_passed": rep.passed,
        "preview_rel_err_K2": float(np.abs(pg.K2 - K2).max() / np.abs(K2).max()),
        "t_hinf_fixed_gamma_s": t_fixed, "t_hinf_full_s": t_full, "t_hinfsyn_s": t_hinfsyn,
        "t_mixed_lmi_s": t_mixed, "t_preview_recursion_s": t_rec, "t_preview_dare_s": t_dare,
        "t_reduce_gate_s": t_gate,
        "ratio_fixed_vs_hinfsyn": t_fixed / t_hinfsyn, "ratio_full_vs_hinfsyn": t_full / t_hinfsyn,
        "ratio_mixed_vs_hinfsyn": t_mixed / t_hinfsyn, "ratio_dare_vs_recursion": t_dare / t_rec,
    }
    rows = [("Riccati H-inf at fixed gamma (sb10ad job=4)", t_fixed),
            ("H-inf design: bisection + controller + checks", t_full),
            ("python-control hinfsyn (same plant)", t_hinfsyn),
            ("mixed H2/H-inf LMI with region (2 SDPs)", t_mixed),
            ("preview gains Np=600, recursion", t_rec),
            ("preview gains Np=600, brute-force DARE", t_dare),
            ("reduction + verification gate", t_gate)]
    for name, t in rows:
        print(f"{name:<50} {t * 1e3:10.2f} ms   x{t / t_hinfsyn:8.3f} hinfsyn")
    print(json.dumps(fig))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
