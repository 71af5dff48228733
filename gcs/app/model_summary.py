"""A few lines on an identified-model file (``gcs ident --out``), for the Tune screen.

`gcs.ident.report.summary_text` describes an in-memory `IdentResult` (coherence, fits
as they ran); a saved `ModelFile` holds only the outcome, so this summary is of what
synthesis will read: each transfer function's order, poles and zeros, DC gain and
bandwidth, the state-space model's size and poles, the fit figures, and whether the
file carries a nominal model with its uncertainty weight W2hat. Pure functions.
"""

import math
import warnings

import numpy as np

__all__ = ["model_summary", "tf_figures", "format_roots"]

_MAX_ROOTS = 6  # roots listed per polynomial (a grey-box model has a dozen states)


def format_roots(roots):
    """Roots as text, a complex pair once as ``a±bj``; ``none`` if there are none."""
    roots = [complex(r) for r in np.atleast_1d(roots)]
    if not roots:
        return "none"
    parts = []
    for r in sorted(roots, key=lambda r: (abs(r), r.imag)):
        if r.imag < -1e-9 * max(1.0, abs(r)):
            continue  # its conjugate is listed
        if abs(r.imag) <= 1e-9 * max(1.0, abs(r)):
            parts.append(f"{r.real:.3g}")
        else:
            parts.append(f"{r.real:.3g}±{r.imag:.3g}j")
    more = len(parts) - _MAX_ROOTS
    return ", ".join(parts[:_MAX_ROOTS]) + (f" (+{more} more)" if more > 0 else "")


def tf_figures(num, den, dt=None):
    """``(order, poles, zeros, dc_gain, bandwidth)`` of one transfer function.

    Coefficients in descending powers of s (``dt`` None) or z. The DC gain is inf for an
    integrator; the bandwidth (rad/s, −3 dB from the DC gain) is None where it is not
    defined (integrator, zero DC gain, beyond the Nyquist frequency).
    """
    import control as ct

    num = np.trim_zeros(np.asarray(num, dtype=float), "f")
    den = np.trim_zeros(np.asarray(den, dtype=float), "f")
    if den.size == 0 or not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
        raise ValueError("a transfer function needs finite coefficients and a nonzero denominator")
    num = num if num.size else np.zeros(1)
    sys = ct.tf(num, den) if dt is None else ct.tf(num, den, dt)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        dc = float(np.real(ct.dcgain(sys)))
        try:
            bandwidth = float(ct.bandwidth(sys))
        except (ValueError, ArithmeticError, NotImplementedError):
            bandwidth = math.nan
    if not math.isfinite(bandwidth) or bandwidth <= 0:
        bandwidth = None
    return den.size - 1, np.roots(den), np.roots(num), dc, bandwidth


def _gain(value):
    return "inf (integrator)" if math.isinf(value) else f"{value:.4g}"


def _tf_lines(label, entry):
    """Lines for one transfer-function dict or entry (``num``, ``den``, ``delay``, ``dt``)."""
    get = entry.get if isinstance(entry, dict) else lambda k, d=None: getattr(entry, k, d)
    dt, delay = get("dt"), get("delay") or 0.0
    try:
        order, poles, zeros, dc, bw = tf_figures(get("num"), get("den"), dt)
    except (TypeError, ValueError) as exc:
        return [f"{label}: unreadable ({exc})"]
    plane = "s" if dt is None else f"z, dt {dt:g} s"
    head = (f"{label}: order {order} ({plane}), DC gain {_gain(dc)}, bandwidth "
            + (f"{bw:.3g} rad/s" if bw is not None else "-")
            + (f", delay {1e3 * delay:.1f} ms" if delay else ""))
    return [head, f"  poles {format_roots(poles)}", f"  zeros {format_roots(zeros)}"]


def _fit_lines(figures):
    lines = []
    costs = figures.get("J") or {}
    if costs:
        text = ", ".join(f"{k} {v:.3g}" for k, v in costs.items() if isinstance(v, (int, float)))
        if figures.get("J_avg") is not None:
            text += f" (J_avg {figures['J_avg']:.3g})"
        lines.append(f"fit cost J: {text}")
    for key, v in (figures.get("validation") or {}).items():
        lines.append(f"fit {key}: {v.get('fit_percent', math.nan):.1f} % of the validation "
                     f"data, Theil U {v.get('theil_u', math.nan):.3f}")
    return lines or ["fit: no figures in the file"]


def model_summary(model, path=""):
    """A short text summary of a `gcs.ident.model_file.ModelFile` (one panel)."""
    prov = model.provenance or {}
    names_in = ", ".join(str(x.get("name", "?")) for x in model.inputs) or "?"
    names_out = ", ".join(str(x.get("name", "?")) for x in model.outputs) or "?"
    segments = prov.get("segments") or []
    origin = [f"method {prov['method']}"] if prov.get("method") else []
    if prov.get("log"):
        origin.append(f"log {prov['log']}")
    if segments:
        origin.append(f"{len(segments)} segment{'s' if len(segments) != 1 else ''}")
    lines = [f"model {path}".rstrip(), f"{names_in} -> {names_out}"
             + (f" ({', '.join(origin)})" if origin else "")]
    unc = model.uncertainty or {}
    if unc.get("nominal") is not None:
        label = f"nominal {unc.get('output', '')}/{unc.get('input', '')}"
        lines += _tf_lines(label, unc["nominal"])
    else:
        for tf in model.transfer_functions:
            lines += _tf_lines(f"{tf.output}/{tf.input}", tf)
    ss = model.state_space
    if ss:
        try:
            a = np.asarray(ss.get("A"), dtype=float).reshape(len(ss["A"]), -1)
            poles = np.linalg.eigvals(a)
            unstable = int(np.sum(poles.real > 0))
            lines += [f"state space: {a.shape[0]} states, {unstable} unstable pole"
                      f"{'s' if unstable != 1 else ''}"
                      + (f", delay {1e3 * ss['delay']:.1f} ms" if ss.get("delay") else ""),
                      f"  poles {format_roots(poles)}"]
        except (TypeError, ValueError, KeyError, np.linalg.LinAlgError) as exc:
            lines.append(f"state space: unreadable ({exc})")
    if not model.transfer_functions and not ss and unc.get("nominal") is None:
        lines.append("no transfer function or state-space model in the file")
    if model.parameters:
        crs = {n: p.get("cramer_rao_percent") for n, p in model.parameters.items()
               if isinstance(p, dict) and isinstance(p.get("cramer_rao_percent"), (int, float))}
        text = f"grey-box: {len(model.parameters)} parameters"
        if crs:
            worst = max(crs, key=crs.get)
            text += f", worst Cramér-Rao bound {crs[worst]:.1f} % ({worst})"
        lines.append(text)
    lines += _fit_lines(model.figures or {})
    if unc.get("weight") is not None:
        order = len(np.trim_zeros(np.asarray(unc["weight"].get("den", []), float), "f")) - 1
        margin = unc.get("margin")
        lines.append(f"W2hat: present, order {order}"
                     + (f", margin {margin:.2f}" if isinstance(margin, (int, float)) else "")
                     + ("" if unc.get("stable", True) else ", nominal UNSTABLE"))
    else:
        lines.append("W2hat: none (one segment: no uncertainty model for synthesis)")
    lines += [f"warning: {w}" for w in (model.figures or {}).get("warnings", [])]
    return "\n".join(lines)
