"""Fixed-wing airframe: reference derivatives, trim, modes, actuators, bad input."""

import dataclasses
import math

import numpy as np
import pytest

from sim.airframe import get_airframe
from sim.errors import SimConfigError
from sim.fixedwing import (
    AIRFRAME, FixedWingParams, aero_derivatives, ground_state, pack, trim_level, trim_turn,
)
from sim.fixedwing.model import DELTA_A, DELTA_E, DELTA_R, DELTA_T, derivative
from sim.linearize import linearize
from sim.rigid_body import GRAVITY, PD, PN, QW, QZ, U, V, W
from sim.rotations import quat_to_dcm, quat_to_euler
from sim.vehicle import Vehicle

pytestmark = pytest.mark.timeout(60)

# Seed paper eq. 12 derivatives for the Aerosonde at 25 m/s (fixedwing-notes.md).
REFERENCE = {
    "z_alpha": -4.45, "m_alpha": -99.9, "m_q": -5.29, "m_delta_e": -36.1,
    "l_beta": -99.5, "l_p": -22.6, "l_r": 11.1, "l_delta_a": 130.0,
    "n_beta": 26.2, "n_r": -1.97, "n_delta_r": -24.8,
}
STEADY = np.r_[U:W + 1, 10:17]  # body accelerations, angular accelerations, actuator rates


@pytest.fixture(scope="module")
def trim25():
    return trim_level(FixedWingParams(), airspeed=25.0, altitude=100.0)


def test_registry_returns_this_airframe():
    assert get_airframe("plane") is AIRFRAME
    assert AIRFRAME.n_states == 17 and AIRFRAME.n_inputs == 4
    assert AIRFRAME.input_limits[0] == (-0.6, 0.6)
    assert AIRFRAME.input_limits[3] == (0.0, 1.0)


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_linearisation_reproduces_reference_derivatives(trim25, name):
    derivs = aero_derivatives(FixedWingParams(), trim25)
    assert derivs.dynamic_pressure == pytest.approx(396.0, rel=0.01)
    assert getattr(derivs, name) == pytest.approx(REFERENCE[name], rel=0.05)


def test_inertia_coupled_derivatives_follow_the_gamma_combinations(trim25):
    p = FixedWingParams()
    coupled = aero_derivatives(p, trim25, inertia_coupled=True)
    plain = aero_derivatives(p, trim25)
    gamma = p.jx * p.jz - p.jxz ** 2
    # ṗ_β = (Jz L_β + Jxz N_β)/Γ with L_β = Jx l_β, N_β = Jz n_β.
    expected = (p.jz * p.jx * plain.l_beta + p.jxz * p.jz * plain.n_beta) / gamma
    assert coupled.l_beta == pytest.approx(expected, rel=1e-6)
    assert coupled.m_alpha == pytest.approx(plain.m_alpha, rel=1e-12)


@pytest.mark.parametrize("airspeed", [25.0, 30.0])
def test_level_trim_residual_is_tiny(airspeed):
    trim = trim_level(FixedWingParams(), airspeed=airspeed, altitude=100.0)
    xdot = derivative(trim.state, trim.command, pack(FixedWingParams()), np.zeros(6))
    assert np.max(np.abs(xdot[STEADY])) < 1e-6
    assert abs(xdot[PD]) < 1e-6 and xdot[PN] == pytest.approx(airspeed)
    assert trim.state[PD] == -100.0
    assert 0.2 < trim.command[3] < 0.9  # mid throttle
    assert abs(trim.command[0]) < 0.6
    assert trim.command[1] == trim.command[2] == 0.0


def test_faster_trim_needs_less_incidence_and_more_throttle():
    slow = trim_level(airspeed=25.0)
    fast = trim_level(airspeed=30.0)
    assert fast.alpha < slow.alpha
    assert fast.command[3] > slow.command[3]


def test_climbing_trim_flies_its_flight_path():
    gamma = math.radians(3.0)
    trim = trim_level(airspeed=25.0, flight_path=gamma)
    xdot = derivative(trim.state, trim.command, pack(FixedWingParams()), np.zeros(6))
    assert trim.residual < 1e-6
    assert -xdot[PD] == pytest.approx(25.0 * math.sin(gamma), rel=1e-6)


def test_coordinated_turn_trim():
    rate = 0.2
    trim = trim_turn(airspeed=25.0, turn_rate=rate)
    assert trim.residual < 1e-6
    # Bank of a coordinated turn: tan φ ≈ V ψ̇ / g (small α, β).
    assert trim.roll == pytest.approx(math.atan(25.0 * rate / GRAVITY), rel=0.03)
    v = Vehicle(AIRFRAME, state=trim.state)
    for _ in range(400):  # 1 s
        v.step(trim.command)
    heading = quat_to_euler(np.ascontiguousarray(v.state[QW:QZ + 1]))[2]
    assert heading == pytest.approx(rate * 1.0, rel=0.02)
    assert abs(v.state[PD] - trim.state[PD]) < 0.05


