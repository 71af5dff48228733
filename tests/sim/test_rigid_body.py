"""Rigid-body core: free fall, torque-free rotation, integrator and vehicle stepping."""

import math

import numpy as np
import pytest
from numba import njit

from sim.errors import SimConfigError
from sim.integrate import rk4_step
from sim.rigid_body import GRAVITY, N_RIGID, P, PD, QW, R, U, W, rigid_body_derivative
from sim.rotations import euler_to_quat, quat_to_dcm, quat_to_euler

pytestmark = pytest.mark.timeout(60)

INERTIA = np.array([0.8244, 1.135, 1.759, 0.1204])  # Aerosonde Jx Jy Jz Jxz


@njit
def _free_body(x, u, p, wind, out):
    rigid_body_derivative(x, np.zeros(3), np.zeros(3), 1.0, p[0], p[1], p[2], p[3], out)


def _rest_state():
    x = np.zeros(N_RIGID)
    x[QW] = 1.0
    return x


def _kinetic_energy(x):
    jx, jy, jz, jxz = INERTIA
    j = np.array([[jx, 0, -jxz], [0, jy, 0], [-jxz, 0, jz]])
    w = x[P:R + 1]
    return 0.5 * w @ j @ w


def test_free_fall_matches_half_g_t_squared():
    x = _rest_state()
    dt, steps = 0.0025, 4000
    for _ in range(steps):
        x = rk4_step(_free_body, x, np.zeros(1), INERTIA, np.zeros(6), dt)
    t = dt * steps
    assert x[PD] == pytest.approx(0.5 * GRAVITY * t * t, rel=1e-9)
    assert x[W] == pytest.approx(GRAVITY * t, rel=1e-9)


def test_torque_free_rotation_keeps_unit_quaternion_and_energy():
    x = _rest_state()
    x[P:R + 1] = [0.3, 2.0, -0.7]  # near the intermediate axis: a tumbling, non-trivial motion
    e0 = _kinetic_energy(x)
    norms = []
    for _ in range(8000):
        x = rk4_step(_free_body, x, np.zeros(1), INERTIA, np.zeros(6), 0.0025)
        norms.append(np.linalg.norm(x[QW:QW + 4]))
    assert max(abs(n - 1.0) for n in norms) < 1e-12
    assert _kinetic_energy(x) == pytest.approx(e0, rel=1e-7)


def test_euler_quaternion_round_trip():
    for angles in [(0.1, -0.2, 0.3), (-1.0, 0.5, 3.0), (0.0, 1.2, -2.5)]:
        q = euler_to_quat(*angles)
        assert np.allclose(quat_to_euler(q), angles, atol=1e-12)
        dcm = quat_to_dcm(q)
        assert np.allclose(dcm @ dcm.T, np.eye(3), atol=1e-12)


def test_gravity_appears_in_body_axes_when_pitched():
    x = _rest_state()
    x[QW:QW + 4] = euler_to_quat(0.0, math.radians(30.0), 0.0)
    xdot = np.zeros(N_RIGID)
    _free_body(x, np.zeros(1), INERTIA, np.zeros(6), xdot)
    assert xdot[U] == pytest.approx(-GRAVITY * math.sin(math.radians(30.0)))
    assert xdot[W] == pytest.approx(GRAVITY * math.cos(math.radians(30.0)))
