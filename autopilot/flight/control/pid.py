"""PID with feed-forward, a filtered derivative and anti-windup (as ArduPilot's AC_PID).

Anti-windup is twofold: the integrator is clamped to ``±imax`` and, when the
caller says the output is saturated (``limit``) or the output would leave
``out_min…out_max``, the integrator is not allowed to grow further into the
saturation (conditional integration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.params import ParamSpec, param_group

__all__ = ["PidGains", "Pid", "pid_specs"]


@dataclass(frozen=True)
class PidGains:
    """Gains of one PID loop (``<prefix>P``, ``I``, ``D``, ``FF``, ``IMAX``, ``FLTD``).

    ``fltd`` is the derivative low-pass cut-off in Hz (0 disables the filter).
    """

    p: float
    i: float
    d: float
    ff: float
    imax: float
    fltd: float


def pid_specs(prefix: str, p: float, i: float, d: float, ff: float = 0.0, imax: float = 1.0,
              fltd: float = 20.0, what: str = "", p_max: float = 50.0, imax_max: float = 10.0
              ) -> tuple[ParamSpec, ...]:
    """The six :class:`ParamSpec` of a PID under ``prefix`` with the given defaults."""
    return param_group(
        prefix,
        ParamSpec("P", p, "", (0.0, p_max), increment=0.005, description=f"{what} proportional gain"),
        ParamSpec("I", i, "", (0.0, p_max), increment=0.005, description=f"{what} integral gain"),
        ParamSpec("D", d, "", (0.0, p_max), increment=0.001, description=f"{what} derivative gain"),
        ParamSpec("FF", ff, "", (0.0, p_max), increment=0.001, description=f"{what} feed-forward gain"),
        ParamSpec("IMAX", imax, "", (0.0, imax_max), increment=0.01,
                  description=f"{what} integrator limit (output units)"),
        ParamSpec("FLTD", fltd, "Hz", (0.0, 200.0), increment=1.0, user="Advanced",
                  description=f"{what} derivative filter cut-off (0 = none)"),
    )


class Pid:
    """One loop: ``update(target, measured, dt)`` → output.

    Parameters
    ----------
    gains : callable returning PidGains, or PidGains
        A callable (e.g. ``lambda: bound.value``) lets parameter changes apply live.
    """

    __slots__ = ("_gains", "integrator", "_last_error", "_derivative", "last_output")

    def __init__(self, gains):
        self._gains = gains if callable(gains) else (lambda: gains)
        self.reset()

    @property
    def gains(self) -> PidGains:
        return self._gains()

    def reset(self) -> None:
        """Clear the integrator and the derivative history."""
        self.integrator = 0.0
        self._last_error: float | None = None
        self._derivative = 0.0
        self.last_output = 0.0

    def update(self, target: float, measured: float, dt: float, limit: bool = False,
               out_min: float = -math.inf, out_max: float = math.inf,
               derivative: float | None = None) -> float:
        """One step.

        Parameters
        ----------
        target, measured : float
        dt : float
            Step (s); a non-positive step only evaluates P and FF.
        limit : bool
            The actuator downstream is saturated: do not integrate further.
        out_min, out_max : float
            Output clamp (also used for conditional integration).
        derivative : float, optional
            Rate of the error when the caller has a better one than differencing
            (e.g. a measured rate); its sign convention is d(error)/dt.
        """
        g = self._gains()
        error = target - measured
        if not math.isfinite(error):
            return self.last_output
        if dt > 0.0:
            if derivative is None:
                raw = 0.0 if self._last_error is None else (error - self._last_error) / dt
            else:
                raw = derivative
            if g.fltd > 0.0:
                alpha = dt / (dt + 1.0 / (2.0 * math.pi * g.fltd))
                self._derivative += alpha * (raw - self._derivative)
            else:
                self._derivative = raw
            self._last_error = error
        p_term = g.p * error
        d_term = g.d * self._derivative
        ff_term = g.ff * target
        if dt > 0.0 and g.i > 0.0:
            candidate = self.integrator + g.i * error * dt
            candidate = max(-g.imax, min(g.imax, candidate))
            unsat = p_term + candidate + d_term + ff_term
            delta = candidate - self.integrator
            blocked = ((unsat > out_max and delta > 0.0) or (unsat < out_min and delta < 0.0)
                       or (limit and abs(candidate) > abs(self.integrator)))
            if not blocked:
                self.integrator = candidate
        elif g.i <= 0.0:
            self.integrator = 0.0
        out = p_term + self.integrator + d_term + ff_term
        out = max(out_min, min(out_max, out))
        self.last_output = out
        return out
