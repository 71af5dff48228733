"""The on-board state-space controller slot: exact dynamics, hand-overs, commits, guard,
and the plane's reference climb-rate feed-forward ``SSC_FF`` (2-DOF) and inner climb-rate
loop ``SSC_KV`` (cascade)."""

import math
import re

import numpy as np
import pytest
from scipy import signal

from autopilot.flight import FlightController, flight_param_groups
from autopilot.flight.control.statespace import (
    StateSpaceController, StateSpaceLoop, check_staged, param_crc, staged_names,
)
from autopilot.params import ParamError, ParamStore

DT = 0.01


def stable_matrices(n=3, seed=4, radius=None):
    """A realistic controller: Tustin form of a lag-lead of order ``n`` (seed varies the gain)."""
    import control as ct

    s = ct.tf("s")
    gain = 0.02 * (1.0 + 0.1 * seed)
    K = gain * (s + 0.3) / (s + 0.02)
    for k in range(1, n):
        K = K * (s + 1.0 * k) / (s / (4.0 * k) + 1.0) / (1.0 * k)
    Kd = ct.sample_system(ct.ss(K), DT, method="tustin")
    return Kd.A, Kd.B, Kd.C, Kd.D


def f32(x):
    return np.asarray(x, dtype=np.float32).astype(float)


def values_for(A, B, C, D, umin, umax, dt=DT, prefix="SSC_", ff=None, kv=None):
    """The parameter set a ground station writes (float32 values, CRC, no COMMIT)."""
    A, B, C, D = f32(A), f32(B).ravel(), f32(C).ravel(), float(f32(D).ravel()[0])
    n = A.shape[0]
    vals = {name: 0.0 for name in staged_names(prefix)}
    vals.update({f"{prefix}A{i}{j}": A[i, j] for i in range(n) for j in range(n)})
    vals.update({f"{prefix}B{i}": B[i] for i in range(n)})
    vals.update({f"{prefix}C{i}": C[i] for i in range(n)})
    dt, umin, umax = (float(f32(v)) for v in (dt, umin, umax))
    vals.update({f"{prefix}ORDER": n, f"{prefix}DT": dt, f"{prefix}D": D, f"{prefix}UMIN": umin,
                 f"{prefix}UMAX": umax})
    if ff is not None:
        vals[f"{prefix}FF"] = ff = float(f32(ff))
    if kv is not None:
        vals[f"{prefix}KV"] = kv = float(f32(kv))
    vals[f"{prefix}CRC"] = param_crc(n, dt, A.tolist(), B, C, D, umin, umax, ff or 0.0, kv or 0.0)
    return vals


class Plane:
    """A plane parameter store and flight controller with the STATUSTEXTs collected."""

    def __init__(self):
        self.store = ParamStore(flight_param_groups("plane"))
        self.fc = FlightController("plane", self.store, on_message=lambda s, t: self.texts.append(t))
        self.texts = []
        self.slot = self.fc.pilot.ssc

    def upload(self, vals, commit=None):
        for name, value in vals.items():
            self.store.set(name, value, persist=False)
        self.store.set("SSC_COMMIT", vals["SSC_CRC"] if commit is None else commit, persist=False)


def run_slot(slot, errors, current=0.0, lo=-10.0, hi=10.0):
    return np.array([slot.step("altitude", e, current, DT, lo, hi) for e in errors])


def test_export_and_vehicle_agree_on_the_checksum():
    import control as ct

    from gcs.synth.export import controller_params

    A, B, C, D = stable_matrices()
    params = controller_params(ct.ss(A, B, C, D, DT), -0.3, 0.3)
    mine = values_for(A, B, C, D, -0.3, 0.3)
    assert params["SSC_CRC"] == mine["SSC_CRC"]
    ctrl, problem = check_staged({**mine, **params}, "SSC_", DT, "SSC")
    assert problem is None and ctrl.crc == params["SSC_CRC"]


