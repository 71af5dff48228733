"""Fixed-step RK4 for any airframe derivative, single vehicle and batched.

A derivative has the signature ``f(x, u, p, wind) -> xdot`` (all 1-D float
arrays; ``p`` is the airframe's packed parameter vector). The quaternion at
``x[6:10]`` is renormalised after every step.

The steppers are compiled per derivative but not disk-cached: numba keys their
cache on the identity of the derivative dispatcher, so a cached index never
hits in a new process and fails to save once it holds a dispatcher that no
longer exists ("underlying object has vanished"). The derivatives themselves
stay cached; compiling the small stepper costs a fraction of a second.
"""

from __future__ import annotations

from numba import njit

from sim.rigid_body import QW
from sim.rotations import normalize_quat

__all__ = ["rk4_step", "rk4_step_batch"]


@njit
def rk4_step(deriv, x, u, p, wind, dt):
    """One RK4 step of length ``dt`` (s); returns the new state."""
    k1 = deriv(x, u, p, wind)
    k2 = deriv(x + 0.5 * dt * k1, u, p, wind)
    k3 = deriv(x + 0.5 * dt * k2, u, p, wind)
    k4 = deriv(x + dt * k3, u, p, wind)
    out = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    normalize_quat(out, QW)
    return out


@njit
def rk4_step_batch(deriv, xs, us, ps, winds, dt):
    """Advance every row of ``xs`` (N × nx) in place by one RK4 step."""
    for i in range(xs.shape[0]):
        xs[i, :] = rk4_step(deriv, xs[i], us[i], ps[i], winds[i], dt)
