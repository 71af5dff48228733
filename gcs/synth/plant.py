"""Generalised plant for the SISO tracking problem with S / T / KS weights.

Signals (negative-feedback loop, controller u = K e as in python-control's mixsyn):

    v  = u + ρ d            plant input (d: optional input disturbance, gain ρ)
    yp = P v                plant output
    e  = r − yp             tracking error, the controller's measurement
    z1 = W1 e               → W1 S   from r
    z2 = W2 yp              → W2 T   from r
    z3 = W3 u               → W3 KS  from r

Exogenous inputs w = [r] (or [r, d] when ρ ≠ 0), regulated outputs z = [z1, z2, z3]
(absent weights are left out), measurement y = e, control u. The input-disturbance
channel adds P S to the closed loop, which stops the optimiser from cancelling lightly
damped stable plant poles (the classical S/KS/T pitfall).
"""

from dataclasses import dataclass

import numpy as np
import control as ct

from ._lti import as_ss, siso_check
from .errors import SynthesisError
from .weights import check_weight

__all__ = ["GeneralizedPlant", "MixedPlant", "tracking_plant", "mixed_plant"]


@dataclass(frozen=True)
class GeneralizedPlant:
    """A generalised plant and the bookkeeping needed to interpret it.

    Attributes
    ----------
    P : control.StateSpace
        Inputs [w..., u], outputs [z..., y].
    nw, nz : int
        Number of exogenous inputs and regulated outputs.
    nmeas, ncon : int
        Number of measurements and controls (1 and 1 here).
    z_names, w_names : tuple of str
        Names of the regulated outputs (``"W1S"``, ``"W2T"``, ``"W3KS"``) and inputs.
    plant : control.StateSpace
        The physical plant.
    weights : dict
        ``"W1"``, ``"W2"``, ``"W3"`` (None when absent) and ``"rho"``.
    """

    P: ct.StateSpace
    nw: int
    nz: int
    nmeas: int
    ncon: int
    z_names: tuple
    w_names: tuple
    plant: ct.StateSpace
    weights: dict


def _assemble(Gp, ws):
    """Full interconnection: inputs [r, d, n, u], outputs [z1, z2, z3 (present ones), yp, y].

    d enters the plant input with unit gain, n the measurement (y = r − yp − n) with
    unit gain; callers scale the columns they use.
    """
    keys = [k for k in ("W1", "W2", "W3") if ws[k] is not None]
    blocks = [Gp] + [ws[k] for k in keys]
    n = sum(b.nstates for b in blocks)
    nin = 4
    ir, id_, in_, iu = 0, 1, 2, 3
    offs, o = {}, 0
    for key, blk in zip(["P"] + keys, blocks):
        offs[key] = o
        o += blk.nstates
    A = np.zeros((n, n))
    B = np.zeros((n, nin))

    def drive(key, blk, in_c, in_d):
        # state equation of one block driven by a signal (rows over state and inputs)
        sl = slice(offs[key], offs[key] + blk.nstates)
        A[sl, sl] += blk.A
        A[sl, :] += blk.B @ in_c
        B[sl, :] += blk.B @ in_d
        out_c = blk.D @ in_c
        out_c[:, sl] += blk.C
        return out_c, blk.D @ in_d

    v_c, v_d = np.zeros((1, n)), np.zeros((1, nin))
    v_d[0, iu] = 1.0
    v_d[0, id_] = 1.0
    yp_c, yp_d = drive("P", Gp, v_c, v_d)
    e_c, e_d = -yp_c, -yp_d.copy()
    e_d[0, ir] += 1.0
    sources = {"W1": (e_c, e_d, "W1S"), "W2": (yp_c, yp_d, "W2T"),
               "W3": (np.zeros((1, n)), np.eye(1, nin, iu), "W3KS")}
    rows, names = [], []
    for key in keys:
        in_c, in_d, label = sources[key]
        rows.append(drive(key, ws[key], in_c, in_d))
        names.append(label)
    y_c, y_d = e_c, e_d.copy()
    y_d[0, in_] -= 1.0
    C = np.vstack([r[0] for r in rows] + [yp_c, y_c])
    D = np.vstack([r[1] for r in rows] + [yp_d, y_d])
    return A, B, C, D, tuple(names)


def _weights(plant, W1, W2, W3):
    siso_check(plant, "plant")
    if ct.isdtime(plant, strict=True):
        raise SynthesisError("plant must be continuous-time for synthesis "
                             "(discretise the controller afterwards)")
    Gp = as_ss(plant, "plant")
    if W1 is None and W2 is None and W3 is None:
        raise SynthesisError("at least one weight (W1, W2 or W3) is needed")
    ws = {}
    for name, W in (("W1", W1), ("W2", W2), ("W3", W3)):
        if W is None:
            ws[name] = None
            continue
        if np.isscalar(W):
            W = ct.tf([float(W)], [1.0])
        ws[name] = as_ss(check_weight(W, name, allow_nonminimum_phase=True), name)
    return Gp, ws