def test_slot_runs_a_committed_controller_exactly_as_dlsim():
    plane = Plane()
    A, B, C, D = stable_matrices()
    plane.upload(values_for(A, B, C, D, -1.0, 1.0))
    assert plane.texts[-1].startswith("SSC: controller committed (order 3")
    assert plane.store.get("SSC_ACTIVE") == float(np.float32(plane.slot.active.crc))
    rng = np.random.default_rng(1)
    e = np.concatenate([[0.0], 0.2 * rng.normal(size=400)])   # at rest at the hand-over
    u = run_slot(plane.slot, e)
    assert np.max(np.abs(u)) < 1.0       # never saturated: pure linear dynamics
    _, y, _ = signal.dlsim((f32(A), f32(B), f32(C), f32(D), DT), e)
    np.testing.assert_allclose(u, y.ravel(), rtol=1e-9, atol=1e-12)


def test_multirate_controller_runs_every_kth_period_and_holds():
    A, B, C, D = stable_matrices(n=2, seed=7)
    ctrl = StateSpaceController(2, 0.03, tuple(map(tuple, A)), tuple(B.ravel()), tuple(C.ravel()),
                                float(D[0, 0]), -100.0, 100.0, 0)
    loop = StateSpaceLoop(ctrl, DT)
    assert loop.every == 3
    e = np.random.default_rng(2).normal(size=300)
    u = np.array([loop.step(x, -1e9, 1e9) for x in e])
    _, y, _ = signal.dlsim((A, B, C, D, 0.03), e[::3])
    np.testing.assert_allclose(u[::3], y.ravel(), rtol=1e-12, atol=1e-14)
    np.testing.assert_array_equal(u[1::3], u[::3][: len(u[1::3])])


def test_engage_is_bumpless():
    plane = Plane()
    A, B, C, D = stable_matrices()
    plane.upload(values_for(A, B, C, D, -1.0, 1.0))
    flying, error = 0.123, 2.5
    u = run_slot(plane.slot, [error] * 50, current=flying)
    assert u[0] == pytest.approx(flying, abs=1e-9)
    # near equilibrium: the constant error moves the output smoothly, no kick
    assert np.max(np.abs(np.diff(u))) < 0.02


def test_commit_in_flight_switches_bumplessly_and_keeps_the_previous():
    plane = Plane()
    A, B, C, D = stable_matrices()
    plane.upload(values_for(A, B, C, D, -1.0, 1.0))
    first = plane.slot.active
    e = np.sin(np.arange(300) * 0.01)
    u1 = run_slot(plane.slot, e[:150])
    A2, B2, C2, D2 = stable_matrices(n=4, seed=11)
    plane.upload(values_for(A2, B2, C2, D2, -1.0, 1.0))
    assert plane.slot.previous == first and plane.slot.active.order == 4
    u2 = run_slot(plane.slot, e[150:])
    assert u2[0] == pytest.approx(u1[-1], abs=1e-9)
    # only the lead part's transient of the ramping error follows, no jump
    assert abs(u2[1] - u2[0]) < 0.1
    cold = StateSpaceLoop(plane.slot.active, DT)          # a switch from a zero state
    assert abs(cold.step(e[150], -1.0, 1.0) - u1[-1]) > 0.5


def test_anti_windup_leaves_the_limit_as_soon_as_the_error_reverses():
    # a PI-like controller: slow pole (integrator approximation) plus proportional part
    a = 0.9995
    ctrl = StateSpaceController(1, DT, ((a,),), (DT,), (1.0,), 0.2, -0.25, 0.25, 0)
    loop = StateSpaceLoop(ctrl, DT)
    naive_x = 0.0
    for _ in range(3000):   # 30 s saturated by a large error
        u = loop.step(5.0, -1.0, 1.0)
        naive_x = a * naive_x + DT * 5.0
    assert u == 0.25 and loop.saturated
    assert loop.x[0] < 0.3       # integration stopped near the limit (naive: far beyond)
    assert naive_x > 10.0
    outs = [loop.step(-0.5, -1.0, 1.0) for _ in range(20)]
    assert outs[0] < 0.25         # leaves the limit at once: no wound-up state to unwind
    naive = [naive_x * 1.0 + 0.2 * -0.5]
    assert naive[0] > 0.25        # the naive state would keep it pinned for a long time


