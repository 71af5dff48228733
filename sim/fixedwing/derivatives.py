"""Dimensional stability and control derivatives from numerical linearisation.

The derivatives are named as in the body-axis model of the seed paper (its
eq. 12): states α, β, p, q, r and surface deflections. They are read off the
Jacobian :func:`sim.linearize.linearize` computes about a trim, with

* body-velocity columns turned into flow-angle columns at constant airspeed:
  ``(u, v, w) = Va (cos α cos β, sin β, sin α cos β)``, so ∂/∂α and ∂/∂β are
  combinations of the ∂/∂u, ∂/∂v, ∂/∂w columns (≈ Va ∂/∂w and Va ∂/∂v);
* flow-angle rows from ``α̇ = (u ẇ − w u̇)/(u² + w²)`` and
  ``β̇ = (Va² v̇ − v (u u̇ + v v̇ + w ẇ)) / (Va² √(u² + w²))``;
* moment rows: by default the moment derivative divided by that axis's own
  inertia, ``l_x = ∂L/∂x / Jx``, ``m_x = ∂M/∂x / Jy``, ``n_x = ∂N/∂x / Jz`` with
  ``∂(L, M, N) = J ∂(ṗ, q̇, ṙ)`` (the gyroscopic terms vanish at zero rates).
  This is the convention that reproduces the published reference values
  (e.g. ``m_α = q̄ S c Cmα / Jy``, ``l_β = q̄ S b Clβ / Jx``). With
  ``inertia_coupled=True`` the raw ``∂ṗ/∂x, ∂ṙ/∂x`` are returned instead, which
  carry Beard & McLain's Γ combinations of Jx, Jz and Jxz.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from sim.fixedwing.params import FixedWingParams
from sim.rigid_body import U, V, W

__all__ = ["DimensionalDerivatives", "aero_derivatives"]


@dataclass(frozen=True)
class DimensionalDerivatives:
    """Dimensional derivatives (SI: 1/s, 1/s², rad-based) at one trim.

    ``z_*``, ``y_*``: of α̇ and β̇; ``l_*``, ``m_*``, ``n_*``: of ṗ, q̇, ṙ.
    """

    airspeed: float
    dynamic_pressure: float
    z_alpha: float
    z_q: float
    z_delta_e: float
    m_alpha: float
    m_q: float
    m_delta_e: float
    y_beta: float
    l_beta: float
    l_p: float
    l_r: float
    l_delta_a: float
    l_delta_r: float
    n_beta: float
    n_p: float
    n_r: float
    n_delta_a: float
    n_delta_r: float

    def as_dict(self) -> dict[str, float]:
        """Every field by name."""
        return dataclasses.asdict(self)


def aero_derivatives(params: FixedWingParams | None = None, trim=None, *,
                     inertia_coupled: bool = False) -> DimensionalDerivatives:
    """Dimensional derivatives about ``trim`` from the numerical Jacobian.

    Parameters
    ----------
    params : FixedWingParams, optional
        Default: the Aerosonde set.
    trim : Trim, optional
        Operating point (still air); default :func:`trim_level` at 25 m/s, 100 m.
    inertia_coupled : bool
        Return raw angular-acceleration derivatives (Jxz coupling included)
        instead of moment derivatives over each axis's own inertia.

    Returns
    -------
    DimensionalDerivatives
    """
    # Imported here: the package's __init__ builds the airframe from this module's siblings.
    from sim.fixedwing import AIRFRAME
    from sim.fixedwing.trim import trim_level
    from sim.linearize import linearize

    params = FixedWingParams() if params is None else params
    if trim is None:
        trim = trim_level(params)
    lin = linearize(AIRFRAME, params, trim.state, trim.command)
    names = lin.state_names
    col = {n: i for i, n in enumerate(names)}
    a = lin.A

    u, v, w = trim.state[U], trim.state[V], trim.state[W]
    va = math.sqrt(u * u + v * v + w * w)
    alpha, beta = math.atan2(w, u), math.asin(v / va)
    # ∂(u, v, w)/∂α and ∂/∂β at constant airspeed.
    d_alpha = {"u": -va * math.sin(alpha) * math.cos(beta), "v": 0.0,
               "w": va * math.cos(alpha) * math.cos(beta)}
    d_beta = {"u": -va * math.cos(alpha) * math.sin(beta), "v": va * math.cos(beta),
              "w": -va * math.sin(alpha) * math.sin(beta)}

    def row(name):
        return a[col[name]]

    # Rows: α̇ and β̇ as combinations of u̇, v̇, ẇ (at trim u̇ = v̇ = ẇ = 0).
    uw2 = u * u + w * w
    alpha_row = (u * row("w") - w * row("u")) / uw2
    beta_row = (va * va * row("v") - v * (u * row("u") + v * row("v") + w * row("w"))) / (
        va * va * math.sqrt(uw2))
    if inertia_coupled:
        l_row, m_row, n_row = row("p"), row("q"), row("r")
    else:
        l_row = (params.jx * row("p") - params.jxz * row("r")) / params.jx
        m_row = row("q")
        n_row = (params.jz * row("r") - params.jxz * row("p")) / params.jz

    def by(rowvec, what):
        if what == "alpha":
            return float(sum(rowvec[col[k]] * d for k, d in d_alpha.items()))
        if what == "beta":
            return float(sum(rowvec[col[k]] * d for k, d in d_beta.items()))
        return float(rowvec[col[what]])

    return DimensionalDerivatives(
        airspeed=va,
        dynamic_pressure=0.5 * params.rho * va * va,
        z_alpha=by(alpha_row, "alpha"),
        z_q=by(alpha_row, "q"),
        z_delta_e=by(alpha_row, "delta_e"),
        m_alpha=by(m_row, "alpha"),
        m_q=by(m_row, "q"),
        m_delta_e=by(m_row, "delta_e"),
        y_beta=by(beta_row, "beta"),
        l_beta=by(l_row, "beta"),
        l_p=by(l_row, "p"),
        l_r=by(l_row, "r"),
        l_delta_a=by(l_row, "delta_a"),
        l_delta_r=by(l_row, "delta_r"),
        n_beta=by(n_row, "beta"),
        n_p=by(n_row, "p"),
        n_r=by(n_row, "r"),
        n_delta_a=by(n_row, "delta_a"),
        n_delta_r=by(n_row, "delta_r"),
    )