def test_modes_are_stable_with_sane_frequencies(trim25):
    lin = linearize(AIRFRAME, FixedWingParams(), trim25.state, trim25.command)
    lon = np.linalg.eigvals(lin.select(["u", "w", "q", "pitch"]).A)
    osc = sorted((ev for ev in lon if ev.imag > 0), key=abs)
    assert len(osc) == 2
    phugoid, short = osc
    assert short.real < 0 and 2.0 < abs(short) < 30.0
    assert 0.2 < -short.real / abs(short) < 1.0  # damped, not overdamped
    assert phugoid.real < 0 and 0.1 < abs(phugoid) < 1.5
    # Phugoid frequency near Lanchester's √2 g / V.
    assert abs(phugoid) == pytest.approx(math.sqrt(2) * GRAVITY / 25.0, rel=0.3)
    lat = np.linalg.eigvals(lin.select(["v", "p", "r", "roll"]).A)
    dutch = [ev for ev in lat if ev.imag > 0]
    assert len(dutch) == 1 and dutch[0].real < 0 and 1.0 < abs(dutch[0]) < 15.0
    real = sorted(ev.real for ev in lat if ev.imag == 0)
    roll_mode, spiral = real[0], real[-1]
    assert roll_mode < -5.0  # fast roll subsidence
    assert abs(spiral) < 0.5  # spiral is slow (either sign is acceptable)


def test_open_loop_trim_holds_altitude(trim25):
    v = Vehicle(AIRFRAME, state=trim25.state)
    heights = []
    for _ in range(int(5.0 / v.dt)):
        v.step(trim25.command)
        heights.append(-v.state[PD])
    assert np.ptp(heights) < 0.1
    assert abs(heights[-1] - 100.0) < 0.1
    assert np.linalg.norm(v.state[U:W + 1]) == pytest.approx(25.0, abs=0.01)


def test_default_vehicle_starts_trimmed_airborne():
    v = Vehicle(AIRFRAME)
    assert v.state[PD] == pytest.approx(-100.0)
    assert np.linalg.norm(v.state[U:W + 1]) == pytest.approx(25.0)
    command = np.array([v.state[DELTA_E], 0.0, 0.0, v.state[DELTA_T]])
    for _ in range(800):
        v.step(command)
    assert abs(v.state[PD] + 100.0) < 0.1


def test_steady_wind_only_moves_the_air(trim25):
    # The same air-relative velocity in a steady wind gives the same accelerations.
    packed = pack(FixedWingParams())
    wind = np.array([6.0, -3.0, 0.5, 0.0, 0.0, 0.0])
    x = trim25.state.copy()
    rot = quat_to_dcm(np.ascontiguousarray(x[QW:QZ + 1]))
    x[U:W + 1] += rot.T @ wind[:3]
    xdot = derivative(x, trim25.command, packed, wind)
    assert np.max(np.abs(xdot[STEADY])) < 1e-9
    # A body-axis gust on w changes the incidence and so the heave acceleration.
    gust = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 2.0])
    assert derivative(trim25.state, trim25.command, packed, gust)[W] > 1.0


@pytest.mark.parametrize("index,command,lo,hi", [
    (0, 2.0, 0.59, 0.6), (0, -2.0, -0.6, -0.59),
    (1, 3.0, 0.49, 0.5), (2, -3.0, -0.5, -0.49),
    (3, 5.0, 0.99, 1.0), (3, -1.0, 0.0, 0.01),
])
def test_actuators_enforce_their_limits(trim25, index, command, lo, hi):
    state_index = (DELTA_E, DELTA_A, DELTA_R, DELTA_T)[index]
    u = trim25.command.copy()
    u[index] = command
    v = Vehicle(AIRFRAME, state=trim25.state)
    seen = []
    for _ in range(int(1.0 / v.dt)):
        v.step(u)
        seen.append(v.state[state_index])
    assert lo <= seen[-1] <= hi
    assert min(seen) >= min(lo, trim25.state[state_index]) - 1e-12
    assert max(seen) <= max(hi, trim25.state[state_index]) + 1e-12


def test_actuator_rate_limit(trim25):
    p = FixedWingParams()
    v = Vehicle(AIRFRAME, state=trim25.state)
    u = trim25.command.copy()
    u[0] = 0.6
    previous = v.state[DELTA_E]
    for _ in range(20):
        v.step(u)
        assert v.state[DELTA_E] - previous <= p.rate_elevator * v.dt + 1e-12
        previous = v.state[DELTA_E]


def test_plane_rests_on_its_gear_and_can_take_off():
    x = ground_state()
    v = Vehicle(AIRFRAME, state=x)
    for _ in range(400):
        v.step(np.zeros(4))
    assert np.max(np.abs(v.state - x)) < 1e-6
    for _ in range(int(6.0 / v.dt)):
        v.step([0.0, 0.0, 0.0, 1.0])
    assert v.state[U] > 15.0  # accelerating down the runway
    assert abs(v.state[1]) < 1e-6 and abs(v.state[V]) < 1e-6  # and straight
    for _ in range(int(6.0 / v.dt)):
        v.step([-0.15, 0.0, 0.0, 1.0])
    assert -v.state[PD] > 5.0  # airborne


@pytest.mark.parametrize("field,value", [
    ("mass", float("nan")), ("jy", float("inf")), ("c_m_alpha", float("nan")),
    ("mass", -1.0), ("max_elevator", 3.0), ("oswald", 1.5), ("tau_throttle", 0.0),
    ("span", "wide"),
])
def test_bad_parameters_are_named(field, value):
    params = dataclasses.replace(FixedWingParams(), **{field: value})
    with pytest.raises(SimConfigError, match=field):
        pack(params)
    with pytest.raises(SimConfigError, match=field):
        Vehicle(AIRFRAME, params=params)


def test_singular_inertia_is_named():
    with pytest.raises(SimConfigError, match="jxz"):
        pack(FixedWingParams(jxz=1.3))


@pytest.mark.parametrize("airspeed", [5.0, -1.0, float("nan")])
def test_impossible_trim_is_named(airspeed):
    with pytest.raises(SimConfigError, match="airspeed"):
        trim_level(airspeed=airspeed)