def test_output_limits_are_the_tighter_of_umin_umax_and_the_loops():
    ctrl = StateSpaceController(0, DT, (), (), (), 1.0, -0.3, 0.3, 0)
    loop = StateSpaceLoop(ctrl, DT)
    assert loop.step(10.0, -1.0, 0.2) == 0.2
    assert loop.step(-10.0, -1.0, 0.2) == -0.3


def _flying(plane, n=20):
    return run_slot(plane.slot, [0.5] * n, current=0.05)


@pytest.mark.parametrize("case, reason", [
    ("crc", r"SSC: CRC mismatch"),
    ("commit", r"SSC: COMMIT -?\d+ is not the staged set's CRC"),
    ("dims", r"SSC: order 2 but A22 = 0\.5 \(entries beyond the order must be 0\)"),
    ("unstable", r"SSC: unstable controller \(max \|eig\(A\)\| = 1\.05"),
    ("dt", r"SSC: DT 0\.015 s is not a multiple of the 0\.01 s control period"),
    ("limits", r"SSC: UMIN 0\.2 must be below UMAX -0\.2"),
])
def test_bad_commits_are_refused_and_the_old_controller_keeps_flying(case, reason):
    plane = Plane()
    A, B, C, D = stable_matrices()
    plane.upload(values_for(A, B, C, D, -1.0, 1.0))
    good = plane.slot.active
    before = _flying(plane)
    A2, B2, C2, D2 = stable_matrices(n=2, seed=3)
    commit = None
    if case == "unstable":
        A2 = np.diag([1.05, 0.5])
    vals = values_for(A2, B2, C2, D2, -1.0, 1.0,
                      dt=0.015 if case == "dt" else DT)
    if case == "limits":
        vals = values_for(A2, B2, C2, D2, 0.2, -0.2)
    if case == "crc":
        vals["SSC_CRC"] += 12345
    if case == "commit":
        commit = vals["SSC_CRC"] + 4096
    if case == "dims":
        vals["SSC_A22"] = 0.5
    plane.upload(vals, commit=commit)
    assert re.search(reason, plane.texts[-1]), plane.texts[-1]
    assert plane.texts[-1].endswith("the current controller keeps flying")
    assert plane.slot.active is good
    assert plane.store.get("SSC_ACTIVE") == good.crc_f32
    after = _flying(plane, 1)
    assert after[0] == pytest.approx(before[-1], abs=0.02)   # same controller, no re-start


def test_nan_is_refused_by_the_store_and_by_the_commit_check():
    plane = Plane()
    with pytest.raises(ParamError, match="finite"):
        plane.store.set("SSC_A00", float("nan"), persist=False)
    A, B, C, D = stable_matrices()
    vals = values_for(A, B, C, D, -1.0, 1.0)
    vals["SSC_A01"] = float("nan")     # e.g. a store loaded from a corrupt file
    ctrl, problem = check_staged(vals, "SSC_", DT, "SSC")
    assert ctrl is None and problem == "SSC: order 3 but A01 is nan"


def test_without_a_commit_the_default_loop_flies_and_says_why():
    plane = Plane()
    A, B, C, D = stable_matrices()
    plane.upload(values_for(A, B, C, D, -1.0, 1.0), commit=77)
    assert plane.slot.active is None
    assert plane.texts[-1].endswith("the default loop keeps flying")
    assert plane.slot.step("altitude", 1.0, 0.0, DT, -1, 1) is None
    assert plane.store.get("SSC_ACTIVE") == 0


def test_active_is_read_only_and_enable_zero_returns_to_the_default():
    plane = Plane()
    A, B, C, D = stable_matrices()
    plane.upload(values_for(A, B, C, D, -1.0, 1.0))
    crc = plane.store.get("SSC_ACTIVE")
    plane.store.set("SSC_ACTIVE", 5, persist=False)
    assert plane.store.get("SSC_ACTIVE") == crc and "read-only" in plane.texts[-1]
    _flying(plane)
    plane.store.set("SSC_ENABLE", 0, persist=False)
    assert plane.slot.step("altitude", 1.0, 0.0, DT, -1, 1) is None


