"""Discretisation for the on-board rate: Tustin with prewarp for controllers, ZOH for plants.

Tustin maps the stable half-plane onto the unit disc (stability is kept) and, prewarped
at the crossover, keeps the loop's gain and phase exactly there. A continuous pole far
beyond the Nyquist rate is still mapped, but badly: |p|·dt is the figure to watch.
"""

from dataclasses import dataclass

import numpy as np
import control as ct

from .errors import SynthesisError

__all__ = ["SamplingCheck", "discretize_controller", "discretize_plant", "check_sampling"]


@dataclass(frozen=True)
class SamplingCheck:
    """|pole|·dt of a continuous system and whether Tustin kept its stability."""

    max_pole_dt: float
    limit: float
    stability_preserved: bool

    @property
    def passed(self):
        return self.max_pole_dt <= self.limit and self.stability_preserved


def _dt(dt):
    if not np.isfinite(dt) or dt <= 0:
        raise SynthesisError(f"sample time must be positive, got {dt}")
    return float(dt)


def discretize_controller(K, dt, prewarp=None):
    """Tustin discretisation of a continuous controller, prewarped at ``prewarp`` rad/s.

    Raises
    ------
    SynthesisError
        If the prewarp frequency is at or above Nyquist.
    """
    dt = _dt(dt)
    if prewarp is not None:
        if not (0 < prewarp < np.pi / dt):
            raise SynthesisError(f"prewarp frequency {prewarp:g} rad/s must lie in (0, "
                                 f"Nyquist = {np.pi / dt:g})")
        return ct.sample_system(ct.ss(K), dt, method="tustin", prewarp_frequency=float(prewarp))
    return ct.sample_system(ct.ss(K), dt, method="tustin")


def discretize_plant(P, dt):
    """Zero-order-hold discretisation of a continuous plant."""
    return ct.sample_system(ct.ss(P), _dt(dt), method="zoh")


def check_sampling(K, dt, limit=1.0):
    """|p|·dt over the continuous poles of ``K`` and discrete stability of its Tustin form."""
    dt = _dt(dt)
    poles = ct.poles(K)
    m = float(np.max(np.abs(poles)) * dt) if poles.size else 0.0
    Kd = discretize_controller(K, dt)
    pd = ct.poles(Kd)
    cont_stable = bool(np.all(poles.real < 0)) if poles.size else True
    disc_stable = bool(np.all(np.abs(pd) < 1.0)) if pd.size else True
    return SamplingCheck(max_pole_dt=m, limit=float(limit),
                         stability_preserved=disc_stable == cont_stable)
