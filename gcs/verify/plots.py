"""Figures of a comparison (the seed paper's Figs. 6–10) and of a Monte Carlo, as PNG files.

Matplotlib with the Agg backend (no display): per condition, the reference against the
tracked heights of every controller, the tracking error, and the control effort (the
elevator deflection, with its limits); for a campaign, one histogram per figure.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["comparison_figures", "histogram_figure"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def comparison_figures(cmp, outdir, elevator_limit=0.6) -> list[Path]:
    """Write tracking, error and elevator plots per condition into ``outdir``; returns the paths."""
    plt = _pyplot()
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    paths = []
    for disturbance in sorted({r.disturbance for r in cmp.rows}):
        rows = [r for r in cmp.rows if r.disturbance == disturbance]
        tag = "disturbed" if disturbance else "calm"
        title = "gust + noise" if disturbance else "no disturbance"
        t = rows[0].trace["t"]
        # reference vs tracked (Figs. 6/9)
        fig, ax = plt.subplots(figsize=(10, 4.5))
        ax.plot(t, rows[0].trace["demand"], color="0.75", lw=1.0, label="demand")
        ax.plot(t, rows[0].trace["reference"], "k--", lw=1.2, label="reference")
        for r in rows:
            ax.plot(t, r.trace["height"], lw=0.9, label=r.controller)
        if cmp.min_clearance is not None:
            floor = rows[0].trace["height"] - rows[0].trace["clearance"] + cmp.min_clearance
            ax.plot(t, floor, color="tab:brown", lw=0.8, label=f"terrain + {cmp.min_clearance:g} m")
        ax.set(xlabel="time (s)", ylabel="height (m)", title=f"Reference and tracked height ({title})")
        ax.legend(fontsize=8, ncol=3)
        ax.grid(alpha=0.3)
        paths.append(_save(fig, outdir / f"tracking_{tag}.png", plt))
        # tracking error (Figs. 7/10)
        fig, ax = plt.subplots(figsize=(10, 4))
        for r in rows:
            ax.plot(t, r.trace["error"], lw=0.8, label=f"{r.controller} (max {r.figures['max_error']:.2f} m)")
        ax.set(xlabel="time (s)", ylabel="reference - height (m)", title=f"Tracking error ({title})")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        paths.append(_save(fig, outdir / f"error_{tag}.png", plt))
        # control effort (Fig. 8)
        fig, axes = plt.subplots(len(rows), 1, figsize=(10, 1.8 * len(rows) + 1), sharex=True, squeeze=False)
        for ax, r in zip(axes[:, 0], rows):
            ax.plot(t, r.trace["elevator"], lw=0.6, label="elevator")
            ax.plot(t, r.trace["pitch_demand"], lw=0.6, label="pitch demand")
            for s in (-1, 1):
                ax.axhline(s * elevator_limit, color="r", lw=0.7, ls=":")
            ax.set_ylabel("rad")
            ax.set_title(r.controller, fontsize=9)
            ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=8, loc="upper right")
        axes[-1, 0].set_xlabel("time (s)")
        fig.suptitle(f"Control effort ({title}); dotted: elevator limits")
        paths.append(_save(fig, outdir / f"effort_{tag}.png", plt))
    return paths


def histogram_figure(figures: dict, path, title="", limits: dict | None = None) -> Path:
    """One histogram per figure (``figures``: name → values per run); ``limits``: name → line."""
    plt = _pyplot()
    names = [k for k, v in figures.items() if np.any(np.isfinite(np.asarray(v, float)))]
    cols = min(3, max(1, len(names)))
    rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
    for ax, name in zip(axes.ravel(), names):
        v = np.asarray(figures[name], float)
        v = v[np.isfinite(v)]
        ax.hist(v, bins=40, color="tab:blue", alpha=0.8)
        for q in (50, 99):
            ax.axvline(np.percentile(v, q), color="k", lw=0.8, ls="--" if q == 50 else ":")
        if limits and name in limits:
            ax.axvline(limits[name], color="r", lw=1.0)
        ax.set_title(name, fontsize=9)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.suptitle(title)
    return _save(fig, Path(path), plt)


def _save(fig, path, plt):
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
