"""Helicopter airframe: linearisation against the truth table, trim, servos, ground, bad input."""

import math

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import sim.helicopter as heli
from sim.airframe import get_airframe
from sim.errors import SimConfigError
from sim.integrate import rk4_step
from sim.linearize import linearize
from sim.rigid_body import GRAVITY, PD, QW, QZ
from sim.rotations import euler_to_quat, quat_to_euler
from sim.vehicle import Vehicle

pytestmark = pytest.mark.timeout(60)

STATES = ["u", "v", "w", "p", "q", "r", "roll", "pitch", "a_s", "b_s"]
# Eigenvalues of the notes' level-hover linear model without the gyro.
NOTES_EIGS = [-4.40 + 14.6j, -4.40 - 14.6j, -4.13 + 11.4j, -4.13 - 11.4j, -0.633, -0.606,
              -0.054 + 0.48j, -0.054 - 0.48j, 0.037 + 0.47j, 0.037 - 0.47j]
CYCLIC_RANGE = math.radians(8.0)  # notes: cyclic ±8° at stick ±1
TABLE = dict(Xu=-0.026, Yv=-0.026, Mu=0.41, Lv=-0.60, Lbs=224.7, Mas=152.7, tau_inv=1 / 0.117,
             Abs=1.64, Bas=-1.64, Zw=-0.633, Nv=0.575, Nr=-0.606, Zcol=-91.0, Nped=91.4,
             Alon=8.58 * CYCLIC_RANGE, Blat=8.58 * CYCLIC_RANGE,
             Alat=0.47 * CYCLIC_RANGE, Blon=-0.47 * CYCLIC_RANGE, Xas=-GRAVITY, Ybs=GRAVITY)


def _table_matrix(roll=0.0, thrust_over_mass=GRAVITY):
    """Linear model built straight from the notes' table, with the exact gravity and
    Euler-kinematics terms of a hover trimmed at ``roll`` (level in the notes)."""
    i = {n: k for k, n in enumerate(STATES)}
    a = np.zeros((10, 10))
    g, t = GRAVITY, TABLE
    a[i["u"], i["u"]] = t["Xu"]
    a[i["u"], i["pitch"]] = -g
    a[i["u"], i["a_s"]] = -thrust_over_mass
    a[i["v"], i["v"]] = t["Yv"]
    a[i["v"], i["roll"]] = g * math.cos(roll)
    a[i["v"], i["b_s"]] = thrust_over_mass
    a[i["w"], i["w"]] = t["Zw"]
    a[i["w"], i["roll"]] = -g * math.sin(roll)
    a[i["p"], i["v"]] = t["Lv"]
    a[i["p"], i["b_s"]] = t["Lbs"]
    a[i["q"], i["u"]] = t["Mu"]
    a[i["q"], i["a_s"]] = t["Mas"]
    a[i["r"], i["v"]] = t["Nv"]
    a[i["r"], i["r"]] = t["Nr"]
    a[i["roll"], i["p"]] = 1.0
    a[i["pitch"], i["q"]] = math.cos(roll)
    a[i["pitch"], i["r"]] = -math.sin(roll)
    a[i["a_s"], i["q"]] = -1.0
    a[i["a_s"], i["a_s"]] = -t["tau_inv"]
    a[i["a_s"], i["b_s"]] = t["Abs"]
    a[i["b_s"], i["p"]] = -1.0
    a[i["b_s"], i["b_s"]] = -t["tau_inv"]
    a[i["b_s"], i["a_s"]] = t["Bas"]
    return a


# The notes print the slow eigenvalues to three decimals (−0.054, +0.037, −0.633,
# −0.606), so each printed real part is only known to ±0.0005 1/s. A 2 % band on a
# real part of 0.037 is 0.0007, barely above that rounding: the real-part check gets
# this floor so it tests the model, not the notes' last digit.
PRINTED_REAL_ROUNDING = 0.0005


def _assert_eigs_match(measured, reference, rel, real_floor=PRINTED_REAL_ROUNDING):
    """Pair eigenvalues one to one (least total distance); each pair must agree within
    ``rel`` of |λref| and, separately, in its real part within ``rel`` of |Re λref| plus
    ``real_floor``: a distance check on |λ| alone would let a small real part (the
    damping of the slow modes) be 18 % off."""
    measured, reference = np.asarray(measured), np.asarray(reference)
    assert measured.shape == reference.shape, (measured, reference)
    cost = np.abs(measured[:, None] - reference[None, :])
    rows, cols = linear_sum_assignment(cost)
    for r, c in zip(rows, cols):
        got, ref = measured[r], reference[c]
        assert abs(got - ref) <= rel * abs(ref), (got, ref)
        assert abs(got.real - ref.real) <= rel * abs(ref.real) + real_floor, ("real part", got, ref)


