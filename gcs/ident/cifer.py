"""The CIFER frequency-response fit cost and its fit points (Tischler & Remple).

For one response, over ``n_ω`` log-spaced points where γ² ≥ 0.6::

    J = (20/n_ω) Σ W_γ [W_g (|T_c| − |T|)²_dB + W_p (∠T_c − ∠T)²_deg]
    W_g = 1,  W_p = 0.01745,  W_γ = [1.58 (1 − exp(−γ²))]²

γ² is the coherence itself (not squared again). Phase differences are wrapped to
±180°. ``J ≤ 50`` means model and data are nearly indistinguishable, ``J_avg ≤ 100``
is the usual acceptance. The residual form (one entry per point and term, whose
sum of squares is J) is what the optimisers minimise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcs.ident.errors import LowCoherenceError
from gcs.ident.frequency import FrequencyResponse

__all__ = [
    "W_GAIN",
    "W_PHASE",
    "MIN_COHERENCE",
    "coherence_weight",
    "FitPoints",
    "select_fit_points",
    "cifer_residuals",
    "cifer_cost",
]

W_GAIN = 1.0
W_PHASE = 0.01745
MIN_COHERENCE = 0.6


def coherence_weight(coherence) -> np.ndarray:
    """W_γ = [1.58 (1 − e^(−γ²))]² with γ² the coherence."""
    g2 = np.asarray(coherence, dtype=float)
    return (1.58 * (1.0 - np.exp(-g2))) ** 2


@dataclass(frozen=True)
class FitPoints:
    """The points of one response a fit uses.

    Attributes
    ----------
    omega : ndarray
        rad/s.
    response : ndarray of complex
    coherence : ndarray
    weight : ndarray
        W_γ at each point.
    name : str
        ``"output/input"``.
    dropped : int
        Points of the requested n_ω dropped for γ² < threshold.
    """

    omega: np.ndarray
    response: np.ndarray
    coherence: np.ndarray
    weight: np.ndarray
    name: str
    dropped: int

    @property
    def n(self) -> int:
        """Number of points used."""
        return int(self.omega.size)


def select_fit_points(fr: FrequencyResponse, n_points: int = 20, band=None,
                      min_coherence: float = MIN_COHERENCE, min_points: int = 5) -> FitPoints:
    """Pick ``n_points`` log-spaced points of ``fr`` in ``band``, dropping low-coherence ones.

    Parameters
    ----------
    fr : FrequencyResponse
    n_points : int
        n_ω before dropping (CIFER uses 20).
    band : tuple of float, optional
        Fit band (rad/s); default the range where γ² ≥ ``min_coherence``.
    min_coherence : float
    min_points : int
        Fewer surviving points raise.

    Returns
    -------
    FitPoints

    Raises
    ------
    LowCoherenceError
        if fewer than ``min_points`` points reach the coherence threshold.
    """
    name = f"{fr.output_name}/{fr.input_name}"
    good = fr.good(min_coherence)
    if band is None:
        if not good.any():
            raise LowCoherenceError(f"{name}: no frequency reaches γ² ≥ {min_coherence} "
                                    f"(best {np.nanmax(fr.coherence, initial=0):.2f}); excite harder or longer")
        band = (fr.omega[good][0], fr.omega[good][-1])
    lo, hi = float(band[0]), float(band[1])
    targets = np.geomspace(max(lo, fr.omega[0]), min(hi, fr.omega[-1]), n_points)
    idx = np.unique(np.argmin(np.abs(np.log(fr.omega[None, :]) - np.log(targets[:, None])), axis=1))
    keep = idx[good[idx]]
    if keep.size < min_points:
        raise LowCoherenceError(
            f"{name}: only {keep.size} of {idx.size} fit points in {lo:.3g}…{hi:.3g} rad/s reach "
            f"γ² ≥ {min_coherence} (mean γ² {fr.mean_coherence((lo, hi)):.2f}); the model would be meaningless")
    return FitPoints(omega=fr.omega[keep], response=fr.response[keep], coherence=fr.coherence[keep],
                     weight=coherence_weight(fr.coherence[keep]), name=name, dropped=int(idx.size - keep.size))


def cifer_residuals(model_response, points: FitPoints) -> np.ndarray:
    """Residual vector whose sum of squares is the CIFER cost J of ``points``.

    Parameters
    ----------
    model_response : array of complex
        T_c at ``points.omega``.
    points : FitPoints

    Returns
    -------
    ndarray (2 n,)
        Gain terms (dB) then phase terms (deg), each scaled by √(20 W_γ W/n).
    """
    tc = np.asarray(model_response, dtype=complex)
    with np.errstate(divide="ignore"):
        gain = 20.0 * np.log10(np.maximum(np.abs(tc), 1e-300)) - 20.0 * np.log10(np.abs(points.response))
    phase = np.degrees(np.angle(tc / points.response))  # wrapped difference
    s = np.sqrt(20.0 / points.n * points.weight)
    return np.concatenate([s * np.sqrt(W_GAIN) * gain, s * np.sqrt(W_PHASE) * phase])


def cifer_cost(model_response, points: FitPoints) -> float:
    """CIFER cost J of a model response on ``points`` (see the module docstring)."""
    r = cifer_residuals(model_response, points)
    return float(r @ r)
