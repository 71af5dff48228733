"""Fixed-step RK4 for any airframe derivative, single vehicle and batched.

A derivative has the in-place signature ``f(x, u, p, wind, out)`` (all 1-D float
arrays; ``p`` is the airframe's packed parameter vector): the steppers keep their
stage vectors in one preallocated work array, so a step allocates nothing on
the heap. The quaternion at ``x[6:10]`` is renormalised after every step.

The steppers are compiled per derivative but not disk-cached: numba keys their
cache on the identity of the derivative dispatcher, so a cached index never
hits in a new process and fails to save once it holds a dispatcher that no
longer exists ("underlying object has vanished"). The derivatives themselves
stay cached; compiling the small stepper costs a fraction of a second.
"""

from __future__ import annotations

import numpy as np
from numba import get_num_threads, njit, prange

from sim.rigid_body import QW
from sim.rotations import normalize_quat

__all__ = ["rk4_step", "rk4_step_batch", "rk4_step_batch_parallel", "rk4_into"]


# Inlined into its callers: a caller naming the derivative (an airframe's ``advance``)
# then calls it statically, so numba can cache the caller; passed as a value it cannot.
@njit(inline="always")
def rk4_into(deriv, x, u, p, wind, dt, work, out):
    """One RK4 step from ``x`` into ``out`` (may be ``x`` itself); ``work`` is (5, nx)."""
    n = x.shape[0]
    k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4]
    deriv(x, u, p, wind, k1)
    half = 0.5 * dt
    for i in range(n):
        tmp[i] = x[i] + half * k1[i]
    deriv(tmp, u, p, wind, k2)
    for i in range(n):
        tmp[i] = x[i] + half * k2[i]
    deriv(tmp, u, p, wind, k3)
    for i in range(n):
        tmp[i] = x[i] + dt * k3[i]
    deriv(tmp, u, p, wind, k4)
    sixth = dt / 6.0
    for i in range(n):
        out[i] = x[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    normalize_quat(out, QW)


@njit
def rk4_step(deriv, x, u, p, wind, dt):
    """One RK4 step of length ``dt`` (s); returns the new state."""
    work = np.empty((5, x.shape[0]))
    out = np.empty(x.shape[0])
    rk4_into(deriv, x, u, p, wind, dt, work, out)
    return out


@njit
def rk4_step_batch(deriv, xs, us, ps, winds, dt):
    """Advance every row of ``xs`` (N × nx) in place by one RK4 step."""
    work = np.empty((5, xs.shape[1]))
    for i in range(xs.shape[0]):
        rk4_into(deriv, xs[i], us[i], ps[i], winds[i], dt, work, xs[i])


@njit(parallel=True)
def rk4_step_batch_parallel(deriv, xs, us, ps, winds, dt):
    """:func:`rk4_step_batch` with the rows shared among the cores.

    Vehicles are independent, so the result is identical to the serial one.
    Waking the thread pool costs more than small batches gain, and a busy core
    stalls every step at the join, so :class:`sim.vehicle.Batch` uses this only
    for large batches. The rows go in one contiguous block per thread, each
    with its own stage array, so a step allocates once per thread, not per row.
    """
    n = xs.shape[0]
    blocks = min(n, get_num_threads())
    for b in prange(blocks):
        work = np.empty((5, xs.shape[1]))
        for i in range(b * n // blocks, (b + 1) * n // blocks):
            rk4_into(deriv, xs[i], us[i], ps[i], winds[i], dt, work, xs[i])
