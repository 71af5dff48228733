"""Linear models ``ż = A z + B u, y = C z + D u`` of both airframes: shapes and names,
output Jacobians against hand derivations, direct feedthrough, sub-models, bad input."""

import math

import numpy as np
import pytest

import sim.helicopter as heli
from sim.errors import SimConfigError
from sim.fixedwing import AIRFRAME as PLANE
from sim.fixedwing import FixedWingParams, trim_level
from sim.linearize import (
    Output, available_outputs, default_outputs, euler_state_names, from_euler_state, linearize,
)
from sim.rigid_body import GRAVITY, QW, QZ, U, W
from sim.rotations import quat_to_dcm

pytestmark = pytest.mark.timeout(60)

SENSED = ("height", "vn", "ve", "vd", "ax", "ay", "az")
AIR_DATA = ("airspeed", "alpha", "beta", "gamma")


@pytest.fixture(scope="module")
def plane():
    params = FixedWingParams()
    trim = trim_level(params, airspeed=25.0, altitude=100.0)
    return params, trim, linearize(PLANE, params, trim.state, trim.command)


@pytest.fixture(scope="module")
def hover():
    params = heli.HelicopterParams()
    trim = heli.trim_hover(params)  # rolled 2.6°: the gravity and kinematic terms are not trivial
    return params, trim, linearize(heli.AIRFRAME, params, trim.state, trim.command)


@pytest.fixture(params=["heli", "plane"])
def either(request, plane, hover):
    airframe = heli.AIRFRAME if request.param == "heli" else PLANE
    return airframe, *(hover if request.param == "heli" else plane)


def _row(lm, entries):
    """A C row over ``lm``'s states with the given {state: value} entries, zero elsewhere."""
    row = np.zeros(len(lm.state_names))
    for name, value in entries.items():
        row[lm.state_names.index(name)] = value
    return row


def _c(lm, output):
    return lm.C[lm.output_names.index(output)]


def test_shapes_and_names(either):
    airframe, _, trim, lm = either
    states = euler_state_names(airframe)
    derived = SENSED + (AIR_DATA if airframe.name == "plane" else ())
    assert lm.output_names == default_outputs(airframe) == states + derived
    assert tuple(available_outputs(airframe)) == lm.output_names
    nz, nu, ny = airframe.n_states - 1, airframe.n_inputs, len(states) + len(derived)
    assert lm.A.shape == (nz, nz) and lm.B.shape == (nz, nu)
    assert lm.C.shape == (ny, nz) and lm.D.shape == (ny, nu) and lm.y0.shape == (ny,)
    assert lm.state_names == states and lm.input_names == airframe.input_names
    assert lm.output_entry("height", "pd") == -1.0
    assert lm.y0[lm.output_names.index("height")] == pytest.approx(-trim.state[2])


def test_every_state_output_is_a_unit_row(either):
    _, _, _, lm = either
    nz = len(lm.state_names)
    assert np.array_equal(lm.C[:nz], np.eye(nz))  # exact: the step is the one actually taken
    assert np.array_equal(lm.D[:nz], np.zeros((nz, lm.D.shape[1])))
    assert np.array_equal(lm.y0[:nz], lm.z0)


def test_outputs_leave_a_and_b_alone(plane):
    params, trim, lm = plane
    bare = linearize(PLANE, params, trim.state, trim.command, outputs=[])
    assert np.array_equal(bare.A, lm.A) and np.array_equal(bare.B, lm.B)
    assert bare.C.shape == (0, lm.A.shape[0]) and bare.D.shape == (0, lm.B.shape[1])


def test_plane_air_data_rows_match_the_hand_derivation(plane):
    _, trim, lm = plane
    u, v, w = trim.state[U:W + 1]
    va2, uw2 = u * u + v * v + w * w, u * u + w * w
    va = math.sqrt(va2)
    # Va = |(u, v, w)|, α = atan2(w, u), β = asin(v / Va) (no wind).
    expected = {
        "airspeed": {"u": u / va, "v": v / va, "w": w / va},
        "alpha": {"u": -w / uw2, "w": u / uw2},
        "beta": {"u": -u * v / (va2 * math.sqrt(uw2)), "v": math.sqrt(uw2) / va2,
                 "w": -w * v / (va2 * math.sqrt(uw2))},
    }
    for output, entries in expected.items():
        assert np.allclose(_c(lm, output), _row(lm, entries), rtol=0, atol=1e-8), output
    assert lm.y0[lm.output_names.index("airspeed")] == pytest.approx(25.0, rel=1e-12)
    assert lm.y0[lm.output_names.index("alpha")] == pytest.approx(trim.alpha, rel=1e-12)


