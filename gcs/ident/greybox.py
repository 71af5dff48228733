"""Structured (grey-box) state-space models fitted in the frequency and time domains.

A `GreyBoxModel` names its states, inputs, outputs and physical parameters and builds
``(A, B, C, D)`` from parameter values; an optional known actuator (second order, the same
on every input, e.g. from a servo bench test) and an optional pure time delay multiply
every input. `helicopter_attitude_model` is the coupled roll/pitch attitude model with
tip-path-plane flapping of the reference helicopter::

    ṗ   = Lbs b_s + Las a_s (+ Lv v + Lu u)
    q̇   = Mas a_s + Mbs b_s (+ Mu u + Mv v)
    ȧ_s = −q − a_s/τ + Abs b_s + Alat δlat + Alon δlon
    ḃ_s = −p − b_s/τ + Bas a_s + Blat δlat + Blon δlon
    (u̇ = Xu u − g θ − g a_s,  v̇ = Yv v + g φ + g b_s,  φ̇ = p,  θ̇ = q)

Frequency-domain fit (`fit_frequency`): minimise the sum over responses of the CIFER cost
J_k (:mod:`gcs.ident.cifer`) with ``scipy.optimize.least_squares``; report J per response
and their mean J_avg.

Time-domain fit (`fit_time`): output error — simulate the discretised model (ZOH) from
the measured inputs and minimise the output residuals, each output divided by its RMS.

Accuracy figures. With r the stacked residual vector (m entries, p free parameters),
Jac = ∂r/∂θ at the optimum and the Gauss–Newton Hessian of the cost ``H = 2 JacᵀJac``,
the residual variance is estimated from the fit itself, ``σ̂² = rᵀr / (m − p)``, so the
Fisher information is ``F = H / (2 σ̂²) = JacᵀJac / σ̂²`` and::

    CR_i = √((F⁻¹)_ii) = √((2 J/(m − p)) (H⁻¹)_ii)      (Cramér–Rao bound, 1σ)
    I_i  = 1 / √(F_ii)                                   (insensitivity, 1σ)

both reported in percent of |θ_i|. CIFER's guides: CR ≤ 20 %, I ≤ 10 %. Neighbouring
frequency points are correlated and time-domain residuals are coloured, so these are
lower bounds on the true scatter; CIFER practice doubles them, and so a parameter error
"covered" by its bound means ``|error| ≤ 2 CR``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.linalg
from numba import njit
from scipy.optimize import least_squares

from gcs.ident.cifer import cifer_cost, cifer_residuals, select_fit_points
from gcs.ident.errors import FitError, LowCoherenceError, RecordTooShortError
from gcs.ident.tffit import fit_transfer_function

__all__ = [
    "Parameter",
    "GreyBoxModel",
    "GreyBoxFit",
    "helicopter_attitude_model",
    "helicopter_start_values",
    "model_frequency_response",
    "model_state_space",
    "simulate",
    "fit_frequency",
    "fit_time",
    "GRAVITY",
]

GRAVITY = 9.80665


@dataclass(frozen=True)
class Parameter:
    """One model parameter.

    Attributes
    ----------
    name : str
    value : float
        Start value for a fit (or the fixed value).
    lower, upper : float
        Bounds kept by the optimiser.
    free : bool
        False keeps it at ``value``.
    unit : str
    """

    name: str
    value: float
    lower: float = -np.inf
    upper: float = np.inf
    free: bool = True
    unit: str = ""


@dataclass(frozen=True)
class GreyBoxModel:
    """A structured linear model: matrices from named parameters.

    Attributes
    ----------
    name : str
    state_names, input_names, output_names : tuple of str
    input_units, output_units : tuple of str
    parameters : tuple of Parameter
        A parameter named ``"delay"`` (s) delays every input.
    matrices : callable
        ``matrices(values: dict) -> (A, B, C, D)`` of the rigid part (no actuator).
    actuator : tuple of float or None
        ``(ωn, ζ)`` of a known second-order actuator on every input.
    """

    name: str
    state_names: tuple
    input_names: tuple
    output_names: tuple
    input_units: tuple
    output_units: tuple
    parameters: tuple
    matrices: Callable
    actuator: tuple | None = None

    @property
    def free_names(self) -> tuple:
        """Names of the free parameters, in order."""
        return tuple(p.name for p in self.parameters if p.free)

    def values(self, free_values=None) -> dict:
        """All parameter values, the free ones replaced by ``free_values`` if given."""
        vals = {p.name: float(p.value) for p in self.parameters}
        if free_values is not None:
            vals.update(zip(self.free_names, (float(v) for v in free_values)))
        return vals

    def with_values(self, values: dict) -> "GreyBoxModel":
        """The same model started (or fixed) at ``values``."""
        params = tuple(dataclasses.replace(p, value=float(values.get(p.name, p.value)))
                       for p in self.parameters)
        return dataclasses.replace(self, parameters=params)

    def with_fixed(self, **fixed) -> "GreyBoxModel":
        """The same model with the named parameters fixed at the given values."""
        known = {p.name for p in self.parameters}
        for k in fixed:
            if k not in known:
                raise ValueError(f"model {self.name!r} has no parameter {k!r}")
        params = tuple(dataclasses.replace(p, value=float(fixed[p.name]), free=False) if p.name in fixed else p
                       for p in self.parameters)
        return dataclasses.replace(self, parameters=params)


@dataclass(frozen=True)
class GreyBoxFit:
    """Result of a grey-box fit.

    Attributes
    ----------
    model : GreyBoxModel
        The model with the fitted values as its parameter values.
    values : dict
        Every parameter (fitted and fixed).
    cramer_rao : dict
        1σ Cramér–Rao bound of each free parameter (its unit).
    cramer_rao_percent, insensitivity_percent : dict
        The same and the insensitivity, in % of |value|.
    cost : dict
        Frequency domain: J per response (``"p/lat"``) and ``"J_avg"``. Time domain:
        ``"rms"`` per output and ``"cost"``.
    method : str
        ``"frequency"`` or ``"time"``.
    n_residuals : int
    skipped : tuple of str
        Responses left out for low coherence (with the reason).
    correlation : ndarray
        Parameter correlation matrix from F⁻¹ (free parameters, in order).
    """

    model: GreyBoxModel
    values: dict
    cramer_rao: dict
    cramer_rao_percent: dict
    insensitivity_percent: dict
    cost: dict
    method: str
    n_residuals: int
    skipped: tuple = ()
    correlation: np.ndarray | None = None

    @property
    def j_avg(self) -> float:
        """Average CIFER cost (frequency fits) or NaN."""
        return float(self.cost.get("J_avg", np.nan))


def helicopter_attitude_model(*, velocity_states: bool = False, delay: bool = True,
                              actuator: tuple | None = None, initial: dict | None = None,
                              fixed: dict | None = None) -> GreyBoxModel:
    """The coupled roll/pitch attitude model with rotor flapping.

    Parameters
    ----------
    velocity_states : bool
        Add ``u v φ θ`` with the speed-stability derivatives (Lv, Mu, Xu, Yv).
    delay : bool
        Fit an equivalent input delay (s).
    actuator : (ωn, ζ) or None
        Known servo dynamics on both inputs.
    initial : dict, optional
        Start values (defaults are generic small-helicopter magnitudes, not a truth).
    fixed : dict, optional
        Parameters held at the given values (e.g. ``{"Las": 0, "Mbs": 0}``, the default).

    Returns
    -------
    GreyBoxModel
        Inputs ``lat, lon`` (stick units), outputs ``p, q`` (rad/s).
    """
    start = {"Lbs": 150.0, "Mas": 100.0, "tau": 0.2, "Abs": 0.0, "Bas": 0.0, "Alat": 0.0, "Alon": 1.0,
             "Blat": 1.0, "Blon": 0.0, "Las": 0.0, "Mbs": 0.0, "delay": 0.01,
             "Lv": 0.0, "Mu": 0.0, "Xu": -0.05, "Yv": -0.05}
    start.update(initial or {})
    fixed = {"Las": 0.0, "Mbs": 0.0} if fixed is None else dict(fixed)
    bounds = {"tau": (0.005, 5.0), "Lbs": (0.0, 5000.0), "Mas": (0.0, 5000.0), "delay": (0.0, 0.5),
              "Xu": (-5.0, 0.0), "Yv": (-5.0, 0.0)}
    units = {"Lbs": "1/s^2", "Mas": "1/s^2", "Las": "1/s^2", "Mbs": "1/s^2", "tau": "s", "Abs": "1/s",
             "Bas": "1/s", "Alat": "1/s", "Alon": "1/s", "Blat": "1/s", "Blon": "1/s", "delay": "s",
             "Lv": "rad/(m s)", "Mu": "rad/(m s)", "Xu": "1/s", "Yv": "1/s"}
    names = ["Lbs", "Mas", "tau", "Abs", "Bas", "Alat", "Alon", "Blat", "Blon", "Las", "Mbs"]
    if velocity_states:
        names += ["Lv", "Mu", "Xu", "Yv"]
    if delay:
        names.append("delay")
    params = tuple(Parameter(n, start[n], *bounds.get(n, (-np.inf, np.inf)), free=n not in fixed, unit=units[n])
                   if n not in fixed else Parameter(n, fixed[n], free=False, unit=units[n]) for n in names)
    g = GRAVITY

    def matrices(v):
        it = 1.0 / v["tau"]
        if not velocity_states:
            a = np.array([[0.0, 0.0, v["Las"], v["Lbs"]],
                          [0.0, 0.0, v["Mas"], v["Mbs"]],
                          [0.0, -1.0, -it, v["Abs"]],
                          [-1.0, 0.0, v["Bas"], -it]])
            b = np.array([[0.0, 0.0], [0.0, 0.0], [v["Alat"], v["Alon"]], [v["Blat"], v["Blon"]]])
            c = np.eye(2, 4)
        else:
            # states u v p q φ θ a_s b_s
            a = np.zeros((8, 8))
            a[0, 0], a[0, 5], a[0, 6] = v["Xu"], -g, -g
            a[1, 1], a[1, 4], a[1, 7] = v["Yv"], g, g
            a[2, 1], a[2, 6], a[2, 7] = v["Lv"], v["Las"], v["Lbs"]
            a[3, 0], a[3, 6], a[3, 7] = v["Mu"], v["Mas"], v["Mbs"]
            a[4, 2] = 1.0
            a[5, 3] = 1.0
            a[6, 3], a[6, 6], a[6, 7] = -1.0, -it, v["Abs"]
            a[7, 2], a[7, 6], a[7, 7] = -1.0, v["Bas"], -it
            b = np.zeros((8, 2))
            b[6] = v["Alat"], v["Alon"]
            b[7] = v["Blat"], v["Blon"]
            c = np.zeros((2, 8))
            c[0, 2] = c[1, 3] = 1.0
        return a, b, c, np.zeros((2, 2))

    states = ("u", "v", "p", "q", "roll", "pitch", "a_s", "b_s") if velocity_states else ("p", "q", "a_s", "b_s")
    return GreyBoxModel(name="helicopter-attitude-flapping" + ("-uv" if velocity_states else ""),
                        state_names=states, input_names=("lat", "lon"), output_names=("p", "q"),
                        input_units=("stick", "stick"), output_units=("rad/s", "rad/s"),
                        parameters=params, matrices=matrices, actuator=None if actuator is None else tuple(actuator))


def helicopter_start_values(responses: dict, *, actuator: tuple | None = None, band=None,
                            n_points: int = 20) -> dict:
    """Start values for `helicopter_attitude_model` from the two on-axis responses.

    With the couplings left out each axis is ``p/δlat = Lbs Blat / (s² + s/τ + Lbs)``
    (and ``q/δlon`` with Mas, Alon), so a second-order transfer-function fit with the
    known actuator and a delay gives Lbs = ω², τ = 1/(2ζω), Blat = K/Lbs directly;
    couplings start at zero. Starting there avoids the sign-flipped local minima a
    generic start falls into.

    Parameters
    ----------
    responses : dict
        Needs ``("lat", "p")`` and ``("lon", "q")``.
    actuator : (ωn, ζ), optional
    band : tuple of float, optional
    n_points : int

    Returns
    -------
    dict
        Start values by parameter name.
    """
    model = GreyBoxModel("start", (), ("u",), ("y",), ("",), ("",), (), lambda v: None, actuator)

    def factor(w):
        return _actuator_response(model, w)

    out, taus, delays = {}, [], []
    for (inp, outp), (stiff, gain) in ((("lat", "p"), ("Lbs", "Blat")), (("lon", "q"), ("Mas", "Alon"))):
        if (inp, outp) not in responses:
            raise ValueError(f"helicopter start values need the {outp}/{inp} response")
        fit = fit_transfer_function(responses[(inp, outp)], 0, 2, delay=True, band=band, n_points=n_points,
                                    known_factor=factor)
        w2 = max(float(fit.den[2]), 1.0)
        out[stiff] = w2
        out[gain] = float(fit.num[-1]) / w2
        taus.append(1.0 / max(float(fit.den[1]), 1e-3))
        delays.append(fit.delay)
    out.update(tau=float(np.clip(np.mean(taus), 0.01, 4.0)), delay=float(np.mean(delays)),
               Abs=0.0, Bas=0.0, Alat=0.0, Blon=0.0)
    return out


def _actuator_response(model, omega):
    if model.actuator is None:
        return np.ones_like(omega, dtype=complex)
    wn, zeta = model.actuator
    s = 1j * omega
    return wn ** 2 / (s ** 2 + 2 * zeta * wn * s + wn ** 2)


def model_frequency_response(model: GreyBoxModel, values: dict, omega) -> np.ndarray:
    """Model response at ``omega`` (rad/s), shape ``(n_w, n_out, n_in)``, actuator and delay included."""
    omega = np.asarray(omega, dtype=float)
    a, b, c, d = model.matrices(values)
    n = a.shape[0]
    s = 1j * omega
    # (sI − A)⁻¹ B for every frequency at once.
    x = np.linalg.solve(s[:, None, None] * np.eye(n)[None] - a[None], np.broadcast_to(b, (omega.size,) + b.shape))
    h = c[None] @ x + d[None]
    h = h * _actuator_response(model, omega)[:, None, None]
    tau = values.get("delay", 0.0)
    return h * np.exp(-s * tau)[:, None, None]


def model_state_space(model: GreyBoxModel, values: dict):
    """``(A, B, C, D)`` with the actuator states appended (the delay is not included).

    Returns
    -------
    a, b, c, d : ndarray
    state_names : tuple of str
    """
    a, b, c, d = model.matrices(values)
    if model.actuator is None:
        return a, b, c, d, tuple(model.state_names)
    wn, zeta = model.actuator
    n, m = b.shape
    # Per input: δ̈ = ωn²(u − δ) − 2ζωn δ̇, the plant sees δ.
    na = n + 2 * m
    aa = np.zeros((na, na))
    ba = np.zeros((na, m))
    aa[:n, :n] = a
    names = list(model.state_names)
    for k in range(m):
        i = n + 2 * k
        aa[:n, i] = b[:, k]
        aa[i, i + 1] = 1.0
        aa[i + 1, i] = -wn ** 2
        aa[i + 1, i + 1] = -2 * zeta * wn
        ba[i + 1, k] = wn ** 2
        names += [f"act_{model.input_names[k]}", f"act_{model.input_names[k]}_rate"]
    ca = np.zeros((c.shape[0], na))
    ca[:, :n] = c
    return aa, ba, ca, np.zeros_like(d), tuple(names)


@njit(cache=True)
def _dsim(ad, bd, cd, dd, u):
    n_t = u.shape[0]
    x = np.zeros(ad.shape[0])
    y = np.empty((n_t, cd.shape[0]))
    for k in range(n_t):
        y[k] = cd @ x + dd @ u[k]
        x = ad @ x + bd @ u[k]
    return y


def simulate(model: GreyBoxModel, values: dict, u, dt: float) -> np.ndarray:
    """Output of the model from zero state driven by ``u`` (n × n_in) sampled at ``dt``.

    The continuous model is sampled with a zero-order hold; the delay shifts the inputs
    (linear interpolation, the first sample held before the record).
    """
    u = np.ascontiguousarray(np.asarray(u, dtype=float).reshape(len(u), -1))
    a, b, c, d, _ = model_state_space(model, values)
    tau = float(values.get("delay", 0.0))
    if tau > 0:
        t = np.arange(u.shape[0]) * dt
        u = np.ascontiguousarray(np.column_stack([np.interp(t - tau, t, u[:, k]) for k in range(u.shape[1])]))
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = a, b
    e = scipy.linalg.expm(big * dt)
    return _dsim(np.ascontiguousarray(e[:n, :n]), np.ascontiguousarray(e[:n, n:]), np.ascontiguousarray(c),
                 np.ascontiguousarray(d), u)


def _bounds(model):
    lo = np.array([p.lower for p in model.parameters if p.free])
    hi = np.array([p.upper for p in model.parameters if p.free])
    return lo, hi


def _start(model):
    lo, hi = _bounds(model)
    x0 = np.array([p.value for p in model.parameters if p.free], dtype=float)
    # least_squares needs a strictly feasible start.
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    return np.clip(x0, lo + 1e-6 * span, hi - 1e-6 * span)


def _accuracy(model, x, jac, resid, n_free):
    m = resid.size
    dof = max(m - n_free, 1)
    sigma2 = float(resid @ resid) / dof
    jtj = jac.T @ jac
    fisher = jtj / max(sigma2, 1e-300)
    cov = np.linalg.pinv(fisher)
    cr = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    ins = 1.0 / np.sqrt(np.clip(np.diag(fisher), 1e-300, None))
    names = model.free_names
    scale = np.maximum(np.abs(x), 1e-12)
    dn = np.sqrt(np.outer(np.diag(cov), np.diag(cov)))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = np.where(dn > 0, cov / dn, 0.0)
    return (dict(zip(names, cr.tolist())), dict(zip(names, (100 * cr / scale).tolist())),
            dict(zip(names, (100 * ins / scale).tolist())), corr)


def _pair_index(model, pair):
    inp, out = pair
    if inp not in model.input_names or out not in model.output_names:
        raise ValueError(f"response {out}/{inp} is not a channel of model {model.name!r} "
                         f"(inputs {model.input_names}, outputs {model.output_names})")
    return model.output_names.index(out), model.input_names.index(inp)


def fit_frequency(model: GreyBoxModel, responses: dict, *, n_points: int = 20, band=None,
                  min_coherence: float = 0.6, max_nfev: int = 400, prefit: bool = True) -> GreyBoxFit:
    """Fit the free parameters to frequency responses by the CIFER cost.

    Parameters
    ----------
    model : GreyBoxModel
        Its parameter values are the start.
    responses : dict
        ``{(input_name, output_name): FrequencyResponse}`` in the model's channel names
        (on-axis and off-axis; responses with too little coherence are skipped and listed).
    n_points : int
        n_ω per response.
    band : tuple of float, optional
        Fit band (rad/s) for every response; default each response's coherent range.
    min_coherence : float
    max_nfev : int
    prefit : bool
        Minimise the coherence-weighted relative complex error first, then the CIFER
        cost from there (the dB term is singular where a response starts at zero).

    Returns
    -------
    GreyBoxFit

    Raises
    ------
    LowCoherenceError
        if no response has enough coherent points.
    FitError
        if the optimiser fails.
    """
    selected, skipped = [], []
    for pair, fr in responses.items():
        idx = _pair_index(model, pair)
        try:
            pts = select_fit_points(fr, n_points, band, min_coherence)
        except LowCoherenceError as exc:
            skipped.append(str(exc))
            continue
        selected.append((idx, pts))
    if not selected:
        raise LowCoherenceError("no response has enough coherent points for a grey-box fit: " + "; ".join(skipped))
    omegas = np.unique(np.concatenate([p.omega for _, p in selected]))

    def residuals(x):
        vals = model.values(x)
        h = model_frequency_response(model, vals, omegas)
        parts = []
        for (io, ii), pts in selected:
            k = np.searchsorted(omegas, pts.omega)
            parts.append(cifer_residuals(h[k, io, ii], pts))
        return np.concatenate(parts)

    def relative_residuals(x):
        # Complex error relative to the data: finite where the model response is zero
        # (couplings started at zero), unlike the dB error of the CIFER cost.
        h = model_frequency_response(model, model.values(x), omegas)
        parts = []
        for (io, ii), pts in selected:
            k = np.searchsorted(omegas, pts.omega)
            e = (h[k, io, ii] - pts.response) / np.abs(pts.response) * np.sqrt(pts.weight / pts.n)
            parts += [e.real, e.imag]
        return np.concatenate(parts)

    lo, hi = _bounds(model)
    try:
        x0 = _start(model)
        if prefit:
            x0 = least_squares(relative_residuals, x0, bounds=(lo, hi), x_scale="jac", max_nfev=max_nfev).x
        sol = least_squares(residuals, x0, bounds=(lo, hi), x_scale="jac", max_nfev=max_nfev, method="trf")
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise FitError(f"grey-box frequency fit of {model.name!r} failed: {exc}") from None
    if not np.all(np.isfinite(sol.x)):
        raise FitError(f"grey-box frequency fit of {model.name!r} diverged")
    vals = model.values(sol.x)
    h = model_frequency_response(model, vals, omegas)
    cost = {}
    for (io, ii), pts in selected:
        k = np.searchsorted(omegas, pts.omega)
        cost[pts.name] = cifer_cost(h[k, io, ii], pts)
    cost["J_avg"] = float(np.mean([v for k, v in cost.items()]))
    cr, crp, insp, corr = _accuracy(model, sol.x, sol.jac, sol.fun, len(sol.x))
    return GreyBoxFit(model=model.with_values(vals), values=vals, cramer_rao=cr, cramer_rao_percent=crp,
                      insensitivity_percent=insp, cost=cost, method="frequency", n_residuals=int(sol.fun.size),
                      skipped=tuple(skipped), correlation=corr)


def fit_time(model: GreyBoxModel, u, y, dt: float, *, max_nfev: int = 200) -> GreyBoxFit:
    """Output-error fit of the free parameters to time histories.

    Parameters
    ----------
    model : GreyBoxModel
        Start values (use a frequency-domain fit's ``model``).
    u : array (n, n_in) or list of them
        Inputs (trim removed), one array per record.
    y : array (n, n_out) or list of them
        Measured outputs (trim removed).
    dt : float
    max_nfev : int

    Returns
    -------
    GreyBoxFit
        ``cost`` holds the RMS residual per output and the weighted cost.

    Raises
    ------
    RecordTooShortError
        for records shorter than 20 samples.
    FitError
        if the optimiser fails.
    """
    us = [np.asarray(r, dtype=float).reshape(len(r), -1) for r in (u if isinstance(u, (list, tuple)) else [u])]
    ys = [np.asarray(r, dtype=float).reshape(len(r), -1) for r in (y if isinstance(y, (list, tuple)) else [y])]
    if any(r.shape[0] < 20 for r in us):
        raise RecordTooShortError("time-domain fit needs records of at least 20 samples")
    scale = np.sqrt(np.mean(np.concatenate(ys) ** 2, axis=0))
    scale = np.where(scale > 0, scale, 1.0)
    n_total = sum(r.shape[0] for r in ys)

    def residuals(x):
        vals = model.values(x)
        parts = [((simulate(model, vals, ur, dt) - yr) / scale).ravel() for ur, yr in zip(us, ys)]
        return np.concatenate(parts) / np.sqrt(n_total)

    lo, hi = _bounds(model)
    try:
        sol = least_squares(residuals, _start(model), bounds=(lo, hi), x_scale="jac", max_nfev=max_nfev)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise FitError(f"grey-box time-domain fit of {model.name!r} failed: {exc}") from None
    vals = model.values(sol.x)
    cr, crp, insp, corr = _accuracy(model, sol.x, sol.jac, sol.fun, len(sol.x))
    err = np.concatenate([simulate(model, vals, ur, dt) - yr for ur, yr in zip(us, ys)])
    cost = {f"rms_{n}": float(v) for n, v in zip(model.output_names, np.sqrt(np.mean(err ** 2, axis=0)))}
    cost["cost"] = float(sol.fun @ sol.fun)
    return GreyBoxFit(model=model.with_values(vals), values=vals, cramer_rao=cr, cramer_rao_percent=crp,
                      insensitivity_percent=insp, cost=cost, method="time", n_residuals=int(sol.fun.size),
                      correlation=corr)

