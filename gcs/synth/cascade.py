"""Inner climb-rate loop of a classical cascade: its gain rule, the plant it leaves, the weight.

The cascade law is ``u = K e + F·ṙ + KV·(ṙ − ẏ)``: a static inner loop on the rate of
the output (the plane's altitude slot: pitch per m/s of climb-rate error, ``SSC_KV``,
the vehicle's estimated climb rate ``ẏ``) and the outer SISO controller ``K`` on the
error, designed by the ordinary pipeline on the inner-loop-closed plant

    P_in = P / (1 + KV·s·P),    S_in = 1 / (1 + KV·s·P),    T_in = 1 − S_in

(``P`` strictly proper, so ``s·P`` is proper). With ``w = K e + (F + KV)·ṙ`` the
plant input is ``u = S_in·w`` and the output ``y = P_in·w``.

* :func:`rate_loop_gain`: ``KV`` by a stated rule (below), not by tuning to a run;
* :func:`inner_plant` / :func:`inner_sensitivity`: ``P_in`` and ``S_in``;
* :func:`inner_weight`: the uncertainty weight carried over to ``P_in`` (see there);
* :func:`cascade_plant`: the rule's gain and what the outer design is given (``P_in``,
  ``Ŵ2·S_in``, ``S_in``); :func:`inner_feedforward`: the climb-rate feed-forward
  re-derived on ``P_in`` (``gcs.verify.design`` and ``gcs synth --rate-loop`` both);
* :func:`input_loop` / :func:`discrete_loops`: the whole law's loop broken at the plant
  input, ``L_u = (K + KV·s)·P``, continuous and at the on-board rate (what margins and
  robust stability are judged on), and the 100 Hz ``P_in``.

The rule for ``KV``: the largest gain whose inner loop (i) crosses over no higher than
the attitude loop's bandwidth as the model identifies it (``|pole|`` of P's fastest
non-integrating pole: above it the pitch demand no longer turns into flight-path
angle, and a rate loop there only feeds the attitude loop's lag), (ii) keeps a phase
margin of at least 60° and (iii) is robustly stable on its own with half the margin
left, ``‖Ŵ2·T_in‖∞ ≤ 0.5`` (so the outer loop has the other half, see
:func:`inner_weight`). The crossover grows monotonically with ``KV``, so the largest
gain is found by bisection over the crossover.

Pure functions over python-control objects; ``SynthesisError`` for every refusal.
"""

from dataclasses import dataclass

import numpy as np
import control as ct

from ._lti import as_tf, hinf_norm, siso_check
from .errors import SynthesisError
from .feedforward import rate_feedforward
from .weights import minimum_phase

__all__ = ["RateLoop", "CascadePlant", "rate_loop_gain", "cascade_plant", "inner_feedforward",
           "inner_plant", "inner_sensitivity", "inner_weight", "rate_model", "input_loop",
           "discrete_loops"]

PHASE_MARGIN_MIN = 60.0     # deg, rule (ii)
INNER_RS_MAX = 0.5          # ‖Ŵ2 T_in‖∞, rule (iii)


@dataclass(frozen=True)
class RateLoop:
    """The chosen inner gain and why: ``kv`` (input per unit output rate), its crossover
    (rad/s), phase margin (deg), ``‖Ŵ2 T_in‖∞``, the bandwidth bound and which rule binds."""

    kv: float
    crossover: float
    phase_margin: float
    robust: float
    bandwidth: float
    binding: str


