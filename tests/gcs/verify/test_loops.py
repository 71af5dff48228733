"""The vectorised plane loops are the emulator's: same defaults, same outputs step by step.

gcs may not import the autopilot, so `gcs.verify.loops` restates the laws; here (tests
may import both) the restated defaults are held against the autopilot's parameter table
and each vectorised law against the autopilot's scalar one on the same random flight
data, every vehicle of the batch its own sequence.
"""

import dataclasses
import math

import numpy as np
import pytest

from autopilot.flight.control.pid import Pid, PidGains as ApPidGains
from autopilot.flight.control.plane_attitude import PlaneAttitudeControl
from autopilot.flight.control.tecs import Tecs
from autopilot.flight.estimator.base import Health, NavState
from autopilot.flight.parameters import flight_param_groups
from autopilot.params import ParamStore
from gcs.verify.loops import BatchAttitude, BatchPid, BatchTecs, PlaneLoopParams

pytestmark = pytest.mark.timeout(60)

N, STEPS, DT = 3, 400, 0.01


@pytest.fixture(scope="module")
def store():
    return ParamStore(flight_param_groups("plane"))


def test_defaults_are_the_emulators(store):
    p = PlaneLoopParams()
    g = store.get
    assert p.pitch == type(p.pitch)(*(g(f"PTCH2SRV_{k}") for k in ("P", "I", "D", "FF", "IMAX", "FLTD")))
    assert p.roll == type(p.roll)(*(g(f"RLL2SRV_{k}") for k in ("P", "I", "D", "FF", "IMAX", "FLTD")))
    pairs = dict(ptch_tconst="PTCH2SRV_TCONST", ptch_rmax_up="PTCH2SRV_RMAX_UP", ptch_rmax_dn="PTCH2SRV_RMAX_DN",
                 ptch_rll="PTCH2SRV_RLL", rll_tconst="RLL2SRV_TCONST", rll_rmax="RLL2SRV_RMAX",
                 yaw_damp="YAW2SRV_DAMP", yaw_rll="YAW2SRV_RLL", ail_max="SURF_AIL_MAX",
                 elev_max="SURF_ELEV_MAX", rud_max="SURF_RUD_MAX", roll_limit_deg="ROLL_LIMIT_DEG",
                 ptch_lim_max_deg="PTCH_LIM_MAX_DEG", ptch_lim_min_deg="PTCH_LIM_MIN_DEG",
                 scaling_speed="SCALING_SPEED", airspeed_cruise="AIRSPEED_CRUISE")
    for field, name in pairs.items():
        assert getattr(p, field) == pytest.approx(g(name)), field
    for f in dataclasses.fields(p.tecs):
        assert getattr(p.tecs, f.name) == pytest.approx(g("TECS_" + f.name.upper())), f.name
    # the laws restated here assume the terms the defaults switch off stay off
    assert g("YAW2SRV_INT") == 0.0 and g("KFF_RDDRMIX") == 0.0


def _flight(seed):
    """N smooth random flights: attitude, rates, height, climb, airspeed, acceleration."""
    rng = np.random.default_rng(seed)
    walk = lambda scale: np.cumsum(rng.normal(0, scale, (STEPS, N)), axis=0)  # noqa: E731
    return dict(roll=0.1 * np.sin(walk(0.05)), pitch=0.05 + 0.1 * np.sin(walk(0.05)), yaw=walk(0.01),
                p=walk(0.02), q=walk(0.02), r=walk(0.02), h=100 + walk(0.3), climb=walk(0.1),
                airspeed=25 + walk(0.1), ax=rng.normal(0, 0.3, (STEPS, N)))


def _nav(f, k, i):
    roll, pitch, yaw = f["roll"][k, i], f["pitch"][k, i], f["yaw"][k, i]
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    dcm = (cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy,
           cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy,
           -sp, sr * cp, cr * cp)
    # an acceleration whose body-x component is f["ax"]: along the body x axis in NED
    ax = f["ax"][k, i]
    return NavState(time=k * DT, position_ned=(0.0, 0.0, -f["h"][k, i]),
                    velocity_ned=(25.0, 0.0, -f["climb"][k, i]), quaternion=(1.0, 0.0, 0.0, 0.0),
                    roll=roll, pitch=pitch, yaw=yaw, rates=(f["p"][k, i], f["q"][k, i], f["r"][k, i]),
                    accel_ned=(dcm[0] * ax, dcm[3] * ax, dcm[6] * ax), dcm=dcm,
                    airspeed=f["airspeed"][k, i], origin=None, health=Health(True, True))


def _sig(f, k):
    return {name: f[name][k] for name in ("roll", "pitch", "p", "q", "r", "h", "climb", "airspeed")}


def test_pid_matches_ac_pid():
    rng = np.random.default_rng(1)
    gains = ApPidGains(0.4, 0.3, 0.01, 0.6, 0.4, 20.0)
    scalar = [Pid(gains) for _ in range(N)]
    batch = BatchPid(PlaneLoopParams().pitch, N)
    for _ in range(STEPS):
        target, measured = rng.normal(0, 0.5, N), rng.normal(0, 0.5, N)
        out = batch.update(target, measured, DT, -0.3, 0.3)
        ref = [pid.update(t, m, DT, out_min=-0.3, out_max=0.3) for pid, t, m in zip(scalar, target, measured)]
        np.testing.assert_allclose(out, ref, rtol=0, atol=1e-12)