@pytest.fixture(scope="module")
def no_gyro():
    params = heli.HelicopterParams(yaw_gyro=0.0)
    trim = heli.trim_hover(params)
    return params, trim, linearize(heli.AIRFRAME, params, trim.state, trim.command)


def test_registry_returns_the_helicopter():
    airframe = get_airframe("heli")
    assert airframe is heli.AIRFRAME
    assert airframe.n_states == heli.N_STATES == 24 and airframe.n_inputs == 4
    assert airframe.state_names[heli.A_S] == "a_s" and airframe.state_names[heli.SERVO_PED] == "servo_ped"
    x0 = airframe.initial_state(airframe.default_params())
    assert x0[PD] == 0.0 and np.array_equal(x0[QW:QZ + 1], [1, 0, 0, 0])


def test_reference_table_has_the_notes_eigenvalues():
    _assert_eigs_match(np.linalg.eigvals(_table_matrix()), NOTES_EIGS, rel=0.015)


def test_level_hover_jacobian_reproduces_the_notes_eigenvalues(no_gyro):
    """The notes' eigenvalues within 2 % (and their real parts within 2 %), from the
    Jacobian at the hover trim's velocities, rates, flapping, servos and commands but at a
    level attitude (roll and pitch zero).

    Why level: the eigenvalues in helicopter-notes.md ("A truth model for the
    simulator") are those of the linear model of its "Model structure (4.2)" section,
    which is linearised about a level attitude: gravity enters as ``u̇ = … − g θ`` and
    ``v̇ = … + g φ`` with unit coefficients and not at all in ``ẇ``, and the Euler
    kinematics are ``θ̇ = q``. About the true trim's 2.6° roll the same
    linearisation has ``g cos φ0 φ``, ``−g sin φ0 φ`` in ``ẇ`` and ``θ̇ = q cos φ0 −
    r sin φ0``, terms the notes' model does not have; the nearly degenerate slow modes
    move 21–31 % in |λ| with them (checked against the table plus those terms in
    ``test_trimmed_hover_is_the_table_plus_rigid_body_kinematics``). So the level
    attitude is the notes' linearisation point and the like-for-like comparison.
    """
    params, trim, _ = no_gyro
    x = trim.state.copy()
    x[QW:QZ + 1] = euler_to_quat(0.0, 0.0, 0.0)
    model = linearize(heli.AIRFRAME, params, x, trim.command).select(STATES)
    _assert_eigs_match(np.linalg.eigvals(model.A), NOTES_EIGS, rel=0.02)


def test_trimmed_hover_is_the_table_plus_rigid_body_kinematics(no_gyro):
    # At the true (rolled) trim, the only additions to the table are gravity and
    # Euler-rate terms of the 2.6° roll; the nearly degenerate slow modes are very
    # sensitive to them (they move by up to 0.15 rad/s), so compare like with like.
    params, trim, lm = no_gyro
    a_ref = _table_matrix(trim.roll, GRAVITY * math.cos(trim.roll))
    measured = np.linalg.eigvals(lm.select(STATES).A)
    _assert_eigs_match(measured, np.linalg.eigvals(a_ref), rel=0.02)
    # The fast rotor-body modes and heave are insensitive: they match the notes directly.
    fast = [e for e in measured if abs(e) > 5.0 or abs(e + 0.633) < 0.02]
    _assert_eigs_match(fast, [e for e in NOTES_EIGS if abs(e) > 5.0] + [-0.633], rel=0.02)


