"""``gcs mission fly`` flies small missions on the real autopilot; refusals fail cleanly.

* Heli: the CLI uploads, arms in GUIDED, takes off, starts the mission and exits 0 when
  the last item is reached and the helicopter has landed (RTL at the end).
* Plane: from the ground, AUTO with a NAV_TAKEOFF first item (ArduPlane style), exit 0
  when the last waypoint is reached.
* A mission the vehicle refuses (more items than it has room for; a command it does not
  support) makes ``gcs`` exit 1 with the vehicle's MAV_MISSION_RESULT and its STATUSTEXT
  (which item, why) on one stderr line, no traceback, the vehicle still disarmed and its
  previous mission kept.
"""

import pytest

from gcs.files.plan import Plan, write_plan
from gcs.link.codec import mavlink
from gcs.mission_item import MissionItem
from tests.system.gcs.support import heli_mission, home_of, offset, plane_mission, run_gcs

REL = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT


@pytest.mark.slow
@pytest.mark.timeout(120)
@pytest.mark.parametrize("frame", ["heli", "plane"])
def test_fly_small_mission_exits_zero(frame, autopilot, gcs_port, tmp_path):
    ap = autopilot(frame, links=[f"udpout:127.0.0.1:{gcs_port}"])
    home = home_of(ap)
    items = heli_mission(home) if frame == "heli" else plane_mission(home)
    plan = tmp_path / "small.plan"
    write_plan(plan, Plan(items=items, home=home))

    result = run_gcs("mission", "fly", plan, "--connect", f"udpin:127.0.0.1:{gcs_port}",
                     "--sysid", 1, "--timeout", 90, timeout=110)

    print(result.stderr)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    last = len(items)
    assert f"mission complete ({last} items)" in result.stdout
    assert f"item {last}/{last}" in result.stderr
    # the vehicle really did it: it reported reaching every item after home
    reached = {m.seq for m in ap.monitor.messages("MISSION_ITEM_REACHED")}
    assert set(range(1, last + 1)) <= reached
    if frame == "heli":
        assert "landed" in result.stdout
        hb = ap.monitor.heartbeat(1)
        assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED  # landed and disarmed


@pytest.mark.timeout(60)
def test_refused_missions_exit_nonzero_with_the_vehicles_reason(autopilot, gcs_port, tmp_path):
    ap = autopilot("heli", links=[f"udpout:127.0.0.1:{gcs_port}"])
    home = home_of(ap)
    url = f"udpin:127.0.0.1:{gcs_port}"
    kept = tmp_path / "kept.plan"
    write_plan(kept, Plan(items=heli_mission(home), home=home))
    ok = run_gcs("mission", "upload", kept, "--connect", url, "--sysid", 1)
    assert ok.returncode == 0, ok.stderr

    a = offset(home, 10, 0)
    too_many = tmp_path / "too_many.plan"
    write_plan(too_many, Plan(items=[MissionItem(frame=REL, x=a[0], y=a[1], z=10.0 + i % 5)
                                     for i in range(1000)], home=home))   # + home = 1001
    unsupported = tmp_path / "servo.plan"
    write_plan(unsupported, Plan(items=heli_mission(home)[:1] + [MissionItem(
        frame=mavlink.MAV_FRAME_MISSION, command=mavlink.MAV_CMD_DO_SET_SERVO, param1=9,
        param2=1500)] + heli_mission(home)[1:], home=home))

    cases = ((too_many, "MAV_MISSION_NO_SPACE", "1001 items refused: at most 1000"),
             (unsupported, "MAV_MISSION_UNSUPPORTED", "item 2 (command 183"))
    for plan, reason, says in cases:
        result = run_gcs("mission", "fly", plan, "--connect", url, "--sysid", 1, "--timeout", 30)
        lines = result.stderr.strip().splitlines()
        print(plan.name, "->", lines[-1])
        assert result.returncode == 1, result.stderr
        assert "Traceback" not in result.stderr
        assert lines[-1].startswith("gcs: error: vehicle rejected the mission upload: " + reason)
        assert "vehicle says:" in lines[-1] and says in lines[-1]  # its STATUSTEXT: which, why
        assert "armed" not in result.stderr  # refused before arming

    hb = ap.monitor.heartbeat(1)
    assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    # the refused uploads left the previous mission in place
    assert len(ap.monitor.download_mission(1)) == 1 + len(heli_mission(home))


@pytest.mark.timeout(60)
def test_heli_mission_starting_with_a_takeoff_item_advances(autopilot, ground_station, gcs_port):
    ap = autopilot("heli", links=[f"udpout:127.0.0.1:{gcs_port}"])
    home = home_of(ap)
    items = Plan(items=[MissionItem(frame=REL, command=mavlink.MAV_CMD_NAV_TAKEOFF, z=10.0)]
                 + heli_mission(home), home=home).mission_items()
    v = ground_station(f"udpin:127.0.0.1:{gcs_port}").vehicle(1, timeout=15)
    v.mission.upload(items)
    v.set_mode("GUIDED")
    v.arm()
    v.takeoff(10.0, wait=True, timeout=20)  # as `gcs mission fly` does for a copter
    v.start_mission()
    v.wait_for(lambda s: s.mode == "AUTO", 5, "AUTO")
    v.wait_for(lambda s: 1 in s.mission_reached, 8, "MISSION_ITEM_REACHED 1 (the take-off item)")
    assert 1 in v.state.mission_reached and v.state.mode == "AUTO"
