"""Shared fixtures: the seed paper's P0, W2hat, G_R and designs built from them.

Scaling: P0's DC gain is 0.197 and |u| <= 0.6, so P0's output cannot be metres (see
paper-notes.md). The step is scaled, h̄ = Λ·120 with Λ = 1/12000 (h̄ = 0.01), and the
error limit δ = 0.03 in the same units; W1 gets a low-frequency boost (x30 below
0.1 rad/s) so that the design has to track.
"""

import numpy as np
import control as ct
import pytest

from gcs.synth import (GateSpec, HalfPlane, Disc, PoleRegion, Sector, franchek_weights,
                       hinf_mixsyn, mixed_plant, mixed_h2hinf, reduce_controller)

KAPPA, HBAR, DELTA, DT = 0.6, 120.0 / 12000.0, 0.03, 0.01


@pytest.fixture(scope="session")
def paper():
    s = ct.tf("s")
    P0 = ct.tf([8, 22.16], [2, 51.2, 34.5, 112.5])
    # (s − 20) taken as printed: an all-pass factor (≈ 0.1 s delay), |W2hat| unaffected
    W2hat = ct.tf(np.polymul([0.25, 0.7033, 0.4688], [1, -20]),
                  np.polymul([0.002, 0.09, 1], [1, 20]))
    G_R = 1 / (s / 50 + 1) ** 2
    return {"P0": P0, "W2hat": W2hat, "G_R": G_R}


@pytest.fixture(scope="session")
def weights(paper):
    return franchek_weights(paper["P0"], paper["W2hat"], paper["G_R"], KAPPA, DELTA, HBAR,
                            low_frequency_boost=30.0, boost_corner=0.1)


@pytest.fixture(scope="session")
def region():
    return PoleRegion((HalfPlane(0.002), Disc(100.0), Sector(np.radians(84.0))))


@pytest.fixture(scope="session")
def hinf_design(paper, weights):
    return hinf_mixsyn(paper["P0"], weights.W1, weights.W2, 0.01, rho=1.0)


@pytest.fixture(scope="session")
def mixed_design(paper, weights, hinf_design, region):
    mp = mixed_plant(paper["P0"], weights.W1, weights.W2, 0.01, rho=1.0, h2_noise=0.1)
    return mixed_h2hinf(mp, hinf_design.gamma, region)


@pytest.fixture(scope="session")
def gate_spec(paper, weights):
    def make(region=None):
        return GateSpec(dt=DT, region=region, W1=weights.W1, W2=weights.W2,
                        W2hat=paper["W2hat"], G_R=paper["G_R"], kappa=KAPPA, hbar=HBAR,
                        delta=DELTA)
    return make


def reduced(K):
    return reduce_controller(K, max_pole=0.5 / DT).controller