def test_hover_derivatives_match_the_table(no_gyro):
    params, _, lm = no_gyro
    half_col = 0.5 * (params.collective_max - params.collective_min)
    got = dict(
        Xu=lm.entry("u", "u"), Yv=lm.entry("v", "v"), Mu=lm.entry("q", "u"), Lv=lm.entry("p", "v"),
        Lbs=lm.entry("p", "b_s"), Mas=lm.entry("q", "a_s"), Abs=lm.entry("a_s", "b_s"),
        Bas=lm.entry("b_s", "a_s"), Zw=lm.entry("w", "w"), Nv=lm.entry("r", "v"), Nr=lm.entry("r", "r"),
        Zcol=lm.entry("w", "servo_col") / half_col,
        Nped=lm.entry("r", "servo_ped") / params.tail_pitch_max,
        Alon=lm.entry("a_s", "servo_lon"), Blat=lm.entry("b_s", "servo_lat"),
        Alat=lm.entry("a_s", "servo_lat"), Blon=lm.entry("b_s", "servo_lon"),
        Xas=lm.entry("u", "a_s"), Ybs=lm.entry("v", "b_s"),
    )
    for name in ("a_s", "b_s"):
        assert lm.entry(name, name) == pytest.approx(-TABLE["tau_inv"], rel=0.02)
    for name, value in got.items():
        assert value == pytest.approx(TABLE[name], rel=0.02), name
    # Terms the table has as zero stay zero.
    for row, col in [("p", "u"), ("q", "v"), ("p", "a_s"), ("q", "b_s"), ("w", "r")]:
        assert abs(lm.entry(row, col)) < 1e-6, (row, col)


def test_yaw_gyro_gives_the_effective_yaw_derivatives():
    params = heli.HelicopterParams()
    trim = heli.trim_hover(params)
    lm = linearize(heli.AIRFRAME, params, trim.state, trim.command)
    assert lm.entry("r", "r") == pytest.approx(-7.9, rel=0.03)
    assert lm.entry("r", "r_fb") == pytest.approx(-18.3, rel=0.03)
    assert lm.entry("r_fb", "r") == pytest.approx(1.0)
    assert lm.entry("r_fb", "r_fb") == pytest.approx(-0.5)


def test_hover_trim_matches_the_derived_numbers():
    params = heli.HelicopterParams()
    trim = heli.trim_hover(params)
    assert trim.residual < 1e-6
    assert math.degrees(trim.collective_pitch) == pytest.approx(8.1, abs=0.2)
    assert math.degrees(trim.roll) == pytest.approx(2.6, abs=0.15)
    assert abs(trim.pitch) < 1e-3
    assert math.degrees(trim.tail_pitch) == pytest.approx(5.7, abs=0.3)
    d = heli.derived(params)
    assert d.hover_power == pytest.approx(650.0, rel=0.05)
    assert d.hover_tail_thrust == pytest.approx(3.9, rel=0.05)


@pytest.mark.parametrize("name", list(heli.FLIGHT_CONDITIONS))
def test_table_4_1_conditions_trim(name):
    trim = heli.trim_flight(condition=name)
    cond = heli.FLIGHT_CONDITIONS[name]
    assert trim.residual < 1e-6
    assert np.allclose(trim.state[3:6], cond.velocity_body)
    assert np.all(np.abs(trim.command) <= 1.0)
    xdot = heli.derivative(trim.state, trim.command, heli.pack(heli.HelicopterParams()), np.zeros(6))
    assert np.max(np.abs(xdot[3:6])) < 1e-6 and np.max(np.abs(xdot[10:13])) < 1e-6


def test_trim_in_wind_and_in_a_turn():
    wind = np.array([-3.0, 1.0, 0.0, 0.0, 0.0, 0.0])  # air moving south: a head wind
    trim = heli.trim_hover(wind=wind)
    assert trim.residual < 1e-6 and trim.pitch < -1e-3  # leans into the head wind
    turn = heli.trim_flight(velocity_body=(2.0, 0.0, 0.0), turn_rate=0.2)
    assert turn.residual < 1e-6


def test_trimmed_hover_holds_open_loop_for_a_second():
    trim = heli.trim_hover()
    vehicle = Vehicle(heli.AIRFRAME, state=trim.state)
    for _ in range(400):
        vehicle.step(trim.command)
    x = vehicle.state
    assert np.linalg.norm(x[:3] - trim.state[:3]) < 0.01
    assert np.linalg.norm(x[3:6]) < 0.01
    euler = quat_to_euler(np.ascontiguousarray(x[QW:QZ + 1]))
    assert abs(euler[0] - trim.roll) < 1e-3 and abs(euler[1] - trim.pitch) < 1e-3