def test_plane_flight_path_row_matches_the_hand_derivation(plane):
    # γ = atan2(−vd, vh); level (vd = 0): ∂γ = −∂vd / vh, with
    # vd = −u sθ + v sφ cθ + w cφ cθ.
    _, trim, lm = plane
    u, v, w = trim.state[U:W + 1]
    phi, theta = trim.roll, trim.pitch
    sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    vh = lm.y0[lm.output_names.index("vn")]
    d_vd = {"u": -st, "v": sp * ct, "w": cp * ct,
            "roll": (v * cp - w * sp) * ct, "pitch": -u * ct - (v * sp + w * cp) * st}
    expected = _row(lm, {k: -d / vh for k, d in d_vd.items()})
    assert np.allclose(_c(lm, "gamma"), expected, rtol=0, atol=1e-8)
    assert lm.output_entry("gamma", "pitch") == pytest.approx(1.0, rel=1e-6)  # γ = θ − α, level


def test_climbing_trim_has_its_flight_path_as_output():
    gamma = math.radians(3.0)
    trim = trim_level(airspeed=25.0, flight_path=gamma)
    lm = linearize(PLANE, FixedWingParams(), trim.state, trim.command, outputs=["gamma", "vd"])
    assert lm.y0[0] == pytest.approx(gamma, rel=1e-9)
    assert lm.y0[1] == pytest.approx(-25.0 * math.sin(gamma), rel=1e-9)


def test_ned_velocity_rows_are_the_attitude_rotation(hover):
    _, trim, lm = hover
    rot = quat_to_dcm(np.ascontiguousarray(trim.state[QW:QZ + 1]))
    got = np.array([[lm.output_entry(y, s) for s in ("u", "v", "w")] for y in ("vn", "ve", "vd")])
    assert np.allclose(got, rot, rtol=0, atol=1e-9)


def test_specific_force_is_the_acceleration_rows_plus_kinematics(either):
    # f = v̇ + ω × v − g·(−sθ, sφ cθ, cφ cθ): C(f) = A(u v w) + the Jacobian of the rest.
    _, _, _, lm = either
    z = dict(zip(lm.state_names, lm.z0))
    u, v, w, p, q, r = (z[k] for k in ("u", "v", "w", "p", "q", "r"))
    sp, cp = math.sin(z["roll"]), math.cos(z["roll"])
    st, ct = math.sin(z["pitch"]), math.cos(z["pitch"])
    g = GRAVITY
    kinematics = {
        "ax": {"q": w, "w": q, "r": -v, "v": -r, "pitch": g * ct},
        "ay": {"r": u, "u": r, "p": -w, "w": -p, "roll": -g * cp * ct, "pitch": g * sp * st},
        "az": {"p": v, "v": p, "q": -u, "u": -q, "roll": g * sp * ct, "pitch": g * cp * st},
    }
    for output, row in zip(("ax", "ay", "az"), ("u", "v", "w")):
        a_row = lm.A[lm.state_names.index(row)]
        assert np.allclose(_c(lm, output) - a_row, _row(lm, kinematics[output]), rtol=0, atol=1e-6), output
        d_row = lm.D[lm.output_names.index(output)]
        assert np.allclose(d_row, lm.B[lm.state_names.index(row)], rtol=0, atol=1e-9), output
    # At the trim nothing accelerates: the accelerometer reads ω × v − g in body axes.
    f = np.array([lm.y0[lm.output_names.index(k)] for k in ("ax", "ay", "az")])
    expected = np.cross([p, q, r], [u, v, w]) - g * np.array([-st, sp * ct, cp * ct])
    assert np.allclose(f, expected, rtol=0, atol=1e-6)


def test_plane_accelerometer_sees_the_elevator_only_through_its_actuator(plane):
    # Z force of the elevator: −q̄S (C_Dδe sin α + C_Lδe cos α), per unit mass.
    params, trim, lm = plane
    qbar_s = 0.5 * params.rho * 25.0 ** 2 * params.wing_area
    by_deflection = -qbar_s * (params.c_d_delta_e * math.sin(trim.alpha)
                               + params.c_l_delta_e * math.cos(trim.alpha)) / params.mass
    assert lm.output_entry("az", "delta_e") == pytest.approx(by_deflection, rel=1e-6)
    assert lm.output_entry("az", "elevator") == 0.0  # the command acts through the lag: D = 0


def test_a_users_output_with_direct_feedthrough(hover):
    params, trim, lm = hover
    col, servo_col = heli.INPUT_NAMES.index("col"), lm.state_names.index("servo_col")
    custom = [
        Output("col_error", lambda pt: pt.u[col] - pt.z[servo_col], "command − servo position"),
        Output("mix", lambda pt: pt.u[col] ** 2 + math.sin(pt.z[6])),
    ]
    got = linearize(heli.AIRFRAME, params, trim.state, trim.command, outputs=custom + ["height"])
    assert got.output_names == ("col_error", "mix", "height")
    assert np.allclose(got.C[0], _row(lm, {"servo_col": -1.0}), rtol=0, atol=1e-12)
    assert np.allclose(got.D[0], np.eye(4)[col], rtol=0, atol=1e-12)
    assert got.C[1] == pytest.approx(_row(lm, {"roll": math.cos(trim.roll)}), abs=1e-9)
    assert got.D[1] == pytest.approx(2.0 * trim.command[col] * np.eye(4)[col], abs=1e-9)
    assert abs(trim.command[col]) > 0.01 and abs(trim.roll) > 0.01  # the entries are not trivially 0 or 1
    assert np.array_equal(got.A, lm.A) and np.array_equal(got.B, lm.B)
    assert np.array_equal(got.C[2], _c(lm, "height"))