def test_guard_reverts_to_the_previous_then_to_the_default():
    plane = Plane()
    A, B, C, D = stable_matrices()
    good = values_for(A, B, C, D, -1.0, 1.0)
    plane.upload(good)
    first = plane.slot.active
    # a destabilising controller (positive feedback with a stable A): it pins at a limit
    bad = values_for(np.array([[0.99]]), np.array([[1.0]]), np.array([[-1.0]]), np.array([[-1.0]]),
                     -0.2, 0.2)
    plane.upload(bad)
    assert plane.slot.previous is first
    error, outputs = 1.0, []
    for _ in range(int(2.0 / DT)):             # 2 s < SSC_GRD_TIME: still flying it
        outputs.append(plane.slot.step("altitude", error, 0.0, DT, -1, 1))
        error *= 1.01
    assert outputs[-1] == pytest.approx(-0.2) and plane.slot.active.order == 1
    for _ in range(int(1.5 / DT)):
        outputs.append(plane.slot.step("altitude", error, 0.0, DT, -1, 1))
        error *= 1.01
        if plane.slot.active is first:
            break
    assert plane.slot.active is first
    assert re.search(r"SSC: altitude output pinned at a limit for 3\.0 s with the error growing; "
                     r"reverted to the previous controller", plane.texts[-1])
    assert plane.store.get("SSC_ACTIVE") == first.crc_f32
    # the previous one, under a state explosion, goes back to the default loop
    plane.slot.loops["altitude"].x = [math.inf] * 3
    assert plane.slot.step("altitude", 1.0, 0.0, DT, -1, 1) is None
    assert "state diverged; reverted to the default loop" in plane.texts[-1]
    assert plane.slot.active is None and plane.store.get("SSC_ACTIVE") == 0


def test_guard_error_limit():
    plane = Plane()
    plane.store.set("SSC_GRD_ERR", 10.0, persist=False)
    A, B, C, D = stable_matrices()
    plane.upload(values_for(A, B, C, D, -1.0, 1.0))
    for _ in range(int(3.0 / DT) + 1):
        u = plane.slot.step("altitude", 11.0, 0.0, DT, -1, 1)
    assert u is None and "above GRD_ERR 10" in plane.texts[-1]


def test_committed_controller_survives_a_restart(tmp_path):
    path = tmp_path / "plane.param"
    store = ParamStore(flight_param_groups("plane"), path=path)
    A, B, C, D = stable_matrices()
    vals = values_for(A, B, C, D, -1.0, 1.0)
    store.set_many(vals)
    store.set("SSC_COMMIT", vals["SSC_CRC"])
    again = ParamStore(flight_param_groups("plane"), path=path)
    texts = []
    fc = FlightController("plane", again, on_message=lambda s, t: texts.append(t))
    assert fc.pilot.ssc.active is not None and fc.pilot.ssc.active.order == 3
    assert texts == ["SSC: committed controller restored (order 3)"]
    # a staged value changed without a commit: not restored
    again.set("SSC_B0", 0.5)
    third = ParamStore(flight_param_groups("plane"), path=path)
    texts.clear()
    fc = FlightController("plane", third, on_message=lambda s, t: texts.append(t))
    assert fc.pilot.ssc.active is None and "CRC mismatch" in texts[0]