def _coeffs(sys, name):
    tf = as_tf(sys, name)
    num = np.trim_zeros(np.atleast_1d(np.asarray(tf.num[0][0], float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(tf.den[0][0], float)), "f")
    return num, den


def rate_model(plant):
    """``s·P``: the output rate per unit input (P must be strictly proper)."""
    siso_check(plant, "plant")
    num, den = _coeffs(plant, "plant")
    if num.size >= den.size:
        raise SynthesisError("plant: an inner rate loop needs a strictly proper model (s·P proper)")
    return ct.tf(np.polymul(num, [1.0, 0.0]), den)


def _check_kv(kv):
    if not (np.isfinite(kv) and kv >= 0.0):
        raise SynthesisError(f"rate-loop gain KV must be finite and >= 0, got {kv!r}")


def inner_plant(plant, kv):
    """``P_in = P / (1 + KV·s·P)`` (transfer function; KV = 0 gives P back)."""
    _check_kv(kv)
    num, den = _coeffs(plant, "plant")
    rate_model(plant)
    closed = np.polyadd(den, kv * np.polymul(num, [1.0, 0.0]))
    return ct.tf(num, closed)


def inner_sensitivity(plant, kv):
    """``S_in = 1 / (1 + KV·s·P)``: the plant input per unit of the outer loop's input."""
    _check_kv(kv)
    num, den = _coeffs(plant, "plant")
    rate_model(plant)
    return ct.tf(den, np.polyadd(den, kv * np.polymul(num, [1.0, 0.0])))


def inner_weight(W2hat, plant, kv):
    """``Ŵ2_in = Ŵ2·S_in``: the multiplicative uncertainty weight for designing on P_in.

    With the true plant ``P = P0 (1 + δ)``, ``δ = Δ·Ŵ2``, ``‖Δ‖∞ ≤ 1``, the inner loop
    closed gives ``P_in,true / P_in − 1 = S_in·δ / (1 + T_in·δ)``: to first order in δ the
    error is ``S_in·δ``, bounded by ``|Ŵ2·S_in|`` — the rate loop attenuates the model
    error by ``|S_in|`` in its bandwidth, where ``|S_in| < 1``. That first-order bound is
    what the outer design is given; it is not by itself an exact bound. What makes the
    whole law safe is exact: the loop broken at the plant input is
    ``L_u = (K + KV s) P0`` with ``1 + L_u = (1 + KV s P0)(1 + K P_in)``, so
    ``T_u = 1 − S_in S_out`` and

        Ŵ2·T_u = Ŵ2·S_in·T_out + Ŵ2·T_in = Ŵ2_in·T_out + Ŵ2·T_in,

    hence ``‖Ŵ2 T_u‖∞ ≤ ‖Ŵ2_in T_out‖∞ + ‖Ŵ2 T_in‖∞``: robust stability of the cascade
    (``‖Ŵ2 T_u‖∞ < 1``) holds when the outer design keeps ``‖Ŵ2_in T_out‖∞`` below
    ``1 − ‖Ŵ2 T_in‖∞`` (≥ 0.5 by :func:`rate_loop_gain`'s rule), and the verification
    gate checks ``‖Ŵ2 T_u‖∞ < 1`` itself on the whole law.
    """
    Wn, Wd = _coeffs(W2hat, "W2hat")
    Sn, Sd = _coeffs(inner_sensitivity(plant, kv), "S_in")
    return ct.minreal(ct.tf(np.polymul(Wn, Sn), np.polymul(Wd, Sd)), verbose=False)


def _inner_figures(plant, kv, W2hat):
    """(upper crossover rad/s, phase margin there deg, ‖Ŵ2 T_in‖∞) of the inner loop.

    ``KV·s·P`` is small at both ends (the rate loop has no gain at DC), so |L| can cross
    1 twice; the bandwidth is the upper crossover, found on a grid and refined."""
    from scipy.optimize import brentq

    L = kv * rate_model(plant)
    mag = lambda w: abs(complex(ct.evalfr(L, 1j * w))) - 1.0  # noqa: E731
    grid = np.geomspace(1e-4, 1e4, 801)
    above = np.nonzero([mag(w) > 0 for w in grid])[0]
    if above.size == 0:
        wc, pm = 0.0, 180.0
    else:
        i = int(above[-1])
        wc = float(brentq(mag, grid[i], grid[i + 1])) if i + 1 < grid.size else float(grid[-1])
        pm = 180.0 + float(np.degrees(np.angle(complex(ct.evalfr(L, 1j * wc)))))
    T = ct.feedback(ct.ss(L), 1)
    rs = hinf_norm(ct.series(T, ct.ss(minimum_phase(W2hat)))) if W2hat is not None else 0.0
    return wc, pm, float(rs)


def rate_loop_gain(plant, W2hat=None, integrator=0.0, phase_margin_min=PHASE_MARGIN_MIN,
                   robust_max=INNER_RS_MAX, bandwidth=None):
    """The largest KV meeting the module's rule; a :class:`RateLoop`.

    ``integrator``: where the model's integrator sits (ε for an H∞ stand-in pole), so the
    attitude-loop pole is told from it; ``bandwidth`` overrides the identified one.

    Raises
    ------
    SynthesisError
        not a strictly proper stable SISO model with a non-integrating pole; or no
        positive gain meets the rule.
    """
    siso_check(plant, "plant")
    if ct.isdtime(plant, strict=True):
        raise SynthesisError("plant: the rate-loop rule needs a continuous model")
    rate_model(plant)
    _num, den = _coeffs(plant, "plant")
    poles = np.roots(den)
    if np.any(poles.real > 1e-9):
        raise SynthesisError("plant: unstable model; a static rate loop is not designed on it")
    others = poles[np.abs(poles + integrator) > 1e-6 * max(1.0, integrator)]
    if bandwidth is None:
        if others.size == 0:
            raise SynthesisError("plant: no pole besides the integrator (no attitude-loop bandwidth "
                                 "to keep the rate loop under)")
        bandwidth = float(np.max(np.abs(others)))
    if not (np.isfinite(bandwidth) and bandwidth > 0):
        raise SynthesisError(f"bandwidth must be finite and > 0, got {bandwidth!r}")

    def ok(kv):
        wc, pm, rs = _inner_figures(plant, kv, W2hat)
        return wc <= bandwidth and pm >= phase_margin_min and rs <= robust_max

    # |KV·jω·P(jω)| = 1 at ω = bandwidth gives the gain that puts the crossover there; the
    # crossover is monotone in KV, so bisect below the first gain that breaks a rule
    g = abs(complex(ct.evalfr(rate_model(plant), 1j * bandwidth)))
    lo, hi = 0.0, 1.0 / g
    if ok(hi):
        lo = hi
    else:
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    if lo <= 0.0:
        raise SynthesisError("no positive rate-loop gain meets the rule (crossover, phase margin, "
                             "robust stability of the inner loop)")
    wc, pm, rs = _inner_figures(plant, lo, W2hat)
    binding = ("bandwidth" if abs(wc - bandwidth) <= 1e-3 * bandwidth else
               "phase margin" if pm < phase_margin_min + 0.5 else "robust stability")
    return RateLoop(float(lo), wc, pm, rs, bandwidth, binding)


@dataclass(frozen=True)
class CascadePlant:
    """The inner loop chosen and what it leaves the outer design: ``rate`` (the
    :class:`RateLoop`), ``plant`` ``P_in``, ``weight`` ``Ŵ2·S_in`` and ``sensitivity`` ``S_in``."""

    rate: RateLoop
    plant: object
    weight: object
    sensitivity: object


def cascade_plant(plant, W2hat, integrator=0.0):
    """:func:`rate_loop_gain` on ``plant`` and ``W2hat``, then ``P_in``, ``Ŵ2_in``, ``S_in`` at that KV."""
    rl = rate_loop_gain(plant, W2hat, integrator=integrator)
    return CascadePlant(rl, inner_plant(plant, rl.kv), inner_weight(W2hat, plant, rl.kv),
                        inner_sensitivity(plant, rl.kv))


def inner_feedforward(plant, kv):
    """The feed-forward ``F`` of ``u = K e + F ṙ + KV (ṙ − ẏ)`` holding the reference's rate.

    ``P_in``'s inverse velocity gain less the ``KV`` the law already feeds on ``ṙ``; the
    inner loop moved the model's (stand-in) integrator, so it is P_in's slowest pole."""
    P_in = inner_plant(plant, kv)
    slow = float(np.min(np.abs(ct.poles(P_in))))
    return rate_feedforward(P_in, integrator=slow) - kv


def input_loop(plant, controller, kv):
    """``L_u = K·P + KV·s·P``: the whole law's loop broken at the plant input (continuous)."""
    P = ct.ss(plant)
    return ct.parallel(ct.series(ct.ss(controller), P), ct.ss(kv * rate_model(plant)))


def discrete_loops(plant, kv, dt):
    """At the on-board rate (ZOH plant, the rate loop closed at every sample):
    ``(Pd_in, Pd, Pd_rate)`` — the outer loop's plant, height and climb rate per input."""
    P = ct.ss(plant)
    rate_model(plant)                 # strictly proper: D = 0, so ẏ = C A x + C B u
    both = ct.ss(P.A, P.B, np.vstack([P.C, P.C @ P.A]), np.vstack([P.D, P.C @ P.B]))
    d2 = ct.sample_system(both, dt, method="zoh")
    Pd, Pr = d2[0, 0], d2[1, 0]
    inner = ct.feedback(d2, ct.ss([], [], [], [[0.0, kv]], dt), sign=-1)
    return inner[0, 0], Pd, Pr
