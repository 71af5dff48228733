"""Chilali–Gahinet LMI regions for closed-loop pole placement.

A region D = {z : L + M z + Mᵀ z̄ ≺ 0} holds every eigenvalue of A iff some P ≻ 0 makes
L ⊗ P + M ⊗ (P A) + Mᵀ ⊗ (Aᵀ P) ≺ 0. Intersections of regions share P (conservative
but convex). Each region here also tests a list of poles directly (for verification).
"""

from dataclasses import dataclass

import numpy as np

from .errors import SynthesisError

__all__ = ["HalfPlane", "Disc", "Sector", "PoleRegion", "parse_region"]


@dataclass(frozen=True)
class HalfPlane:
    """Re(s) < −alpha (decay rate at least ``alpha`` 1/s)."""

    alpha: float

    def contains(self, poles, tol=1e-9):
        return np.asarray(poles).real < -self.alpha + tol

    def lmi(self, P, AP, cp):
        # 2α P + AP + APᵀ ≺ 0
        return 2.0 * self.alpha * P + AP + AP.T

    def describe(self):
        return f"Re(s) < -{self.alpha:g}"


@dataclass(frozen=True)
class Disc:
    """|s + center| < radius (disc of radius ``radius`` centred at −``center``)."""

    radius: float
    center: float = 0.0

    def contains(self, poles, tol=1e-9):
        return np.abs(np.asarray(poles) + self.center) < self.radius + tol

    def lmi(self, P, AP, cp):
        q, r = self.center, self.radius
        return cp.bmat([[-r * P, q * P + AP], [q * P + AP.T, -r * P]])

    def describe(self):
        return f"|s + {self.center:g}| < {self.radius:g}"


@dataclass(frozen=True)
class Sector:
    """|arg(−s)| < theta: damping ratio ζ > cos(theta) (theta in rad)."""

    theta: float

    def contains(self, poles, tol=1e-9):
        p = np.asarray(poles)
        return (np.sin(self.theta) * (-p.real) - np.cos(self.theta) * np.abs(p.imag)) > -tol

    def lmi(self, P, AP, cp):
        s, c = np.sin(self.theta), np.cos(self.theta)
        return cp.bmat([[s * (AP + AP.T), c * (AP - AP.T)], [c * (AP.T - AP), s * (AP + AP.T)]])

    def describe(self):
        return f"damping > {np.cos(self.theta):.3g} (sector {np.degrees(self.theta):.4g} deg)"


@dataclass(frozen=True)
class PoleRegion:
    """Intersection of half-planes, discs and sectors.

    Parameters
    ----------
    parts : tuple
        `HalfPlane`, `Disc` and `Sector` instances.
    """

    parts: tuple = ()

    def __post_init__(self):
        for part in self.parts:
            if isinstance(part, HalfPlane) and not np.isfinite(part.alpha):
                raise SynthesisError("half-plane alpha must be finite")
            if isinstance(part, Disc) and (not part.radius > 0 or not np.isfinite(part.radius)):
                raise SynthesisError(f"disc radius must be positive and finite, got {part.radius}")
            if isinstance(part, Sector) and not (0.0 < part.theta < np.pi / 2):
                raise SynthesisError(f"sector angle must be in (0, 90) degrees, got {np.degrees(part.theta):g}")

    def contains(self, poles, tol=1e-9):
        """Boolean array: which poles lie in every part."""
        poles = np.atleast_1d(np.asarray(poles, dtype=complex))
        ok = np.ones(poles.shape, dtype=bool)
        for part in self.parts:
            ok &= part.contains(poles, tol)
        return ok

    def describe(self):
        return " and ".join(p.describe() for p in self.parts) or "open left half-plane"


def parse_region(text):
    """Parse ``"halfplane:0.05,disc:100,sector:60"`` (disc ``radius[@center]``, sector in degrees).

    Returns
    -------
    PoleRegion
    """
    parts = []
    if not text:
        return PoleRegion(())
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        kind, _, value = item.partition(":")
        kind = kind.strip().lower()
        try:
            if kind in ("halfplane", "alpha", "hp"):
                parts.append(HalfPlane(float(value)))
            elif kind == "disc":
                r, _, c = value.partition("@")
                parts.append(Disc(float(r), float(c) if c else 0.0))
            elif kind == "sector":
                parts.append(Sector(np.radians(float(value))))
            else:
                raise SynthesisError(f"unknown region part {kind!r} (use halfplane:, disc:, sector:)")
        except ValueError as exc:
            if isinstance(exc, SynthesisError):
                raise
            raise SynthesisError(f"bad region part {item!r}: {exc}") from None
    return PoleRegion(tuple(parts))
