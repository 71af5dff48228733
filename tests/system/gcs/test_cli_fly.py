"""``gcs mission fly`` flies small missions on the real autopilot; refusals fail cleanly.

* Heli: the CLI uploads, arms in GUIDED, takes off, starts the mission and exits 0 when
  the last item is reached and the helicopter has landed (RTL at the end).
* Plane: from the ground, AUTO with a NAV_TAKEOFF first item (ArduPlane style), exit 0
  when the last waypoint is reached.
* A mission the vehicle refuses (more items than it has room for; a command it does not
  support) makes ``gcs`` exit 1 with the vehicle's MAV_MISSION_RESULT and its STATUSTEXT
  (which item, why) on one stderr line, no traceback, the vehicle still disarmed and its
  previous mission kept (both airframes).
* ``--timeout`` running out mid-flight (plane) exits 1 saying so; the autopilot process
  killed with SIGKILL mid-flight (heli) makes ``gcs mission fly`` exit 3 (vehicle lost)
  within seconds: one ``gcs: error:`` line each, last on stderr, no traceback.
"""

import os
import signal
import subprocess
import sys
import time

import pytest

from gcs.cli import ExitCode
from gcs.files.plan import Plan, write_plan
from gcs.link.codec import mavlink
from gcs.mission_item import MissionItem
from gcs.services.channel import LINK_LOST_AFTER
from tests.system.gcs.support import (heli_mission, home_of, offset, plane_mission, run_gcs,
                                      wait_until)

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


def _flying(frame, hb):
    """The heartbeat shows the vehicle armed in AUTO (ArduCopter 3, ArduPlane 10)."""
    return bool(hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED) and \
        hb.custom_mode == (3 if frame == "heli" else 10)


def _error_line(stderr):
    """The one ``gcs: error:`` line of a failed command, which must be its last."""
    lines = stderr.strip().splitlines()
    errors = [line for line in lines if line.startswith("gcs: error:")]
    assert "Traceback" not in stderr, stderr
    assert len(errors) == 1 and lines[-1] == errors[0], stderr
    return errors[0]


def _fly_until_the_vehicle_dies(ap, plan, url, tmp_path):
    """``gcs mission fly`` as a subprocess; SIGKILL the autopilot once item 1 is under way.

    Returns (exit code, stdout, stderr) of the command, which must end by itself.
    """
    out, err = tmp_path / "fly.out", tmp_path / "fly.err"
    with open(out, "w") as stdout, open(err, "w") as stderr:
        proc = subprocess.Popen([sys.executable, "-m", "gcs.cli", "mission", "fly", str(plan),
                                 "--connect", url, "--sysid", "1", "--timeout", "60"],
                                stdin=subprocess.DEVNULL, stdout=stdout, stderr=stderr,
                                env=dict(os.environ, PYTHONUNBUFFERED="1"))
        try:
            wait_until(lambda: "item 1/" in err.read_text() or proc.poll() is not None, 40,
                       "`gcs mission fly` under way to item 1")
            assert proc.poll() is None, err.read_text()
            assert _flying("heli", ap.monitor.heartbeat(1))
            ap.proc.send_signal(signal.SIGKILL)  # the vehicle dies mid-flight
            assert ap.proc.wait(10) == -signal.SIGKILL
            killed = time.monotonic()
            code = proc.wait(LINK_LOST_AFTER + 10)  # noticed and reported, not a hang
            print(f"`gcs mission fly` exited {time.monotonic() - killed:.1f} s after the kill")
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            # a killed vehicle has no clean exit for the teardown to check
            ap.stopped = True
            ap.monitor.close()
            ap._stderr.close()
    return code, out.read_text(), err.read_text()


@pytest.mark.timeout(90)
@pytest.mark.parametrize("frame, then", [("heli", "link loss"), ("plane", "timeout")],
                         ids=["heli-then-link-loss", "plane-then-timeout"])
def test_refused_missions_exit_nonzero_with_the_vehicles_reason(frame, then, autopilot, gcs_port,
                                                                tmp_path):
    """Refusals on both airframes; then the heli dies mid-flight (exit 3) and the plane
    flies past ``--timeout`` (exit 1): one clear line each, no traceback."""
    ap = autopilot(frame, links=[f"udpout:127.0.0.1:{gcs_port}"])
    home = home_of(ap)
    url = f"udpin:127.0.0.1:{gcs_port}"
    mission = heli_mission(home) if frame == "heli" else plane_mission(home)
    kept = tmp_path / "kept.plan"
    write_plan(kept, Plan(items=mission, home=home))
    ok = run_gcs("mission", "upload", kept, "--connect", url, "--sysid", 1)
    assert ok.returncode == 0, ok.stderr

    a = offset(home, 10, 0)
    too_many = tmp_path / "too_many.plan"
    write_plan(too_many, Plan(items=[MissionItem(frame=REL, x=a[0], y=a[1], z=10.0 + i % 5)
                                     for i in range(1000)], home=home))   # + home = 1001
    unsupported = tmp_path / "servo.plan"
    write_plan(unsupported, Plan(items=mission[:1] + [MissionItem(
        frame=mavlink.MAV_FRAME_MISSION, command=mavlink.MAV_CMD_DO_SET_SERVO, param1=9,
        param2=1500)] + mission[1:], home=home))

    cases = ((too_many, "MAV_MISSION_NO_SPACE", "1001 items refused: at most 1000"),
             (unsupported, "MAV_MISSION_UNSUPPORTED", "item 2 (command 183"))
    for plan, reason, says in cases:
        result = run_gcs("mission", "fly", plan, "--connect", url, "--sysid", 1, "--timeout", 30)
        line = _error_line(result.stderr)
        print(plan.name, "->", line)
        assert result.returncode == 1, result.stderr
        assert line.startswith("gcs: error: vehicle rejected the mission upload: " + reason)
        assert "vehicle says:" in line and says in line  # its STATUSTEXT: which, why
        assert "armed" not in result.stderr  # refused before arming

    hb = ap.monitor.heartbeat(1)
    assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    # the refused uploads left the previous mission in place
    assert len(ap.monitor.download_mission(1)) == 1 + len(mission)

    if then == "timeout":
        # the box takes ~8 s of wall time at the harness's speed-up: 2 s run out mid-flight
        result = run_gcs("mission", "fly", kept, "--connect", url, "--sysid", 1, "--timeout", 2)
        line = _error_line(result.stderr)
        print("--timeout 2 ->", line)
        assert result.returncode == ExitCode.FAILED, result.stderr
        assert line == "gcs: error: timed out after 2 s waiting for the end of the mission"
        assert _flying(frame, ap.monitor.heartbeat(1))  # given up on while really flying
        assert "mission complete" not in result.stdout
    else:
        code, out, err = _fly_until_the_vehicle_dies(ap, kept, url, tmp_path)
        line = _error_line(err)
        print("SIGKILL ->", line)
        assert code == ExitCode.NO_VEHICLE, err
        assert line.startswith("gcs: error: vehicle 1 lost") and "end of the mission" in line
        assert "mission complete" not in out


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
