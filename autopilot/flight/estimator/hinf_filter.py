"""An H∞ (minimax) navigation filter: the EKF's models with the H∞ Riccati recursion.

The helicopter thesis uses an H∞ filter for attitude and GPS enhancement with a
low-cost IMU and reports it better than an EKF when the noises are not white.
A Kalman filter is optimal when process and measurement noises are white and
their covariances known; the H∞ filter instead bounds the worst-case ratio of
estimation-error energy to disturbance energy, whatever their spectrum, which
suits coloured noise, vibration and receiver steps.

This filter is :class:`~autopilot.flight.estimator.ekf.ErrorStateEkf` (same
states, prediction, measurement models, gates, latency handling and health)
with the covariance at each GPS fix updated by the discrete H∞ recursion
(Simon, *Optimal State Estimation*, ch. 11, in the form for one step)::

    A      = I − θ S P + Hᵀ R⁻¹ H P
    P⁺     = P A⁻¹                 (= (P⁻¹ − θ S + Hᵀ R⁻¹ H)⁻¹)
    K      = P⁺ Hᵀ R⁻¹
    δx     = K y

``S`` weights the errors the bound is about (attitude, velocity, position, each
scaled to a typical size; the biases are not weighted) and ``θ = HINF_THETA ×``
the time since the last fix (so the bound does not depend on the GPS rate).
θ = 0 gives the Kalman update exactly. The recursion only exists while
``P⁻¹ − θ S + Hᵀ R⁻¹ H`` is positive definite (the H∞ bound is achievable); when
it is not (``P⁺`` fails its Cholesky factorisation), θ is reduced ×¼ up to four
times and then the step falls back to the Kalman update, counted in
:attr:`HInfinityFilter.fallbacks`. Barometer and compass updates stay Kalman
(they are scalar and frequent, and S carries no separate weight for them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.flight.estimator.ekf import ATT, N, POS, VEL, ErrorStateEkf
from autopilot.flight.paramsets import BoundParams
from autopilot.params import ParamSpec, param_group

__all__ = ["HInfParams", "HINF_PARAMS", "HInfinityFilter", "hinf_update", "hinf_weights"]

ATT_SCALE = math.radians(10.0)  # rad: the attitude error S normalises by
VEL_SCALE = 0.5                 # m/s
POS_SCALE = 1.0                 # m
THETA_TRIES = 4                 # θ reductions before falling back to the Kalman update


@dataclass(frozen=True)
class HInfParams:
    """H∞ filter setting (``HINF_*``)."""

    theta: float


HINF_PARAMS = (
    param_group(
        "HINF_",
        ParamSpec("THETA", 0.5, "1/s", (0.0, 20.0), increment=0.1, user="Advanced",
                  description="H∞ performance bound θ per second of GPS interval (0 = Kalman)"),
    ),
)


def hinf_weights() -> np.ndarray:
    """Diagonal of ``S``: attitude, velocity and position errors normalised to typical sizes."""
    s = np.zeros(N)
    s[ATT:ATT + 3] = 1.0 / ATT_SCALE ** 2
    s[VEL:VEL + 3] = 1.0 / VEL_SCALE ** 2
    s[POS:POS + 3] = 1.0 / POS_SCALE ** 2
    return s


def hinf_update(P: np.ndarray, H: np.ndarray, r: np.ndarray, y: np.ndarray, s: np.ndarray,
                theta: float) -> tuple[np.ndarray, np.ndarray] | None:
    """One H∞ measurement update; ``None`` when the bound θ is not achievable.

    Parameters
    ----------
    P : (n, n) prior covariance (Riccati matrix)
    H : (m, n) measurement matrix
    r : (m,) measurement noise variances (diagonal R)
    y : (m,) innovations
    s : (n,) diagonal of the weight S
    theta : float, >= 0

    Returns
    -------
    (dx, P_post) or None
    """
    n = P.shape[0]
    ht_rinv = H.T / r
    a = np.eye(n) - theta * (s[:, None] * P) + (ht_rinv @ H) @ P
    try:
        p_post = np.linalg.solve(a.T, P.T).T  # P A⁻¹
    except np.linalg.LinAlgError:
        return None
    p_post = 0.5 * (p_post + p_post.T)
    try:
        np.linalg.cholesky(p_post)  # positive definite ⇔ the H∞ bound exists
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(p_post)):
        return None
    k = p_post @ ht_rinv
    return k @ y, p_post


class HInfinityFilter(ErrorStateEkf):
    """The H∞ filter (see the module docstring); ``AHRS_EKF_TYPE`` 10.

    Parameters
    ----------
    params : ParamStore
        Must hold :data:`HINF_PARAMS` besides the EKF's parameters.
    rate : float
        Nominal frame rate (Hz).
    """

    kind = "H∞"
    ekf_type = 10

    def __init__(self, params, rate: float = 100.0):
        self._hinf = BoundParams(params, HInfParams, "HINF_")
        self._s = hinf_weights()
        super().__init__(params, rate)

    def reset(self) -> None:
        super().reset()
        self.fallbacks = 0         # GPS updates that fell back to the Kalman form
        self.theta_used = 0.0      # θ of the last GPS update

    def _fuse_gps_rows(self, rows, innovations, variances, gate, interval):
        theta = self._hinf.value.theta * interval
        if theta <= 0.0:
            self.theta_used = 0.0
            return self._fuse_rows(rows, innovations, variances, gate)
        P = self.P
        m = len(rows)
        H = np.zeros((m, N))
        for i, (idx, vals) in enumerate(rows):
            H[i, list(idx)] = vals
        y = np.asarray(innovations, dtype=float)
        r = np.asarray(variances, dtype=float)
        # Gate on the Kalman innovation covariance, as the EKF does, so the two
        # filters reject the same outliers and differ only in their gains.
        s_innov = np.einsum("ij,jk,ik->i", H, P, H) + r
        ratio = float(np.max(y * y / (gate * gate * s_innov)))
        if ratio > 1.0:
            return None, ratio
        for _ in range(THETA_TRIES):
            result = hinf_update(P, H, r, y, self._s, theta)
            if result is not None:
                dx, self.P = result
                self.theta_used = theta
                return dx, ratio
            theta *= 0.25
        self.fallbacks += 1
        self.theta_used = 0.0
        return self._fuse_rows(rows, innovations, variances, gate)
