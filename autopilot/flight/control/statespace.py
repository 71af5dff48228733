"""A discrete state-space controller slot, defined by parameters and committed atomically.

A ground station writes a SISO controller ``x[k+1] = A x[k] + B e[k]``,
``u[k] = C x[k] + D e[k]`` (order n ≤ 9, the names ``gcs.synth.export`` writes)
into *staged* parameters, then sets ``<P>COMMIT`` to the set's checksum. Only then
is the set checked and, if every check passes, copied into the controller that
flies; until then (and whenever a check fails) the controller flying keeps flying
and a STATUSTEXT says why. Writing staged values never changes what flies.

Parameters (prefix ``<P>`` = ``SSC_`` on the plane, ``SSH_`` on the helicopter)
===============  ============================================================
``ENABLE``       target loop: plane 0 off, 1 altitude loop; heli bitmask 0 roll, 1 pitch
``ORDER``        n (0…9; 0 is a static gain D)
``DT``           sample time (s): the control period or a whole multiple of it
``Aij Bi Ci D``  the matrices (A row-major; entries beyond the order must be 0)
``UMIN UMAX``    output limits (the loop's output units)
``FF``           plane only: reference-rate feed-forward (rad of pitch demand per m/s of
                 the shaped reference's climb rate; 0 = error feedback only, 1-DOF)
``KV``           plane only: inner climb-rate loop (rad of pitch demand per m/s of
                 climb-rate error, reference − estimated; 0 = none; ≥ 0)
``CRC``          CRC-32 of the set (see :func:`param_crc`), as signed INT32
``COMMIT``       write the CRC here to switch the staged set in
``ACTIVE``       read-only status: the CRC of the controller flying, 0 = the default loop
``GRD_TIME``     divergence guard time (s; 0 disables the guard's timed checks)
``GRD_ERR``      guard error limit (loop input units; 0 disables that check)
===============  ============================================================

Checks at commit, in order: the order; every value finite; entries beyond the
order zero (a stale entry of a larger, earlier controller is refused, not
ignored); ``DT`` a whole multiple of the control period; ``UMIN < UMAX``; the
CRC of the staged values equal to ``CRC`` and to ``COMMIT``; every eigenvalue of
A strictly inside the unit circle (a stable controller: its state stays bounded
for a bounded error, so an integrator must be approximated by a slow stable
pole). Entry bounds (|value| ≤ 1e6) are enforced by the parameter ranges.

The checksum is compared at float32 precision: integer parameters travel over
MAVLink C-cast as a float (ArduPilot's encoding), so an INT32 above 2²⁴ reaches
the vehicle rounded to 24 significant bits, and so does the ground station's
echo check.

Running: ``u = C x + D e + FF·v + KV·(v − ẏ)``, ``v`` the loop's reference rate (the
plane's climb-rate reference; a two-degree-of-freedom law: the feedback acts on the
error, the feed-forward on the reference alone) and ``ẏ`` the vehicle's estimate of
its output's rate (the plane's climb rate, NavState): with ``KV`` the controller is the
outer loop of a cascade (``gcs.synth.cascade``: designed on the plant with this
static climb-rate loop closed). The output is clamped to
``UMIN…UMAX`` (and to the loop's own limits); while it is clamped, a state update
that would drive the output further into the limit is skipped (conditional
integration, the anti-windup of :mod:`autopilot.flight.control.pid`). At every
hand-over (engage, commit in flight, revert) the state is chosen so the first
output equals the output the loop was flying (bumpless transfer): the state
closest to equilibrium for the current error, ``min ‖(I − A)x − B e‖`` subject to
``C x + D e + FF·v + KV·(v − ẏ) = u``.

Guard: the loop reverts to the last good controller (the one committed before,
if any) or to the default loop, with a STATUSTEXT, when the state becomes
non-finite or exceeds 1e6, when the output stays at a limit for ``GRD_TIME``
with the error growing, or when ``|e|`` stays above ``GRD_ERR`` for ``GRD_TIME``.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

from autopilot.params import ParamSpec, ParamStore, ParamType, param_group

__all__ = ["MAX_ORDER", "StateSpaceController", "StateSpaceLoop", "StateSpaceSlot", "ssc_params",
           "param_crc", "check_staged", "staged_names", "HeightReference"]

MAX_ORDER = 9                 # single-digit indices in SSC_Aij
ENTRY_MAX = 1e6               # |entry| bound (parameter range)
STATE_MAX = 1e6               # guard: a state beyond this has diverged
_PERIOD_TOL = 1e-4            # relative tolerance of DT vs a multiple of the period (float32 DT)
_WARNING, _INFO = 4, 6        # MAV_SEVERITY (the flight code does not import pymavlink)


def _f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", float(x)))[0]


def param_crc(order: int, dt: float, A, B, C, D: float, umin: float, umax: float,
              ff: float = 0.0, kv: float = 0.0) -> int:
    """CRC-32 (``zlib.crc32``) of the float32 little-endian values ORDER, DT, A row-major,
    B, C, D, UMIN, UMAX, then FF when FF or KV is not 0 and KV when it is not 0, as a signed
    INT32 (the definition in ``gcs.synth.export``; a set without feed-forward or rate loop
    keeps the checksum it always had, and FF = x, KV = 0 cannot read as FF = 0, KV = x)."""
    values = [order, dt] + [a for row in A for a in row] + list(B) + list(C) + [D, umin, umax]
    if _f32(ff) != 0.0 or _f32(kv) != 0.0:
        values.append(ff)
    if _f32(kv) != 0.0:
        values.append(kv)
    crc = zlib.crc32(b"".join(struct.pack("<f", float(v)) for v in values)) & 0xFFFFFFFF
    return crc - (1 << 32) if crc >= (1 << 31) else crc


@dataclass(frozen=True)
class StateSpaceController:
    """One checked controller (tuples, float32 values as the parameters hold them)."""

    order: int
    dt: float
    A: tuple
    B: tuple
    C: tuple
    D: float
    umin: float
    umax: float
    crc: int
    ff: float = 0.0     # reference-rate feed-forward (output units per reference-rate unit)
    kv: float = 0.0     # inner loop on the rate error (reference rate − estimated rate)

    @property
    def crc_f32(self) -> float:
        """The CRC as the INT32 parameter carries it (float32-rounded)."""
        return _f32(self.crc)


def staged_names(prefix: str, n: int = MAX_ORDER) -> list[str]:
    """Matrix parameter names of order ``n`` under ``prefix`` (e.g. ``"SSC_"``)."""
    names = [f"{prefix}A{i}{j}" for i in range(n) for j in range(n)]
    names += [f"{prefix}B{i}" for i in range(n)] + [f"{prefix}C{i}" for i in range(n)]
    return names


def ssc_params(prefix: str, what: str, input_units: str, output_units: str,
               enable: Mapping[int, str], enable_default: int, bitmask: bool,
               out_limit: float, grd_err: float,
               feedforward: tuple[str, str] | None = None,
               rate_feedback: str | None = None) -> tuple[ParamSpec, ...]:
    """The parameter group of one slot under ``prefix`` (see the module docstring).

    ``feedforward``: (units, what the reference rate is) when the loop has a reference
    rate to feed forward (adds ``FF``); None for a slot without one. ``rate_feedback``:
    what the rate error is, for a slot with an inner rate loop (adds ``KV``, same units).
    """
    entry = (-ENTRY_MAX, ENTRY_MAX)
    specs = [
        ParamSpec("ENABLE", enable_default, "", type=ParamType.INT8,
                  values=None if bitmask else dict(enable), bitmask=dict(enable) if bitmask else None,
                  description=f"State-space controller slot target: {what}"),
        ParamSpec("ORDER", 0, "", (0, MAX_ORDER), type=ParamType.INT8,
                  description="Order of the staged state-space controller"),
        ParamSpec("DT", 0.01, "s", (0.0, 1.0), increment=0.001,
                  description="Sample time of the staged controller (a multiple of the control period)"),
    ]
    for i in range(MAX_ORDER):
        for j in range(MAX_ORDER):
            specs.append(ParamSpec(f"A{i}{j}", 0.0, "", entry, user="Advanced",
                                   description=f"Staged controller A[{i},{j}] (state matrix)"))
    for i in range(MAX_ORDER):
        specs.append(ParamSpec(f"B{i}", 0.0, "", entry, user="Advanced",
                               description=f"Staged controller B[{i}] (input {input_units or 'units'})"))
    for i in range(MAX_ORDER):
        specs.append(ParamSpec(f"C{i}", 0.0, "", entry, user="Advanced",
                               description=f"Staged controller C[{i}] (output {output_units or 'units'})"))
    specs += [
        ParamSpec("D", 0.0, "", entry, user="Advanced",
                  description="Staged controller feed-through D"),
        ParamSpec("UMIN", -out_limit, output_units, (-out_limit, out_limit),
                  description="Staged controller output lower limit"),
        ParamSpec("UMAX", out_limit, output_units, (-out_limit, out_limit),
                  description="Staged controller output upper limit"),
    ]
    if feedforward is not None:
        ff_units, rate = feedforward
        specs.append(ParamSpec("FF", 0.0, ff_units, entry, user="Advanced",
                               description=f"Staged feed-forward of the {rate} (2-DOF; 0 = feedback "
                                           "on the error only)"))
    if rate_feedback is not None:
        specs.append(ParamSpec("KV", 0.0, feedforward[0] if feedforward else "", (0.0, ENTRY_MAX),
                               user="Advanced",
                               description=f"Staged inner-loop gain on the {rate_feedback} "
                                           "(cascade; 0 = none)"))
    specs += [
        ParamSpec("CRC", 0, "", type=ParamType.INT32,
                  description="CRC-32 of the staged set (ORDER, DT, A, B, C, D, UMIN, UMAX, FF "
                              "unless FF and KV are 0, KV unless 0, as float32)"),
        ParamSpec("COMMIT", 0, "", type=ParamType.INT32,
                  description="Set to the staged set's CRC to switch it in (checked first)"),
        ParamSpec("ACTIVE", 0, "", type=ParamType.INT32,
                  description="Read only: CRC of the controller flying (0 = the default loop)"),
        ParamSpec("GRD_TIME", 3.0, "s", (0.0, 60.0), increment=0.5,
                  description="Guard: revert after the output is pinned (error growing) or the "
                              "error is above GRD_ERR this long (0 = off)"),
        ParamSpec("GRD_ERR", grd_err, input_units, (0.0, 1e4), increment=0.1,
                  description="Guard: error limit for the timed revert (0 = off)"),
    ]
    return param_group(prefix, *specs)


def check_staged(values: Mapping[str, float], prefix: str, period: float,
                 tag: str) -> tuple[StateSpaceController | None, str | None]:
    """Build the staged controller from ``values`` and check it (not the commit value).

    Returns
    -------
    (controller, None) or (None, reason)
        ``reason`` is the STATUSTEXT, e.g. ``"SSC: order 3 but A01 is NaN"``.
    """
    order_value = values[f"{prefix}ORDER"]
    if not (math.isfinite(order_value) and order_value == int(order_value)
            and 0 <= order_value <= MAX_ORDER):
        return None, f"{tag}: order {order_value:g} outside 0..{MAX_ORDER}"
    n = int(order_value)
    scalars = ["DT", "D", "UMIN", "UMAX"] + [s for s in ("FF", "KV") if f"{prefix}{s}" in values]
    for name in staged_names(prefix, n) + [prefix + s for s in scalars]:
        v = values[name]
        if not math.isfinite(v):
            return None, f"{tag}: order {n} but {name[len(prefix):]} is {v}"
        if abs(v) > ENTRY_MAX:
            return None, f"{tag}: {name[len(prefix):]} = {v:g} beyond +-{ENTRY_MAX:g}"
    inside = set(staged_names(prefix, n))
    for name in staged_names(prefix):
        if name not in inside and values[name] != 0.0:
            return None, (f"{tag}: order {n} but {name[len(prefix):]} = {values[name]:g} "
                          "(entries beyond the order must be 0)")
    dt = values[f"{prefix}DT"]
    ratio = dt / period if period > 0 else 0.0
    if dt <= 0 or round(ratio) < 1 or abs(ratio - round(ratio)) > _PERIOD_TOL * max(1.0, ratio):
        return None, f"{tag}: DT {dt:g} s is not a multiple of the {period:g} s control period"
    umin, umax = values[f"{prefix}UMIN"], values[f"{prefix}UMAX"]
    if not umin < umax:
        return None, f"{tag}: UMIN {umin:g} must be below UMAX {umax:g}"
    A = tuple(tuple(values[f"{prefix}A{i}{j}"] for j in range(n)) for i in range(n))
    B = tuple(values[f"{prefix}B{i}"] for i in range(n))
    C = tuple(values[f"{prefix}C{i}"] for i in range(n))
    D = values[f"{prefix}D"]
    ff = values.get(f"{prefix}FF", 0.0)
    kv = values.get(f"{prefix}KV", 0.0)
    if kv < 0.0:
        return None, f"{tag}: KV {kv:g} must be >= 0 (a negative rate loop destabilises)"
    crc = param_crc(n, dt, A, B, C, D, umin, umax, ff, kv)
    stated = values[f"{prefix}CRC"]
    if _f32(crc) != _f32(stated):
        return None, f"{tag}: CRC mismatch (the staged values give {crc}, CRC is {stated:.0f})"
    if n:
        import numpy as np  # eigenvalues only at commit, never in the loop

        radius = float(np.max(np.abs(np.linalg.eigvals(np.array(A, dtype=float)))))
        if not radius < 1.0:
            return None, f"{tag}: unstable controller (max |eig(A)| = {radius:.4g}, must be < 1)"
    return StateSpaceController(n, dt, A, B, C, D, umin, umax, crc, ff, kv), None


class StateSpaceLoop:
    """One running instance of a controller: state, anti-windup, bumpless start, multirate.

    Parameters
    ----------
    controller : StateSpaceController
    period : float
        Control period (s) at which :meth:`step` is called; the controller runs every
        ``round(dt / period)``-th call and its output is held in between.
    """

    def __init__(self, controller: StateSpaceController, period: float):
        self.controller = controller
        self.every = max(1, int(round(controller.dt / period)))
        self.x = [0.0] * controller.order
        self.output = 0.0
        self.saturated = False
        # output to match at the next step (bumpless hand-over), None once started
        self.pending_output: float | None = None
        self._count = 0

    def reset(self, x: Sequence[float] | None = None) -> None:
        """Set the state (zero by default); the next :meth:`step` runs the controller."""
        self.x = [0.0] * self.controller.order if x is None else [float(v) for v in x]
        self._count = 0

    def initialise(self, error: float, output: float, feedforward: float = 0.0) -> None:
        """Bumpless start: the state for which the next output is ``output`` at ``error``.

        Of all states giving ``C x + D e + feedforward = output`` (``feedforward`` the
        term ``FF·v`` of the same step), the one closest to equilibrium
        (``min ‖(I − A) x − B e‖``): a hand-over then neither jumps nor kicks the
        state's own dynamics. Falls back to the least-squares match when C = 0.
        """
        k = self.controller
        n = k.order
        self._count = 0
        if n == 0:
            self.x = []
            return
        import numpy as np  # once per hand-over, never per tick

        A, B, C = np.array(k.A, float), np.array(k.B, float), np.array(k.C, float)
        M = np.eye(n) - A
        target = output - k.D * error - feedforward
        kkt = np.zeros((n + 1, n + 1))
        kkt[:n, :n] = M.T @ M
        kkt[:n, n] = C
        kkt[n, :n] = C
        rhs = np.concatenate([M.T @ (B * error), [target]])
        sol = np.linalg.lstsq(kkt, rhs, rcond=None)[0]
        x = sol[:n]
        if not np.all(np.isfinite(x)):
            x = np.zeros(n)
        self.x = [float(v) for v in x]

    def _raw(self, e: float, feedforward: float) -> float:
        k = self.controller
        return sum(c * x for c, x in zip(k.C, self.x)) + k.D * e + feedforward

    def step(self, e: float, lo: float, hi: float, feedforward: float = 0.0) -> float:
        """Output for error ``e`` within ``lo…hi`` (and UMIN…UMAX); advances the state.

        ``feedforward`` is the term ``FF·v`` added to the output (held with it between
        controller samples).
        """
        k = self.controller
        lo, hi = max(lo, k.umin), min(hi, k.umax)
        run = self._count % self.every == 0
        self._count += 1
        if not run:
            # held between controller samples (zero-order hold at DT)
            return min(hi, max(lo, self.output))
        u_raw = self._raw(e, feedforward)
        u = min(hi, max(lo, u_raw))
        self.saturated = u != u_raw
        x, A, B = self.x, k.A, k.B
        nxt = [sum(a * xj for a, xj in zip(row, x)) + b * e for row, b in zip(A, B)]
        if self.saturated:
            # conditional integration: skip an update that drives the output deeper in
            ahead = sum(c * v for c, v in zip(k.C, nxt)) + k.D * e + feedforward
            if (u_raw > hi and ahead > u_raw) or (u_raw < lo and ahead < u_raw):
                nxt = x
        self.x = nxt
        self.output = u
        return u

    @property
    def state_norm(self) -> float:
        """Largest |state| (inf if any is not finite)."""
        if not all(math.isfinite(v) for v in self.x):
            return math.inf
        return max((abs(v) for v in self.x), default=0.0)


class _Guard:
    """Divergence watch of one axis (see the module docstring)."""

    def __init__(self):
        self.pinned_time = 0.0
        self.pinned_error = 0.0
        self.error_time = 0.0

    def update(self, loop: StateSpaceLoop, e: float, dt: float, grd_time: float,
               grd_err: float) -> str | None:
        if loop.state_norm > STATE_MAX:
            return "state diverged"
        if grd_time <= 0.0:
            return None
        if loop.saturated:
            if self.pinned_time == 0.0:
                self.pinned_error = abs(e)
            self.pinned_time += dt
            if self.pinned_time >= grd_time and abs(e) > self.pinned_error:
                return f"output pinned at a limit for {self.pinned_time:.1f} s with the error growing"
        else:
            self.pinned_time = 0.0
        if grd_err > 0.0 and abs(e) > grd_err:
            self.error_time += dt
            if self.error_time >= grd_time:
                return f"error {abs(e):.3g} above GRD_ERR {grd_err:g} for {self.error_time:.1f} s"
        else:
            self.error_time = 0.0
        return None


class StateSpaceSlot:
    """The parameter-defined controller of one vehicle's loop(s).

    Parameters
    ----------
    params : ParamStore
        Holding :func:`ssc_params` under ``prefix``.
    prefix : str
        ``"SSC_"`` or ``"SSH_"``.
    axes : sequence of str
        Loop names; the ``ENABLE`` value (bitmask when ``bitmask``) selects which fly.
    bitmask : bool
        ``ENABLE`` is a bitmask over ``axes`` (else 1 enables the single axis).
    period : float
        Control period (s) assumed until :meth:`step` sees the real one.

    Attributes
    ----------
    active : StateSpaceController or None
        What flies (None: the default loop).
    previous : StateSpaceController or None
        The last good controller, reverted to by the guard.
    on_message : callable(severity, text) or None
        STATUSTEXT sink; messages before it is attached are kept and sent then.
    """

    def __init__(self, params: ParamStore, prefix: str, axes: Sequence[str], bitmask: bool = False,
                 period: float = 0.01):
        self.params = params
        self.prefix = prefix
        self.tag = prefix.rstrip("_")
        self.axes = tuple(axes)
        self.bitmask = bitmask
        self.period = period
        self.active: StateSpaceController | None = None
        self.previous: StateSpaceController | None = None
        self.loops: dict[str, StateSpaceLoop] = {}
        self._guards: dict[str, _Guard] = {}
        self._pending: list[tuple[int, str]] = []
        self._on_message: Callable[[int, str], None] | None = None
        self._restore()
        params.subscribe(self._changed)

    # -- messages ---------------------------------------------------------
    @property
    def on_message(self):
        return self._on_message

    @on_message.setter
    def on_message(self, sink) -> None:
        self._on_message = sink
        if sink is not None:
            pending, self._pending = self._pending, []
            for severity, text in pending:
                sink(severity, text)

    def _say(self, severity: int, text: str) -> None:
        if self._on_message is None:
            self._pending.append((severity, text))
        else:
            self._on_message(severity, text)

    # -- parameters -------------------------------------------------------
    def _values(self) -> dict[str, float]:
        p = self.prefix
        names = staged_names(p) + [p + s for s in ("ORDER", "DT", "D", "UMIN", "UMAX", "CRC")]
        for optional in ("FF", "KV"):           # a slot's feed-forward and rate loop, if it has them
            if p + optional in self.params:
                names.append(p + optional)
        return {n: self.params.get(n) for n in names}

    def enabled(self, axis: str) -> bool:
        """Whether ``ENABLE`` selects ``axis``."""
        value = int(self.params.get(self.prefix + "ENABLE"))
        if self.bitmask:
            return bool(value & (1 << self.axes.index(axis)))
        return value == 1

    def flies(self, axis: str) -> bool:
        """A committed controller flies ``axis`` now."""
        return self.active is not None and self.enabled(axis)

    def _restore(self) -> None:
        """At start: fly the persisted set if its COMMIT still matches (else stay on the default)."""
        commit = self.params.get(self.prefix + "COMMIT")
        if commit != 0.0:
            ctrl, problem = check_staged(self._values(), self.prefix, self.period, self.tag)
            if ctrl is not None and _f32(commit) == ctrl.crc_f32:
                self.active = ctrl
                self._say(_INFO, f"{self.tag}: committed controller restored (order {ctrl.order})")
            else:
                self._say(_WARNING, f"{self.tag}: persisted controller not restored: "
                                    + (problem or "COMMIT does not match the staged set"))
        self._publish()

    def _publish(self) -> None:
        value = self.active.crc_f32 if self.active is not None else 0.0
        if self.params.get(self.prefix + "ACTIVE") != value:
            self.params.set(self.prefix + "ACTIVE", value, persist=False)

    def _changed(self, name: str, value: float) -> None:
        p = self.prefix
        if name == p + "COMMIT":
            if value != 0.0:
                self.commit(value)
        elif name == p + "ACTIVE":
            truth = self.active.crc_f32 if self.active is not None else 0.0
            if value != truth:
                self._say(_WARNING, f"{self.tag}: {name} is read-only")
                self.params.set(name, truth, persist=False)
        elif name == p + "ENABLE" and self.active is not None:
            off = [a for a in self.axes if a in self.loops and not self.enabled(a)]
            for axis in off:
                self._drop(axis)
            if off:
                self._say(_INFO, f"{self.tag}: {', '.join(off)} back on the default loop (ENABLE)")

    # -- commit -----------------------------------------------------------
    def commit(self, value: float) -> bool:
        """Check the staged set against ``value`` and switch it in; True when accepted."""
        ctrl, problem = check_staged(self._values(), self.prefix, self.period, self.tag)
        if ctrl is not None and _f32(value) != ctrl.crc_f32:
            problem = f"{self.tag}: COMMIT {value:.0f} is not the staged set's CRC {ctrl.crc}"
            ctrl = None
        if ctrl is None:
            self._say(_WARNING, problem + ("; the current controller keeps flying" if self.active
                                           else "; the default loop keeps flying"))
            return False
        if self.active is not None and self.active != ctrl:
            self.previous = self.active
        self._switch(ctrl)
        self._say(_INFO, f"{self.tag}: controller committed (order {ctrl.order}, CRC {ctrl.crc})")
        return True

    def _switch(self, ctrl: StateSpaceController | None) -> None:
        """Swap the controller; engaged axes re-initialise from the output they flew."""
        self.active = ctrl
        for axis, loop in list(self.loops.items()):
            if ctrl is None:
                del self.loops[axis]
                continue
            new = StateSpaceLoop(ctrl, self.period)
            new.output = loop.output
            new.pending_output = loop.output  # bumpless at the next step's error
            self.loops[axis] = new
            self._guards[axis] = _Guard()
        self._publish()

    def _drop(self, axis: str) -> None:
        self.loops.pop(axis, None)
        self._guards.pop(axis, None)

    def disengage(self, axis: str | None = None) -> None:
        """The default loop flies ``axis`` (all when None); the next step re-engages bumplessly."""
        for a in ([axis] if axis is not None else list(self.loops)):
            self._drop(a)

    # -- running ----------------------------------------------------------
    def step(self, axis: str, error: float, current: float, dt: float, lo: float,
             hi: float, reference_rate: float = 0.0, rate: float = 0.0) -> float | None:
        """The controller's output for ``axis``, or None when the default loop must fly.

        Parameters
        ----------
        error : float
            Loop input (e.g. height reference − height, m).
        current : float
            What the loop is flying now (used at a hand-over, so the output does not jump).
        dt : float
            Control period (s).
        lo, hi : float
            The loop's own output limits (UMIN/UMAX apply too).
        reference_rate : float
            The rate of the loop's reference (plane: the shaped climb-rate demand, m/s),
            fed forward with the committed ``FF``.
        rate : float
            The vehicle's estimate of its output's rate (plane: climb rate, m/s), for the
            committed ``KV``'s inner loop on ``reference_rate − rate``.
        """
        if dt > 0.0:
            self.period = dt
        if not self.flies(axis):
            self._drop(axis)
            return None
        loop = self.loops.get(axis)
        if loop is None:
            loop = self.loops[axis] = StateSpaceLoop(self.active, self.period)
            loop.pending_output = current
            self._guards[axis] = _Guard()
        # static terms outside the state: the bumpless start accounts for both
        feedforward = self.active.ff * reference_rate + self.active.kv * (reference_rate - rate)
        start = loop.pending_output
        if start is not None:
            loop.initialise(error, start, feedforward)
            loop.pending_output = None
        u = loop.step(error, lo, hi, feedforward)
        why = self._guards[axis].update(loop, error, dt, self.params.get(self.prefix + "GRD_TIME"),
                                        self.params.get(self.prefix + "GRD_ERR"))
        if why is None:
            return u
        bad = self.active
        fallback = self.previous if self.previous is not None and self.previous != bad else None
        self.previous = None
        self._switch(fallback)
        where = f"the previous controller (CRC {fallback.crc})" if fallback else "the default loop"
        self._say(_WARNING, f"{self.tag}: {axis} {why}; reverted to {where}")
        if fallback is None:
            return None
        # the fallback starts from the output just flown (bumpless)
        return self.step(axis, error, u, 0.0, lo, hi, reference_rate, rate)


class HeightReference:
    """The height reference the plane's slot tracks: TECS's demand shaping, reproduced.

    As :meth:`autopilot.flight.control.tecs.Tecs._update_height_demand`: the
    reference approaches the demand with time constant ``TECS_HDEM_TCONST``, its
    rate within ``-TECS_SINK_MAX…TECS_CLMB_MAX`` (or a lower climb limit) and never
    faster than a stop at ``TECS_VERT_ACC`` allows, its rate changing at most at
    ``TECS_VERT_ACC``. Both loops therefore track the same reference for the same
    demands, which is what makes their tracking errors comparable.
    """

    def __init__(self):
        self.height = 0.0
        self.rate = 0.0

    def reset(self, height: float, rate: float) -> None:
        self.height, self.rate = float(height), float(rate)

    def update(self, demand: float, dt: float, tconst: float, climb_max: float, sink_max: float,
               vert_acc: float) -> float:
        err = demand - self.height
        rate = min(climb_max, max(-sink_max, err / tconst))
        stop = math.sqrt(2.0 * vert_acc * abs(err))
        rate = min(stop, max(-stop, rate))
        step = vert_acc * dt
        self.rate += min(step, max(-step, rate - self.rate))
        self.height += self.rate * dt
        return self.height
