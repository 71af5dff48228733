"""The altitude controllers a verification run compares, and their batched forms.

Three kinds, all flying the plane's altitude through the same attitude loops and the
same TECS autothrottle (airspeed held separately, as in the seed paper):

* :class:`DefaultLoop` — the emulator's own loop: TECS flies pitch and throttle for the
  height demand (it shapes the demand itself);
* :class:`StateSpaceController` — a discrete SISO controller in the ``SSC_*`` slot's
  form (height error m → pitch demand rad, plus ``ff`` times the reference's climb
  rate — ``SSC_FF``, the 2-DOF feed-forward — and ``kv`` times the climb-rate error —
  ``SSC_KV``, the cascade's inner loop; output clamped, conditional integration,
  bumpless start), e.g. the mixed H2/H∞ design;
* :class:`PreviewController` — the preview LQR (``gcs.synth.preview``) on the identified
  pitch-demand → height model with the feed-forward of the next ``horizon`` reference
  samples. Its state is either measured (``state="measured"``: the model realised in
  height and climb rate, fed the measured height and the climb rate — the seed paper's
  full-state feedback) or estimated (``state="kalman"``: a steady-state Kalman filter of
  the model state plus a constant input bias on the measured height).

:func:`check_controller` refuses a controller that does not fit the airframe, the loop
or the run (dimensions, sample time, limits, the plant it was designed for) before
anything runs. The batched forms (:meth:`runtime`) act on arrays of shape ``(n,)``;
matrix products over the controller order are written as explicit sums in a fixed
order, so a run's result does not depend on how many runs share its batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ControllerMismatch
from .loops import BatchTecs, PlaneLoopParams, clip

__all__ = ["DefaultLoop", "StateSpaceController", "PreviewController", "check_controller",
           "MAX_ORDER"]

MAX_ORDER = 9          # the SSC_* slot's largest order (what the vehicle can fly)
_PERIOD_TOL = 1e-6


def _mv(M, x):
    """Rows of ``x`` (n, k) times Mᵀ (M is (m, k)) as sums in a fixed order → (n, m)."""
    out = np.zeros((x.shape[0], M.shape[0]))
    for j in range(M.shape[1]):
        out += x[:, j:j + 1] * M[:, j][None, :]
    return out


@dataclass(frozen=True)
class DefaultLoop:
    """TECS pitch and throttle (the emulator's default altitude loop)."""

    name: str = "default (TECS)"
    kind: str = "default"

    def runtime(self, n, loops: PlaneLoopParams, reference, dt, trim_pitch, trim_throttle):
        return _DefaultRuntime(n, loops)


@dataclass(frozen=True)
class StateSpaceController:
    """``x⁺ = A x + B e``, ``u = C x + D e + ff·v`` at ``dt``; e height error (m), v the
    reference's climb rate (m/s), u pitch demand (rad).

    ``ff`` (rad per m/s, ``SSC_FF``; 0: error feedback only) is the 2-DOF feed-forward;
    ``kv`` (rad per m/s, ``SSC_KV``; 0: none) the cascade's inner loop on the climb-rate
    error, ``u += kv·(v − ḣ)`` with ḣ the vehicle's estimated climb rate;
    ``plant_num``/``plant_den`` (continuous, pitch demand rad → height m) record the plant
    it was designed for; ``airframe``, ``loop``, ``airspeed`` what it was designed to fly.
    """

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    dt: float
    umin: float
    umax: float
    airframe: str = "plane"
    loop: str = "altitude"
    airspeed: float = 25.0
    plant_num: tuple = ()
    plant_den: tuple = ()
    ff: float = 0.0
    kv: float = 0.0
    kind: str = "statespace"
    info: dict = field(default_factory=dict, compare=False)

    @property
    def order(self) -> int:
        return int(np.asarray(self.A).shape[0]) if np.asarray(self.A).size else 0

    def runtime(self, n, loops, reference, dt, trim_pitch, trim_throttle):
        return _StateSpaceRuntime(self, n, loops, dt)


@dataclass(frozen=True)
class PreviewController:
    """Preview LQR on a discrete model (A, B, C) of pitch demand → height at ``dt``.

    ``K1`` (1, nx), ``K2`` (horizon,) the gains; ``state`` ``"measured"`` (nx = 2, the
    states are height and climb rate, ``L`` empty) or ``"kalman"`` (``L`` (nx + 1,) the
    gain of the model augmented with a constant input bias, current-estimate form);
    ``Np``, ``Q``, ``R`` as designed, ``horizon`` the preview samples kept.
    """

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    K1: np.ndarray
    K2: np.ndarray
    L: np.ndarray
    dt: float
    umin: float
    umax: float
    Np: int
    Q: float
    R: float
    horizon: int
    state: str = "kalman"
    airframe: str = "plane"
    loop: str = "altitude"
    airspeed: float = 25.0
    kind: str = "preview"
    info: dict = field(default_factory=dict, compare=False)

    def runtime(self, n, loops, reference, dt, trim_pitch, trim_throttle):
        return _PreviewRuntime(self, n, loops, reference, dt)


def _require(cond, name, reason):
    if not cond:
        raise ControllerMismatch(f"controller {name!r}: {reason}")


def check_controller(ctrl, airframe: str, control_dt: float, airspeed: float,
                     pitch_limits: tuple[float, float]) -> None:
    """Raise :class:`ControllerMismatch` unless ``ctrl`` can fly this airframe's altitude loop.

    Checks: airframe and loop names; the airspeed it was designed at (within 20 %);
    finite matrices of consistent shapes (order ≤ 9 for a state-space controller, as the
    ``SSC_*`` slot); a stable controller; the sample time a whole multiple of the
    control period (the preview's shift register must run at the control period
    itself); output limits inside the pitch limits; and, when the design plant is
    recorded, a stable closed loop with it.
    """
    if isinstance(ctrl, DefaultLoop):
        return
    name = getattr(ctrl, "name", type(ctrl).__name__)
    _require(ctrl.airframe == airframe, name,
             f"designed for airframe {ctrl.airframe!r}, the scenario flies {airframe!r}")
    _require(ctrl.loop == "altitude", name, f"flies the {ctrl.loop!r} loop, not the altitude loop")
    _require(math.isfinite(ctrl.airspeed) and abs(ctrl.airspeed - airspeed) <= 0.2 * airspeed, name,
             f"designed at {ctrl.airspeed:g} m/s, the scenario flies {airspeed:g} m/s")
    _require(math.isfinite(ctrl.dt) and ctrl.dt > 0, name, f"sample time {ctrl.dt!r} must be > 0")
    ratio = ctrl.dt / control_dt
    _require(round(ratio) >= 1 and abs(ratio - round(ratio)) <= _PERIOD_TOL * max(1.0, ratio), name,
             f"sample time {ctrl.dt:g} s is not a multiple of the {control_dt:g} s control period")
    _require(ctrl.umin < ctrl.umax, name, f"umin {ctrl.umin:g} must be below umax {ctrl.umax:g}")
    lo, hi = pitch_limits
    _require(ctrl.umin >= lo - 1e-9 and ctrl.umax <= hi + 1e-9, name,
             f"output limits {ctrl.umin:.4g}..{ctrl.umax:.4g} rad exceed the pitch limits "
             f"{lo:.4g}..{hi:.4g} rad")
    if isinstance(ctrl, StateSpaceController):
        A, B, C = (np.atleast_1d(np.asarray(m, float)) for m in (ctrl.A, ctrl.B, ctrl.C))
        n = ctrl.order
        _require(n <= MAX_ORDER, name, f"order {n} above the slot's {MAX_ORDER}")
        _require(A.size == 0 or A.shape == (n, n), name, f"A must be square, got shape {A.shape}")
        _require(B.reshape(-1).size == n, name, f"B has {B.size} entries for order {n}")
        _require(C.reshape(-1).size == n, name, f"C has {C.size} entries for order {n}")
        _require(all(np.all(np.isfinite(m)) for m in (A, B, C)) and math.isfinite(ctrl.D), name,
                 "matrices must be finite")
        _require(math.isfinite(ctrl.ff), name, f"feed-forward gain {ctrl.ff!r} must be finite")
        _require(math.isfinite(ctrl.kv) and ctrl.kv >= 0.0, name,
                 f"climb-rate gain {ctrl.kv!r} must be finite and >= 0")
        if n:
            radius = float(np.max(np.abs(np.linalg.eigvals(A.reshape(n, n)))))
            _require(radius < 1.0, name, f"unstable controller (max |eig(A)| = {radius:.4g})")
        if ctrl.plant_den:
            radius = _closed_loop_radius(ctrl)
            _require(radius < 1.0, name, "does not stabilise the plant it was designed for "
                                         f"(max |closed-loop pole| = {radius:.4g}); wrong plant or sign")
    else:
        A, B, C = (np.atleast_2d(np.asarray(m, float)) for m in (ctrl.A, ctrl.B, ctrl.C))
        nx = A.shape[0]
        _require(A.shape == (nx, nx), name, f"model A must be square, got shape {A.shape}")
        _require(B.shape == (nx, 1), name, f"model B must be ({nx}, 1), got {B.shape}")
        _require(C.shape == (1, nx), name, f"model C must be (1, {nx}), got {C.shape}")
        K1 = np.atleast_2d(np.asarray(ctrl.K1, float))
        _require(K1.shape == (1, nx), name, f"K1 must be (1, {nx}) for a {nx}-state model, got {K1.shape}")
        K2 = np.asarray(ctrl.K2, float).ravel()
        _require(K2.size == ctrl.horizon and 1 <= ctrl.horizon <= ctrl.Np, name,
                 f"K2 has {K2.size} gains for a horizon of {ctrl.horizon} (Np {ctrl.Np})")
        L = np.asarray(ctrl.L, float).ravel()
        if ctrl.state == "measured":
            _require(nx == 2, name, f"a measured-state preview needs the 2-state (height, climb rate) "
                                    f"model, got {nx} states")
        else:
            _require(ctrl.state == "kalman", name, f"state must be 'measured' or 'kalman', got {ctrl.state!r}")
            _require(L.size == nx + 1, name, f"observer gain has {L.size} entries, needs {nx + 1}")
        _require(abs(ctrl.dt - control_dt) <= _PERIOD_TOL * control_dt, name,
                 f"preview sample time {ctrl.dt:g} s must equal the {control_dt:g} s control period")
        _require(all(np.all(np.isfinite(m)) for m in (A, B, C, K1, K2, L)), name, "gains must be finite")
        radius = float(np.max(np.abs(np.linalg.eigvals(A - B @ K1))))
        _require(radius < 1.0, name, f"state feedback does not stabilise its model (max |eig| {radius:.4g})")


def _closed_loop_radius(ctrl) -> float:
    import control as ct

    plant = ct.tf(list(ctrl.plant_num), list(ctrl.plant_den))
    if ctrl.kv:
        from gcs.synth.cascade import discrete_loops

        P = discrete_loops(plant, ctrl.kv, ctrl.dt)[0]     # the climb-rate loop closed at each sample
    else:
        P = ct.sample_system(ct.ss(plant), ctrl.dt, method="zoh")
    n = ctrl.order
    K = ct.ss(np.asarray(ctrl.A, float).reshape(n, n), np.asarray(ctrl.B, float).reshape(n, 1),
              np.asarray(ctrl.C, float).reshape(1, n), [[ctrl.D]], ctrl.dt) if n else \
        ct.ss([], [], [], [[ctrl.D]], ctrl.dt)
    cl = ct.feedback(ct.series(K, P), 1)
    poles = ct.poles(cl)
    return float(np.max(np.abs(poles))) if poles.size else 0.0


# --------------------------------------------------------------------------- runtimes
class _DefaultRuntime:
    def __init__(self, n, loops):
        self.tecs = BatchTecs(loops.tecs, n)
        self.airspeed = loops.airspeed_cruise
        self.limits = (math.radians(loops.tecs.pitch_min), math.radians(loops.tecs.pitch_max))

    def start(self, sig, h_meas, trim_pitch, trim_throttle, error0, rate0):
        # from the true height: the estimate an engaged loop starts from is not one noisy sample
        self.tecs.initialise(sig, trim_throttle)

    def step(self, k, sig, h_meas, accel_x, demand, shaped, coord, dt, rate):
        return self.tecs.step(dict(sig, h=h_meas), accel_x, demand, self.airspeed, dt)


class _Autothrottle:
    """TECS's airspeed-hold throttle for the laws that fly pitch themselves."""

    def __init__(self, n, loops):
        self.tecs = BatchTecs(loops.tecs, n)
        self.airspeed = loops.airspeed_cruise
        t = loops.tecs
        self.lo, self.hi = math.radians(t.pitch_min), math.radians(t.pitch_max)

    def start(self, sig, trim_throttle):
        self.tecs.initialise(sig, trim_throttle)

    def throttle(self, sig, accel_x, dt):
        return self.tecs.step(sig, accel_x, 0.0, self.airspeed, dt, follow_height=True)[1]


class _StateSpaceRuntime:
    def __init__(self, ctrl: StateSpaceController, n, loops, dt):
        self.n_ord = n_ord = ctrl.order
        self.A = np.asarray(ctrl.A, float).reshape(n_ord, n_ord)
        self.B = np.asarray(ctrl.B, float).reshape(n_ord)
        self.C = np.asarray(ctrl.C, float).reshape(n_ord)
        self.D = float(ctrl.D)
        self.ff = float(ctrl.ff)
        self.kv = float(ctrl.kv)
        self.every = max(1, int(round(ctrl.dt / dt)))
        self.throttle_loop = _Autothrottle(n, loops)
        self.lo = max(self.throttle_loop.lo, ctrl.umin)
        self.hi = min(self.throttle_loop.hi, ctrl.umax)
        self.limits = (self.lo, self.hi)
        self.x = np.zeros((n, n_ord))
        self.output = np.zeros(n)
        # bumpless start (StateSpaceLoop.initialise): of the states giving C x + D e + ff v = u,
        # the closest to equilibrium; linear in (e, u − ff v), so two solves serve every vehicle
        if n_ord:
            M = np.eye(n_ord) - self.A
            kkt = np.zeros((n_ord + 1, n_ord + 1))
            kkt[:n_ord, :n_ord] = M.T @ M
            kkt[:n_ord, n_ord] = self.C
            kkt[n_ord, :n_ord] = self.C
            sol_e = np.linalg.lstsq(kkt, np.concatenate([M.T @ self.B, [-self.D]]), rcond=None)[0]
            sol_u = np.linalg.lstsq(kkt, np.concatenate([np.zeros(n_ord), [1.0]]), rcond=None)[0]
            self._init_e, self._init_u = sol_e[:n_ord], sol_u[:n_ord]

    def start(self, sig, h_meas, trim_pitch, trim_throttle, error0, rate0):
        self.throttle_loop.start(sig, trim_throttle)
        if self.n_ord:
            target = trim_pitch - self.ff * rate0 - self.kv * (rate0 - sig["climb"])
            self.x = (error0[:, None] * self._init_e[None, :] + target[:, None] * self._init_u[None, :])
        self.output = clip(trim_pitch, self.lo, self.hi)

    def pitch(self, k, e, rate=0.0, climb=0.0):
        if k % self.every:
            return self.output                       # held between controller samples
        lo, hi = self.lo, self.hi
        C, D = self.C, self.D
        # the 2-DOF term (SSC_FF · climb-rate reference) and the cascade's inner climb-rate
        # loop (SSC_KV · (reference − estimated climb rate)): static, outside the state update
        feed = self.ff * rate + self.kv * (rate - climb)
        u_raw = D * e + feed
        for j in range(self.n_ord):
            u_raw = u_raw + C[j] * self.x[:, j]
        u = clip(u_raw, lo, hi)
        if self.n_ord:
            nxt = _mv(self.A, self.x) + e[:, None] * self.B[None, :]
            sat = u != u_raw
            if np.any(sat):
                ahead = D * e + feed
                for j in range(self.n_ord):
                    ahead = ahead + C[j] * nxt[:, j]
                # conditional integration: skip an update that drives the output deeper in
                skip = sat & (((u_raw > hi) & (ahead > u_raw)) | ((u_raw < lo) & (ahead < u_raw)))
                nxt = np.where(skip[:, None], self.x, nxt)
            self.x = nxt
        self.output = u
        return u

    def step(self, k, sig, h_meas, accel_x, demand, shaped, coord, dt, rate):
        pitch = self.pitch(k, shaped - h_meas, rate, sig["climb"])
        return pitch, self.throttle_loop.throttle(sig, accel_x, dt)


class _PreviewRuntime:
    def __init__(self, ctrl: PreviewController, n, loops, reference, dt):
        A = np.atleast_2d(np.asarray(ctrl.A, float))
        B = np.asarray(ctrl.B, float).reshape(-1)
        C = np.asarray(ctrl.C, float).reshape(-1)
        nx = A.shape[0]
        # augmented with the input bias d: x⁺ = A x + B (u + d), d⁺ = d
        self.Aa = np.zeros((nx + 1, nx + 1))
        self.Aa[:nx, :nx] = A
        self.Aa[:nx, nx] = B
        self.Aa[nx, nx] = 1.0
        self.Ba = np.concatenate([B, [0.0]])
        self.Ca = np.concatenate([C, [0.0]])
        self.L = np.asarray(ctrl.L, float).reshape(-1)
        self.measured = ctrl.state == "measured"
        self.K1 = np.asarray(ctrl.K1, float).reshape(-1)
        self.K = np.concatenate([np.asarray(ctrl.K1, float).reshape(-1), [1.0]])   # u = −K1 x − d − ff
        self.nx = nx
        self.z = np.zeros((n, nx + 1))
        self.throttle_loop = _Autothrottle(n, loops)
        self.lo = max(self.throttle_loop.lo, ctrl.umin)
        self.hi = min(self.throttle_loop.hi, ctrl.umax)
        self.limits = (self.lo, self.hi)
        self.reference = reference
        K2 = np.asarray(ctrl.K2, float).ravel()
        if reference.coordinate == "time":
            stride = ctrl.dt / reference.step
        else:                                  # a route: the window at the nominal ground speed
            stride = ctrl.airspeed * ctrl.dt / reference.step
        self._k2sum = float(np.sum(K2))
        self._ff = reference.preview_sum(K2, stride)

    def start(self, sig, h_meas, trim_pitch, trim_throttle, error0, rate0):
        self.throttle_loop.start(sig, trim_throttle)
        self.h0 = h_meas.copy()              # linearisation point: the height at engagement
        self.trim = np.asarray(trim_pitch, float).copy()
        self.z[:] = 0.0

    def pitch(self, k, h_meas, coord, climb):
        ff = self.reference.preview(self._ff, coord) - self.h0 * self._k2sum
        if self.measured:        # full-state feedback: x = (height, climb rate) as measured
            du = -ff - self.K1[0] * (h_meas - self.h0) - self.K1[1] * climb
            return clip(self.trim + du, self.lo, self.hi)
        # correct with the measurement, then act (current-estimate Kalman filter)
        y = h_meas - self.h0
        innov = y.copy()
        for j in range(self.nx + 1):
            innov -= self.Ca[j] * self.z[:, j]
        self.z = self.z + innov[:, None] * self.L[None, :]
        du = -ff
        for j in range(self.nx + 1):
            du = du - self.K[j] * self.z[:, j]
        pitch = clip(self.trim + du, self.lo, self.hi)
        applied = pitch - self.trim
        self.z = _mv(self.Aa, self.z) + applied[:, None] * self.Ba[None, :]
        return pitch

    def step(self, k, sig, h_meas, accel_x, demand, shaped, coord, dt, rate):
        return self.pitch(k, h_meas, coord, sig["climb"]), self.throttle_loop.throttle(sig, accel_x, dt)