def test_first_order_prediction_of_a_nearby_point(plane):
    # y(z0 + dz) − y0 ≈ C dz, to second order in dz: outputs evaluated afresh elsewhere.
    params, trim, lm = plane
    rng = np.random.default_rng(7)
    names = ["u", "v", "w", "roll", "pitch", "p", "q", "r"]
    idx = [lm.state_names.index(n) for n in names]
    dz = np.zeros(len(lm.state_names))
    dz[idx] = 1e-4 * rng.standard_normal(len(idx))
    moved = linearize(PLANE, params, from_euler_state(lm.z0 + dz), trim.command, outputs=list(AIR_DATA))
    rows = [lm.output_names.index(n) for n in AIR_DATA]
    assert np.allclose(moved.y0 - lm.y0[rows], lm.C[rows] @ dz, rtol=0, atol=1e-8)


def test_air_data_is_relative_to_the_held_wind(plane):
    params, trim, lm = plane
    wind = np.array([5.0, -2.0, 0.0, 0.0, 0.0, 0.0])
    x = trim.state.copy()
    rot = quat_to_dcm(np.ascontiguousarray(x[QW:QZ + 1]))
    x[U:W + 1] += rot.T @ wind[:3]  # the same air-relative velocity in the wind
    windy = linearize(PLANE, params, x, trim.command, wind=wind)
    for name in ("airspeed", "alpha", "beta"):
        i = windy.output_names.index(name)
        assert windy.y0[i] == pytest.approx(lm.y0[i], abs=1e-12), name
    assert windy.y0[windy.output_names.index("vn")] == pytest.approx(25.0 + 5.0, rel=1e-12)


def test_select_keeps_the_chosen_outputs_rows_and_columns(plane):
    _, _, lm = plane
    sub = lm.select(["u", "w", "q", "pitch"], ["elevator"], ["alpha", "az"])
    assert sub.C.shape == (2, 4) and sub.D.shape == (2, 1) and sub.output_names == ("alpha", "az")
    assert sub.output_entry("alpha", "w") == lm.output_entry("alpha", "w")
    assert sub.output_entry("az", "elevator") == lm.output_entry("az", "elevator")
    assert sub.y0[1] == lm.y0[lm.output_names.index("az")]
    assert lm.select(["u", "w"]).output_names == lm.output_names  # outputs kept by default


@pytest.mark.parametrize("airframe, name", [("heli", "nope"), ("heli", "alpha"), ("plane", "qw")])
def test_unknown_output_name_is_named(airframe, name, plane, hover):
    af = heli.AIRFRAME if airframe == "heli" else PLANE
    params, trim, _ = hover if airframe == "heli" else plane
    with pytest.raises(SimConfigError, match=f"unknown output '{name}'") as err:
        linearize(af, params, trim.state, trim.command, outputs=["height", name])
    assert err.value.field == "outputs" and airframe in str(err.value)


@pytest.mark.parametrize("outputs, message", [
    (["alpha", "alpha"], "'alpha' is asked for twice"),
    ([42], "expected an output name or an Output"),
    ([Output("bad", lambda pt: float("nan"))], "'bad' is nan"),
    ([Output("wide", lambda pt: pt.z)], "'wide' did not give one number"),
    ([Output("", lambda pt: 0.0)], "non-empty name and a function"),
    ([Output("height", lambda pt: 0.0), "height"], "'height' is asked for twice"),
])
def test_bad_outputs_are_named(plane, outputs, message):
    params, trim, _ = plane
    with pytest.raises(SimConfigError, match=message) as err:
        linearize(PLANE, params, trim.state, trim.command, outputs=outputs)
    assert err.value.field == "outputs"


def test_bad_operating_point_is_named(plane):
    params, trim, lm = plane
    x, u = trim.state, trim.command
    cases = [("x0", dict(x0=x[:-1])), ("u0", dict(u0=np.r_[u[:3], np.nan])),
             ("wind", dict(wind=np.zeros(3))), ("step", dict(step=0.0)), ("step", dict(step=-1e-6))]
    for field, change in cases:
        args = dict(x0=x, u0=u) | change
        with pytest.raises(SimConfigError) as err:
            linearize(PLANE, params, args.pop("x0"), args.pop("u0"), **args)
        assert err.value.field == field, change
    with pytest.raises(SimConfigError, match="unknown name 'mach'"):
        lm.select(["u"], outputs=["mach"])
    with pytest.raises(SimConfigError, match="unknown name 'mach'"):
        lm.output_entry("mach", "u")