def test_servos_follow_the_second_order_model_and_stop_at_the_limits():
    params = heli.HelicopterParams()
    lm = linearize(heli.AIRFRAME, params, heli.trim_hover(params).state, heli.trim_hover(params).command)
    servo = [f"servo_{n}" for n in heli.INPUT_NAMES] + [f"servo_{n}_rate" for n in heli.INPUT_NAMES]
    eig = np.linalg.eigvals(lm.select(servo).A)
    wn, zeta = params.servo_wn, params.servo_zeta
    assert np.allclose(np.abs(eig), wn) and np.allclose(-eig.real, zeta * wn)

    vehicle = Vehicle(heli.AIRFRAME, state=heli.trim_hover(params).state)
    worst = 0.0
    for k in range(200):
        command = [5.0, -5.0, 3.0, -3.0] if k < 100 else [-5.0, 5.0, -3.0, 3.0]
        x = vehicle.step(command)
        worst = max(worst, float(np.max(np.abs(heli.servo_positions(x)))))
    assert worst <= 1.0
    assert np.allclose(heli.servo_positions(x), [-1, 1, -1, 1], atol=0.02)


def test_stick_maps_to_blade_pitch():
    params = heli.HelicopterParams()
    assert heli.collective_pitch(params, -1.0) == pytest.approx(math.radians(-12.5))
    assert heli.collective_pitch(params, 1.0) == pytest.approx(math.radians(18.0))
    assert heli.collective_pitch(params, 7.0) == pytest.approx(math.radians(18.0))
    assert heli.tail_pitch(params, -1.0) == pytest.approx(math.radians(-20.0))


def test_rests_on_the_ground_then_takes_off_and_lands():
    vehicle = Vehicle(heli.AIRFRAME)
    for _ in range(400):
        vehicle.step([0.0, 0.0, -0.05, 0.0])
    assert 0.0 < vehicle.state[PD] < 0.02  # springs take the weight within a centimetre
    assert np.linalg.norm(vehicle.state[3:6]) < 0.01
    euler = quat_to_euler(np.ascontiguousarray(vehicle.state[QW:QZ + 1]))
    assert abs(euler[0]) < 0.01 and abs(euler[1]) < 0.01

    trim = heli.trim_hover()
    climb = trim.command + np.array([0.0, 0.0, 0.1, 0.0])
    for _ in range(400):
        vehicle.step(climb)
    assert vehicle.state[PD] < -0.3  # airborne after a second of extra collective

    dropped = trim.state.copy()
    dropped[PD] = -0.3
    vehicle = Vehicle(heli.AIRFRAME, state=dropped)
    low = trim.command - np.array([0.0, 0.0, 0.2, 0.0])
    for _ in range(1200):
        vehicle.step(low)
    assert 0.0 < vehicle.state[PD] < 0.03 and abs(vehicle.state[5]) < 0.01


def test_wind_acts_through_the_air_velocity():
    params = heli.HelicopterParams()
    packed = heli.pack(params)
    trim = heli.trim_hover(params)
    calm = heli.derivative(trim.state, trim.command, packed, np.zeros(6))
    head = heli.derivative(trim.state, trim.command, packed, np.array([-2.0, 0, 0, 0, 0, 0]))
    body = heli.derivative(trim.state, trim.command, packed, np.array([0, 0, 0, -2.0, 0, 0]))
    # A head wind (air moving south) drags the vehicle back and pitches the nose up (Mu > 0).
    assert head[3] < calm[3] - 0.01 and head[11] > calm[11] + 0.1
    assert np.allclose(head[3:13], body[3:13], atol=0.02)  # same effect, near-level attitude


def test_rk4_step_runs():
    trim = heli.trim_hover()
    x = rk4_step(heli.derivative_into, trim.state, trim.command, heli.pack(heli.HelicopterParams()),
                 np.zeros(6), 0.0025)
    assert np.all(np.isfinite(x)) and x.shape == (heli.N_STATES,)


@pytest.mark.parametrize("field, value", [
    ("mass", float("nan")), ("tau", -0.1), ("Zcol", float("inf")), ("servo_zeta", 0.0),
    ("collective_max", math.radians(-20.0)), ("yaw_gyro", 2.0), ("Zcol", -900.0),
])
def test_bad_parameters_are_named(field, value):
    params = heli.HelicopterParams(**{field: value})
    with pytest.raises(SimConfigError) as err:
        heli.pack(params)
    assert err.value.field == field
    with pytest.raises(SimConfigError, match=field):
        heli.trim_hover(params)


def test_bad_trim_arguments_are_named():
    with pytest.raises(SimConfigError, match="condition"):
        heli.trim_flight(condition="loop")
    with pytest.raises(SimConfigError, match="velocity_body"):
        heli.trim_flight(velocity_body=(1.0, float("nan"), 0.0))
    with pytest.raises(SimConfigError, match="condition"):
        heli.trim_flight()