def test_attitude_matches_the_plane_attitude_loops(store):
    f = _flight(2)
    scalar = [PlaneAttitudeControl(store) for _ in range(N)]
    batch = BatchAttitude(PlaneLoopParams(), N)
    rng = np.random.default_rng(3)
    for k in range(STEPS):
        bank, pitch = rng.normal(0, 0.2, N), rng.normal(0.05, 0.1, N)
        de, da, dr = batch.update(_sig(f, k), bank, pitch, DT)
        for i, ctl in enumerate(scalar):
            s = ctl.update(_nav(f, k, i), bank[i], pitch[i], DT)
            assert (de[i], da[i]) == pytest.approx((s.elevator, s.aileron), abs=1e-12)
            # the autopilot's yaw loop also integrates the lateral specific force, which
            # YAW2SRV_INT = 0 switches off: only the damper is restated
            assert dr[i] == pytest.approx(s.rudder, abs=1e-12)


@pytest.mark.parametrize("follow", [False, True])
def test_tecs_matches_the_emulators_tecs(store, follow):
    f = _flight(4 + follow)
    scalar = [Tecs(store) for _ in range(N)]
    batch = BatchTecs(PlaneLoopParams().tecs, N)
    batch.initialise(_sig(f, 0), np.full(N, 0.6))
    for i, t in enumerate(scalar):
        t.reset(_nav(f, 0, i), throttle=0.6)
    demand = np.where(np.arange(STEPS) < STEPS // 2, 130.0, 90.0)
    for k in range(STEPS):
        pitch, thr = batch.step(_sig(f, k), f["ax"][k], demand[k], 25.0, DT, follow_height=follow)
        for i, t in enumerate(scalar):
            nav = _nav(f, k, i)
            out = t.update_autothrottle(nav, 25.0, DT) if follow else t.update(nav, demand[k], 25.0, DT)
            assert (pitch[i], thr[i]) == pytest.approx((out.pitch, out.throttle), abs=1e-10), (k, i)
            if not follow:
                assert batch.hgt_ref[i] == pytest.approx(out.height_demand, abs=1e-10)


@pytest.mark.parametrize("law", ["2dof", "cascade"])
def test_the_batch_state_space_law_is_the_slots_with_the_feed_forward(store, law):
    """The 2-DOF ``SSC_*`` law (and the cascade's, with ``SSC_KV`` on the climb-rate error),
    batch vs on-board slot, on the same errors, climb-rate references and climb rates.

    The design's set (feedback and ``SSC_FF``) is committed into the plane's slot as a
    ground station writes it; every vehicle of the batch gets its own sequence, with the
    feed-forward driving the output into both pitch limits (anti-windup) and a non-zero
    climb rate at the hand-over (the bumpless start accounts for the feed-forward).
    """
    from autopilot.flight.control.statespace import StateSpaceSlot
    from gcs.synth.export import controller_params
    from gcs.verify.design import paper_controllers, read_design
    from gcs.verify.reference import Reference

    from gcs.verify.design import CASCADE_FILE

    pd = read_design(packaged=CASCADE_FILE) if law == "cascade" else read_design()
    robust2 = paper_controllers()[0][2 if law == "cascade" else 1]
    assert (robust2.kv > 0) == (law == "cascade")
    loops = PlaneLoopParams()
    lo, hi = math.radians(loops.tecs.pitch_min), math.radians(loops.tecs.pitch_max)
    rng = np.random.default_rng(7)
    steps = 1500
    errors = np.cumsum(rng.normal(0, 0.15, (steps, N)), axis=0)
    rates = 5.0 * np.sin(np.arange(steps)[:, None] * 0.01 * np.array([0.7, 1.3, 2.9])[None, :]
                         + np.array([0.4, 1.5, -2.0])[None, :])
    trim = np.array([0.05, 0.02, 0.08])
    flat = np.zeros(steps + 2)
    runtime = robust2.runtime(N, loops, Reference("time", 0.0, DT, flat, flat), DT, trim, np.full(N, 0.6))
    f = _flight(9)
    climbs = np.cumsum(rng.normal(0, 0.1, (steps, N)), axis=0)   # m/s, unlike the reference's rate
    runtime.start(dict(_sig(f, 0), climb=climbs[0]), flat[:N], trim, np.full(N, 0.6), errors[0], rates[0])
    slots = []
    for _ in range(N):
        own = ParamStore(flight_param_groups("plane"))
        own.set("SSC_GRD_TIME", 0.0, persist=False)   # open loop: the guard (not the law) would revert
        params = controller_params(pd.discrete(), -pd.kappa, pd.kappa, ff=pd.K_FF,
                                   kv=pd.K_KV if law == "cascade" else None)
        for name, value in params.items():
            own.set(name, value, persist=False)
        own.set("SSC_COMMIT", params["SSC_CRC"], persist=False)
        slot = StateSpaceSlot(own, "SSC_", ("altitude",))
        assert slot.active is not None and (slot.active.ff, slot.active.kv) == (robust2.ff, robust2.kv)
        slots.append(slot)
    low = np.zeros(N, bool)
    high = np.zeros(N, bool)
    for k in range(steps):
        u = runtime.pitch(k, errors[k], rates[k], climbs[k])
        for i, slot in enumerate(slots):
            ref = slot.step("altitude", errors[k, i], trim[i], DT, lo, hi, reference_rate=rates[k, i],
                            rate=climbs[k, i])
            assert u[i] == pytest.approx(ref, abs=1e-9), (k, i)
        if k == 0:
            np.testing.assert_allclose(u, trim, atol=1e-9)      # bumpless, feed-forward included
        low |= u <= runtime.lo
        high |= u >= runtime.hi
    assert low.any() and high.any() and (low | high).all()
