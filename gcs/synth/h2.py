"""H2 (LQG-type) synthesis of the tracking loop with python-control's `h2syn`.

`h2syn` silently ignores a nonzero D11, which would make the H2 norm infinite, so the
exogenous-to-regulated feedthrough is checked and refused here.
"""

from dataclasses import dataclass

import numpy as np
import control as ct

from ._lti import h2_norm, lft_lower
from .errors import SynthesisError
from .plant import GeneralizedPlant, _assemble, _weights

__all__ = ["H2Result", "h2_controller", "h2_tracking"]


@dataclass(frozen=True)
class H2Result:
    """An H2 design: controller (u = K e), verified closed-loop H2 norm, closed loop."""

    controller: ct.StateSpace
    h2_norm: float
    closed_loop: ct.StateSpace
    gplant: GeneralizedPlant


def h2_controller(gp):
    """H2-optimal controller of a generalised plant (strictly proper w → z required).

    Raises
    ------
    SynthesisError
        Nonzero D11, rank conditions violated, or a non-stabilising result.
    """
    P = gp.P
    D11 = P.D[:gp.nz, :gp.nw]
    if np.any(np.abs(D11) > 0):
        raise SynthesisError("H2 synthesis needs a strictly proper w -> z channel: D11 = "
                             f"{np.array2string(D11, precision=3)} is nonzero (h2syn would "
                             "ignore it); use strictly proper weights on those channels")
    D12 = P.D[:gp.nz, gp.nw:]
    D21 = P.D[gp.nz:, :gp.nw]
    if np.linalg.matrix_rank(D12) < gp.ncon:
        raise SynthesisError("D12 is not of full column rank: weight the control (W3 != 0)")
    if np.linalg.matrix_rank(D21) < gp.nmeas:
        raise SynthesisError("D21 is not of full row rank: add measurement noise")
    try:
        K = ct.h2syn(P, gp.nmeas, gp.ncon)
    except Exception as exc:   # slycot raises its own arithmetic errors
        raise SynthesisError(f"H2 synthesis failed: {str(exc).strip()}") from None
    return ct.ss(K)


def h2_tracking(plant, W1=None, W2=None, W3=1e-2, rho=1.0, noise=1e-2):
    """H2 design of the tracking loop: w = [r, d, n] → z = [W1 e, W2 yp, W3 u].

    Parameters
    ----------
    plant : LTI
        SISO continuous plant.
    W1, W2, W3 : LTI or float
        Weights; W1 and W2 must be strictly proper (or the plant strictly proper for
        W2) so that D11 = 0.
    rho, noise : float
        Input-disturbance and measurement-noise gains (noise > 0 makes D21 full rank).

    Returns
    -------
    H2Result
    """
    Gp, ws = _weights(plant, W1, W2, W3)
    A, B, C, D, names = _assemble(Gp, ws)
    nz = len(names)
    cols = [0] + ([1] if rho else []) + ([2] if noise else []) + [3]
    scale = np.array([1.0] + ([rho] if rho else []) + ([noise] if noise else []) + [1.0])
    rows = list(range(nz)) + [nz + 1]
    P = ct.ss(A, B[:, cols] * scale, C[rows], D[np.ix_(rows, cols)] * scale)
    gp = GeneralizedPlant(P=P, nw=len(cols) - 1, nz=nz, nmeas=1, ncon=1, z_names=names,
                          w_names=tuple(["r", "d", "n"][i] for i in cols[:-1]), plant=Gp,
                          weights={**ws, "rho": rho})
    K = h2_controller(gp)
    cl = lft_lower(P, K, 1, 1)
    norm = h2_norm(cl)
    if not np.isfinite(norm):
        raise SynthesisError("the H2 controller does not stabilise the generalised plant")
    return H2Result(controller=K, h2_norm=norm, closed_loop=cl, gplant=gp)
