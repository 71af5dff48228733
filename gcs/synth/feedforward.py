"""Reference-rate feed-forward of a two-degree-of-freedom loop: its gain and its step response.

The 2-DOF law is ``u = K e + F·ṙ``: the feedback ``K`` acts on the error ``e = r − y``,
the static gain ``F`` on the rate ``ṙ`` of the shaped reference (the plane's altitude
slot: pitch demand per m/s of the reference climb rate, ``SSC_FF``). For a plant that
integrates — height from pitch demand is an integrator behind the attitude loop,
``P(s) = g·G(s)/s`` with ``G(0) = 1`` — the steady climb rate per unit input is the
velocity gain ``g = lim_{s→0} s·P(s)``, and ``F = 1/g`` is the input that holds the
reference's climb rate with no error left for the feedback to integrate: the static
inverse of the plant's integrating part (its lag ``G`` is left to the feedback).

* :func:`velocity_gain` / :func:`rate_feedforward`: ``g`` and ``1/g`` from a model,
  refusing a model that does not integrate, integrates twice, or whose gain is
  unusable (zero, non-finite, unstable remainder, the wrong sign);
* :func:`reference_step`: control and error of the 2-DOF loop for a step of ``hbar``
  through the reference model ``G_R`` (what the verification gate checks against κ);
* :func:`effort_limited_share`: the largest share ``α ∈ [0, 1]`` of a gain for which
  that step's control stays within κ — the feed-forward takes what the effort
  specification leaves the feedback.

Pure functions over python-control objects; ``SynthesisError`` for every refusal.
"""

import numpy as np
import control as ct

from ._lti import as_tf, loop_functions, siso_check
from .errors import SynthesisError

__all__ = ["velocity_gain", "rate_feedforward", "reference_step", "effort_limited_share"]

_POLE_TOL = 1e-6        # |p − (−integrator)| that counts as the integrator's pole (1/s)
_SHARE_MARGIN = 1e-3    # the share stops this far (relative) inside κ: off the boundary of ≤ κ