def tracking_plant(plant, W1=None, W2=None, W3=None, rho=0.0):
    """Build the S/T/KS generalised plant (see module docstring).

    Parameters
    ----------
    plant : LTI
        SISO continuous plant (proper).
    W1, W2, W3 : LTI or float, optional
        Weights on S (error), T (plant output) and KS (control). Stable and proper.
    rho : float
        Input-disturbance gain (0 leaves the channel out).

    Returns
    -------
    GeneralizedPlant
    """
    Gp, ws = _weights(plant, W1, W2, W3)
    rho = float(rho)
    A, B, C, D, names = _assemble(Gp, ws)
    nz = len(names)
    cols = [0, 1, 3] if rho != 0.0 else [0, 3]
    scale = np.array([1.0, rho, 1.0]) if rho != 0.0 else np.array([1.0, 1.0])
    rows = list(range(nz)) + [nz + 1]
    P = ct.ss(A, B[:, cols] * scale, C[rows], D[np.ix_(rows, cols)] * scale)
    nw = len(cols) - 1
    w_names = ("r", "d") if nw == 2 else ("r",)
    return GeneralizedPlant(P=P, nw=nw, nz=nz, nmeas=1, ncon=1, z_names=names,
                            w_names=w_names, plant=Gp, weights={**ws, "rho": rho})


@dataclass(frozen=True)
class MixedPlant:
    """Two-channel plant for mixed H2/H∞ synthesis (shared state).

    ẋ = A x + Bi wi + B2w w2 + Bu u;  zi = Ci x + Dii wi + Diu u (H∞ channel);
    z2 = C2 x + D2w w2 + D2u u (H2 channel); y = Cy x + Dyi wi + Dy2 w2.

    Attributes
    ----------
    hinf : GeneralizedPlant
        The H∞ channel alone (the same plant `tracking_plant` builds).
    A, Bi, B2w, Bu, Ci, Dii, Diu, C2, D2w, D2u, Cy, Dyi, Dy2, Dyu : ndarray
    h2_w_names, h2_z_names : tuple of str
    """

    hinf: GeneralizedPlant
    A: np.ndarray
    Bi: np.ndarray
    B2w: np.ndarray
    Bu: np.ndarray
    Ci: np.ndarray
    Dii: np.ndarray
    Diu: np.ndarray
    C2: np.ndarray
    D2w: np.ndarray
    D2u: np.ndarray
    Cy: np.ndarray
    Dyi: np.ndarray
    Dy2: np.ndarray
    Dyu: np.ndarray
    h2_w_names: tuple
    h2_z_names: tuple

    def h2_system(self):
        """The H2 channel as a generalised plant [w2, u] → [z2, y] (control.StateSpace)."""
        B = np.hstack([self.B2w, self.Bu])
        C = np.vstack([self.C2, self.Cy])
        D = np.block([[self.D2w, self.D2u], [self.Dy2, self.Dyu]])
        return ct.ss(self.A, B, C, D)


def mixed_plant(plant, W1=None, W2=None, W3=None, rho=0.0, h2_disturbance=1.0,
                h2_noise=0.0, h2_output_weight=1.0):
    """Plant for mixed H2/H∞: the H∞ channel of `tracking_plant` plus an H2 channel.

    The H2 channel is w2 = [d, n] (input disturbance with gain ``h2_disturbance``,
    measurement noise with gain ``h2_noise``; zero gains drop the input) → z2 =
    ``h2_output_weight``·yp. It is strictly proper for a strictly proper plant, so its
    H2 norm is finite for any controller.

    Returns
    -------
    MixedPlant
    """
    Gp, ws = _weights(plant, W1, W2, W3)
    hinf = tracking_plant(plant, W1, W2, W3, rho)
    A, B, C, D, names = _assemble(Gp, ws)
    nz = len(names)
    ic = [0, 1] if rho != 0.0 else [0]
    isc = np.array([1.0, rho])[: len(ic)]
    i2 = [i for i, g in ((1, h2_disturbance), (2, h2_noise)) if g != 0.0]
    if not i2:
        raise SynthesisError("the H2 channel needs a nonzero h2_disturbance or h2_noise")
    s2 = np.array([{1: h2_disturbance, 2: h2_noise}[i] for i in i2], dtype=float)
    zi = list(range(nz))
    q = float(h2_output_weight)
    return MixedPlant(
        hinf=hinf, A=A, Bi=B[:, ic] * isc, B2w=B[:, i2] * s2, Bu=B[:, [3]],
        Ci=C[zi], Dii=D[np.ix_(zi, ic)] * isc, Diu=D[zi][:, [3]],
        C2=q * C[[nz]], D2w=q * D[np.ix_([nz], i2)] * s2, D2u=q * D[[nz]][:, [3]],
        Cy=C[[nz + 1]], Dyi=D[np.ix_([nz + 1], ic)] * isc, Dy2=D[np.ix_([nz + 1], i2)] * s2,
        Dyu=D[[nz + 1]][:, [3]],
        h2_w_names=tuple({1: "d", 2: "n"}[i] for i in i2), h2_z_names=("yp",))