def test_heli_slot_with_the_p_gain_flies_exactly_like_the_default_angle_loop():
    store = ParamStore(flight_param_groups("heli"))
    pilot_default = FlightController("heli", ParamStore(flight_param_groups("heli"))).pilot
    fc = FlightController("heli", store)
    kp = store.get("ATC_ANG_RLL_P")
    assert kp == store.get("ATC_ANG_PIT_P")
    ctrl_vals = {name: 0.0 for name in staged_names("SSH_")}
    ctrl_vals.update({"SSH_ORDER": 0, "SSH_DT": float(np.float32(DT)), "SSH_D": kp,
                      "SSH_UMIN": -10.0, "SSH_UMAX": 10.0})
    ctrl_vals["SSH_CRC"] = param_crc(0, ctrl_vals["SSH_DT"], [], [], [], kp, -10.0, 10.0)
    store.set("SSH_ENABLE", 3, persist=False)
    for name, value in ctrl_vals.items():
        store.set(name, value, persist=False)
    store.set("SSH_COMMIT", ctrl_vals["SSH_CRC"], persist=False)
    assert fc.pilot.ssc.active is not None
    nav = fc.nav
    for k in range(50):
        roll, pitch = 0.1 * math.sin(0.1 * k), -0.05
        a = fc.pilot.attitude.update(nav, *fc.pilot._angles(nav, roll, pitch, DT), DT, yaw=0.0)
        b = pilot_default.attitude.update(nav, roll, pitch, DT, yaw=0.0)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    assert set(fc.pilot.ssc.loops) == {"roll", "pitch"}



def test_feed_forward_is_in_the_checksum_and_flies_only_once_committed():
    import control as ct

    from gcs.synth.export import controller_params

    A, B, C, D = stable_matrices()
    plain = values_for(A, B, C, D, -0.3, 0.3)
    # FF = 0 keeps the checksum every 1-DOF set always had; any other FF changes it
    assert values_for(A, B, C, D, -0.3, 0.3, ff=0.0)["SSC_CRC"] == plain["SSC_CRC"]
    two = values_for(A, B, C, D, -0.3, 0.3, ff=0.0182)
    assert two["SSC_CRC"] != plain["SSC_CRC"]
    exported = controller_params(ct.ss(A, B, C, D, DT), -0.3, 0.3, ff=0.0182)
    assert exported["SSC_CRC"] == two["SSC_CRC"] and exported["SSC_FF"] == two["SSC_FF"]
    assert "SSC_FF" not in controller_params(ct.ss(A, B, C, D, DT), -0.3, 0.3)
    plane = Plane()
    plane.upload(plain)
    first = plane.slot.active
    assert first.ff == 0.0
    # staging FF alone changes nothing that flies, and the old CRC no longer commits it
    plane.store.set("SSC_FF", two["SSC_FF"], persist=False)
    assert plane.slot.active is first
    plane.store.set("SSC_COMMIT", 0, persist=False)
    plane.store.set("SSC_COMMIT", plain["SSC_CRC"], persist=False)
    assert "CRC mismatch" in plane.texts[-1] and plane.slot.active is first
    plane.upload(two)
    assert plane.slot.active.ff == pytest.approx(0.0182, rel=1e-6) and plane.slot.previous is first
    ctrl, problem = check_staged({**two, "SSC_FF": math.nan}, "SSC_", DT, "SSC")
    assert ctrl is None and problem == "SSC: order 3 but FF is nan"
    # the helicopter's angle loops have no reference rate: no SSH_FF
    assert "SSH_FF" not in ParamStore(flight_param_groups("heli")) and "SSC_FF" in plane.store