def velocity_gain(plant, integrator=0.0, positive=True):
    """``lim_{s→0} (s + integrator)·P(s)``: the plant's steady output rate per unit input.

    Parameters
    ----------
    plant : LTI
        Continuous SISO model with a pole at ``s = −integrator``.
    integrator : float
        Where the model's integrator sits: 0 for a true integrator, ε for the slow
        stand-in pole an H∞ design uses instead (``gcs.verify.design.EPS``).
    positive : bool
        Refuse a negative gain (the plane's pitch demand must climb, not sink).

    Raises
    ------
    SynthesisError
        Not a continuous SISO model; no pole at ``−integrator``; a second pole at the
        origin; the rest of the model unstable (no steady rate); a zero or non-finite
        gain; a negative one when ``positive``.
    """
    siso_check(plant, "plant")
    if ct.isdtime(plant, strict=True):
        raise SynthesisError("plant: the velocity gain needs a continuous model")
    if not np.isfinite(integrator) or integrator < 0:
        raise SynthesisError(f"integrator pole position must be finite and >= 0, got {integrator!r}")
    tf = as_tf(plant, "plant")
    num = np.trim_zeros(np.atleast_1d(np.asarray(tf.num[0][0], float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(tf.den[0][0], float)), "f")
    if num.size == 0:
        raise SynthesisError("plant: the model is zero (no velocity gain)")
    poles = np.roots(den) if den.size > 1 else np.zeros(0)
    at = -float(integrator)
    if poles.size == 0 or np.min(np.abs(poles - at)) > _POLE_TOL * max(1.0, abs(at)):
        where = "the origin" if at == 0 else f"s = {at:g}"
        raise SynthesisError(f"plant: no integrator (no pole at {where}): a rate feed-forward "
                             "needs a model whose output integrates the input")
    rest, remainder = np.polydiv(den, [1.0, -at])
    if np.max(np.abs(remainder)) > 1e-6 * np.max(np.abs(den)):
        raise SynthesisError("plant: the integrator's pole does not factor out of the denominator")
    rest_poles = np.roots(rest) if rest.size > 1 else np.zeros(0)
    if rest_poles.size and np.min(np.abs(rest_poles)) <= _POLE_TOL:
        raise SynthesisError("plant: more than one integrator (the output rate does not settle "
                             "for a constant input)")
    if rest_poles.size and np.max(rest_poles.real) >= 0:
        raise SynthesisError("plant: unstable apart from the integrator (max Re "
                             f"{np.max(rest_poles.real):.4g}): no steady rate to invert")
    g = float(np.polyval(num, 0.0) / np.polyval(rest, 0.0))
    if not np.isfinite(g) or g == 0.0:
        raise SynthesisError(f"plant: velocity gain {g!r} (a zero at the origin?): nothing to invert")
    if positive and g < 0:
        raise SynthesisError(f"plant: velocity gain {g:.4g} < 0 (a positive input must raise the "
                             "output's rate: wrong sign or wrong model)")
    return g


def rate_feedforward(plant, integrator=0.0, positive=True):
    """``F = 1 / velocity_gain(plant)``: input per unit of reference rate (see the module)."""
    return 1.0 / velocity_gain(plant, integrator, positive)


def _rate_model(G_R):
    """``s·G_R``: the reference's rate for a unit step demand (needs G_R strictly proper)."""
    tf = as_tf(G_R, "G_R")
    num = np.trim_zeros(np.atleast_1d(np.asarray(tf.num[0][0], float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(tf.den[0][0], float)), "f")
    if num.size >= den.size:
        raise SynthesisError("G_R must be strictly proper for a rate feed-forward (a step through "
                             "it must have a finite rate)")
    return ct.ss(ct.tf(np.polymul(num, [1.0, 0.0]), den))


def _responses(plant, controller, G_R, hbar, t, input_filter=None):
    """Step responses (×hbar) of u and e for the feedback alone and per unit feed-forward gain."""
    lf = loop_functions(plant, controller)
    GR = ct.ss(G_R) if G_R is not None else ct.ss([], [], [], [[1.0]])
    # the plant's own input when the law's output reaches it through a filter (a cascade's
    # inner loop: u = S_in·w, gcs.synth.cascade); the error is unchanged
    to_u = ct.ss(input_filter) if input_filter is not None else ct.ss([], [], [], [[1.0]])

    def step(sys):
        return np.asarray(ct.step_response(sys, t).outputs).ravel() * hbar

    u_fb, e_fb = step(ct.series(GR, lf["KS"], to_u)), step(ct.series(GR, lf["S"]))
    if G_R is None:
        return u_fb, e_fb, None, None
    rate = _rate_model(G_R)
    # u = S (K r + F ṙ), e = S r − P S F ṙ: per unit F, S ṙ and −P S ṙ
    return u_fb, e_fb, step(ct.series(rate, lf["S"], to_u)), -step(ct.series(rate, lf["PS"]))


def reference_step(plant, controller, G_R, hbar, t, feedforward=0.0, input_filter=None):
    """Control and error (arrays over ``t``) for a step of ``hbar`` through ``G_R``.

    The loop is ``u = K e + F ṙ`` (``F = feedforward``, ``ṙ`` the rate of the shaped
    reference); ``G_R`` None is an unshaped step, which allows no feed-forward.
    ``input_filter``: the control returned is this filter of the law's output (a
    cascade's ``S_in``: ``plant`` is then ``P_in`` and ``F`` includes ``KV``).
    """
    u_fb, e_fb, u_ff, e_ff = _responses(ct.ss(plant), ct.ss(controller), G_R, hbar, t, input_filter)
    if feedforward == 0.0:
        return u_fb, e_fb
    if u_ff is None:
        raise SynthesisError("a rate feed-forward needs the reference dynamics G_R (an unshaped "
                             "step has no finite rate)")
    return u_fb + feedforward * u_ff, e_fb + feedforward * e_ff


def effort_limited_share(plant, controller, gain, G_R, hbar, kappa, t, base=0.0, input_filter=None):
    """Largest ``α ∈ [0, 1]`` with ``max_t |u(t)| ≤ κ`` for the step, the feed-forward ``base + α·gain``.

    ``base``/``input_filter``: a feed-forward the law already has and the filter from the
    law's output to the plant input (a cascade: ``KV`` and ``S_in``, ``plant`` = ``P_in``).

    ``u = u_fb + α·u_F`` is affine in α, so each sample bounds α from one side and the
    answer is the tightest bound (then ``1e-3`` inside it, off the boundary of the
    gate's ``≤ κ``). 0 when the feedback alone already exceeds κ.
    """
    if not (np.isfinite(gain) and np.isfinite(kappa) and kappa > 0):
        raise SynthesisError(f"need a finite gain and kappa > 0, got {gain!r}, {kappa!r}")
    u_fb, _e, u_ff, _ef = _responses(ct.ss(plant), ct.ss(controller), G_R, hbar, t, input_filter)
    if u_ff is None:
        raise SynthesisError("a rate feed-forward needs the reference dynamics G_R (an unshaped "
                             "step has no finite rate)")
    u_fb = u_fb + base * u_ff
    if np.max(np.abs(u_fb)) > kappa:
        return 0.0
    b = gain * u_ff
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(b > 0, (kappa - u_fb) / b, np.inf)
        down = np.where(b < 0, (-kappa - u_fb) / b, np.inf)
    share = min(1.0, float(np.min(up)), float(np.min(down)))
    return max(0.0, share * (1.0 - _SHARE_MARGIN)) if share < 1.0 else 1.0
