"""Identification report: Markdown, PNG plots (matplotlib Agg) and a one-screen summary.

`summary_text` is pure; `write_report` writes ``report.md`` plus ``bode_*.png`` (magnitude
and phase of data and model, with coherence), ``validation_*.png`` (time-domain checks)
and ``uncertainty.png`` (envelope and weight) into a directory.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["summary_text", "write_report", "plot_bode", "plot_time_validation", "plot_uncertainty"]


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name)


def summary_text(result) -> str:
    """A short text summary of an `IdentResult` (fits in one screen)."""
    lines = [f"log: {result.source}", f"method: {result.request.method}   sample time: {result.dt:.4g} s",
             "segments: " + ", ".join(f"{s.t0:.2f}-{s.t1:.2f} s ({s.source})" for s in result.segments)]
    if result.request.instrument:
        lines.append("estimate: joint input-output, referred to " + ", ".join(result.request.instrument))
    for key, fr in result.responses.items():
        lines.append(f"  {key[1]}/{key[0]}: mean coherence {fr.mean_coherence(result.request.band):.2f}")
    unc = getattr(result, "uncertainty", None)
    if unc is not None:
        lines.append(f"  family of {len(result.members)} models: nominal {unc.nominal_method}, "
                     f"|W2hat| {unc.weight_magnitude.min():.3g}…{unc.weight_magnitude.max():.3g} "
                     f"over {unc.omega[0]:.3g}…{unc.omega[-1]:.3g} rad/s, margin {unc.margin:.2f}")
    for key, fit in result.tf_fits.items():
        lines.append(f"  tf {key[1]}/{key[0]}: num {np.array2string(fit.num, precision=4)} "
                     f"den {np.array2string(fit.den, precision=4)} delay {fit.delay * 1e3:.1f} ms  J = {fit.cost:.1f}")
    for key, val in result.validation.items():
        lines.append(f"  {key[1]}/{key[0]}: validation fit {val['fit_percent']:.1f} %  Theil U {val['theil_u']:.3f}")
    if result.greybox is not None:
        g = result.greybox
        lines.append(f"  grey-box J_avg = {g.j_avg:.1f}")
        for n, v in g.values.items():
            if n in g.cramer_rao_percent:
                lines.append(f"    {n:6s} {v: .5g}  CR {g.cramer_rao_percent[n]:.1f} %  I {g.insensitivity_percent[n]:.1f} %")
    lines += [f"warning: {w}" for w in result.warnings]
    return "\n".join(lines)


def plot_bode(path, fr, model_response=None, title=""):
    """Bode plot of a `FrequencyResponse` with coherence, and a model response if given."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    ok = np.isfinite(fr.response)
    ax[0].semilogx(fr.omega[ok], fr.magnitude_db[ok], ".", label="data")
    ax[1].semilogx(fr.omega[ok], fr.phase_deg[ok], ".")
    if model_response is not None:
        mr = np.asarray(model_response)
        ax[0].semilogx(fr.omega, 20 * np.log10(np.abs(mr)), "-", label="model")
        ph = np.degrees(np.unwrap(np.angle(mr)))
        # Put the model's phase on the data's branch for display.
        if ok.any():
            ph += 360.0 * np.round((np.nanmedian(fr.phase_deg[ok]) - np.median(ph[ok])) / 360.0)
        ax[1].semilogx(fr.omega, ph, "-")
    ax[2].semilogx(fr.omega, fr.coherence, "k.")
    ax[2].axhline(0.6, color="r", lw=0.8)
    ax[0].set_ylabel("magnitude (dB)")
    ax[1].set_ylabel("phase (deg)")
    ax[2].set_ylabel("coherence γ²")
    ax[2].set_xlabel("frequency (rad/s)")
    ax[0].legend()
    ax[0].set_title(title or f"{fr.output_name}/{fr.input_name}")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_time_validation(path, time, measured, predicted, title=""):
    """Measured and predicted time histories."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(time, measured, label="measured")
    ax.plot(time, predicted, "--", label="model")
    ax.set_xlabel("time (s)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_uncertainty(path, unc):
    """Envelope (members' spread, measured bound) and |W2hat| of an `UncertaintyModel`."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.loglog(unc.omega, unc.envelope, ".", label="envelope")
    if unc.measured_bound is not None:
        ax.loglog(unc.omega, unc.measured_bound, "+", label="|Ĥ/P0 − 1| + 2√2 ε|Ĥ/P0|")
    ax.loglog(unc.omega, unc.weight_magnitude, "-", label="|W2hat|")
    ax.set_xlabel("frequency (rad/s)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_report(result, directory, uncertainty=None) -> Path:
    """Write ``report.md`` and its plots for an `IdentResult`; returns the Markdown path."""
    from gcs.ident.greybox import model_frequency_response

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    md = ["# Identification report", "", "```", summary_text(result), "```", ""]
    for key, fr in result.responses.items():
        model = None
        if key in result.tf_fits:
            model = result.tf_fits[key].response(fr.omega)
        elif result.greybox is not None:
            g = result.greybox
            i, o = result.request.inputs.index(key[0]), result.request.outputs.index(key[1])
            model = model_frequency_response(g.model, g.values, fr.omega)[:, o, i]
        name = f"bode_{_safe(key[1])}_{_safe(key[0])}.png"
        plot_bode(out / name, fr, model)
        md += [f"## {key[1]} / {key[0]}", "", f"![{name}]({name})", ""]
    for key, m in result.polynomial.items():
        i, j = result.request.inputs.index(key[0]), result.request.outputs.index(key[1])
        uu = np.concatenate([x[:, i] for x, _ in result.records])
        yy = np.concatenate([yv[:, j] for _, yv in result.records])
        t = np.arange(uu.size) * result.dt
        name = f"validation_{_safe(key[1])}_{_safe(key[0])}.png"
        plot_time_validation(out / name, t, yy, m.simulate(uu), f"{key[1]}/{key[0]} BJ{m.orders}")
        v = result.validation[key]
        md += [f"## Time domain {key[1]} / {key[0]}", "",
               f"Validation (last 30 %): fit {v['fit_percent']:.1f} %, Theil U {v['theil_u']:.3f}", "",
               f"![{name}]({name})", ""]
    if uncertainty is not None:
        plot_uncertainty(out / "uncertainty.png", uncertainty)
        md += ["## Uncertainty", "", f"margin {uncertainty.margin:.2f}, stable {uncertainty.stable}, "
               f"minimum phase {uncertainty.minimum_phase}", "", "![uncertainty.png](uncertainty.png)", ""]
    path = out / "report.md"
    path.write_text("\n".join(md))
    return path