def test_feed_forward_adds_the_climb_rate_term_bumplessly_and_within_the_limits():
    plane = Plane()
    A, B, C, D = stable_matrices()
    ff = 0.02
    plane.upload(values_for(A, B, C, D, -0.5, 0.5, ff=ff))
    ff = plane.slot.active.ff
    rng = np.random.default_rng(5)
    e = np.concatenate([[0.0], 0.1 * rng.normal(size=300)])
    v = 4.0 * np.sin(np.arange(e.size) * 0.02) + 0.5
    # engaged at rest (e = 0) flying exactly the feed-forward: the state starts at zero
    u = [plane.slot.step("altitude", x, ff * v[0], DT, -1.0, 1.0, reference_rate=r) for x, r in zip(e, v)]
    _, y, _ = signal.dlsim((f32(A), f32(B), f32(C), f32(D), DT), e)
    np.testing.assert_allclose(u, y.ravel() + ff * v, rtol=1e-9, atol=1e-12)
    # a hand-over while climbing: the first output is what flew, feed-forward included
    plane.slot.disengage()
    first = plane.slot.step("altitude", 1.5, 0.123, DT, -1.0, 1.0, reference_rate=4.5)
    assert first == pytest.approx(0.123, abs=1e-9)
    # from rest, a climb rate beyond what the limits allow is clamped; the feed-forward never
    # enters the state, so the output is back at once when the rate is
    plane.slot.disengage()
    assert plane.slot.step("altitude", 0.0, 0.0, DT, -1.0, 1.0, reference_rate=0.0) == 0.0
    outs = [plane.slot.step("altitude", 0.0, 0.0, DT, -1.0, 1.0, reference_rate=50.0) for _ in range(200)]
    assert outs[0] == outs[-1] == 0.5 and plane.slot.loops["altitude"].saturated
    back = plane.slot.step("altitude", 0.0, 0.0, DT, -1.0, 1.0, reference_rate=0.0)
    assert back == pytest.approx(0.0, abs=1e-12)


@pytest.mark.timeout(30)
def test_rate_loop_is_in_the_checksum_and_flies_bumplessly_on_the_climb_rate_error():
    import control as ct

    from gcs.synth.export import controller_params

    A, B, C, D = stable_matrices()
    plain, two = values_for(A, B, C, D, -0.5, 0.5), values_for(A, B, C, D, -0.5, 0.5, ff=0.02)
    # KV = 0 keeps every earlier checksum; FF = x, KV = 0 and FF = 0, KV = x differ
    assert values_for(A, B, C, D, -0.5, 0.5, ff=0.02, kv=0.0)["SSC_CRC"] == two["SSC_CRC"]
    casc = values_for(A, B, C, D, -0.5, 0.5, ff=0.02, kv=0.044)
    swapped = values_for(A, B, C, D, -0.5, 0.5, ff=0.0, kv=0.02)
    assert len({plain["SSC_CRC"], two["SSC_CRC"], casc["SSC_CRC"], swapped["SSC_CRC"]}) == 4
    exported = controller_params(ct.ss(A, B, C, D, DT), -0.5, 0.5, ff=0.02, kv=0.044)
    assert exported["SSC_CRC"] == casc["SSC_CRC"] and exported["SSC_KV"] == casc["SSC_KV"]
    assert "SSC_KV" not in controller_params(ct.ss(A, B, C, D, DT), -0.5, 0.5, ff=0.02)
    assert "SSH_KV" not in ParamStore(flight_param_groups("heli"))
    plane = Plane()
    plane.upload(two)
    first = plane.slot.active
    plane.store.set("SSC_KV", casc["SSC_KV"], persist=False)     # staged alone: nothing changes
    assert plane.slot.active is first and first.kv == 0.0
    plane.upload(casc)
    ff, kv = plane.slot.active.ff, plane.slot.active.kv
    assert kv == pytest.approx(0.044, rel=1e-6) and plane.slot.previous is first
    rng = np.random.default_rng(6)
    e = np.concatenate([[0.0], 0.1 * rng.normal(size=300)])
    v = 3.0 * np.sin(np.arange(e.size) * 0.02)
    climb = v + rng.normal(0.0, 0.5, e.size)
    # engaged at rest flying exactly the static terms: the state starts at zero
    start = ff * v[0] + kv * (v[0] - climb[0])
    u = [plane.slot.step("altitude", x, start, DT, -1.0, 1.0, reference_rate=r, rate=c)
         for x, r, c in zip(e, v, climb)]
    _, y, _ = signal.dlsim((f32(A), f32(B), f32(C), f32(D), DT), e)
    np.testing.assert_allclose(u, y.ravel() + ff * v + kv * (v - climb), rtol=1e-9, atol=1e-12)
    # a hand-over while the climb rate lags the reference: the first output is what flew
    plane.slot.disengage()
    assert plane.slot.step("altitude", 1.5, 0.123, DT, -1.0, 1.0, reference_rate=4.5,
                           rate=-2.0) == pytest.approx(0.123, abs=1e-9)
