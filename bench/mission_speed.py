"""Whole missions flown in lockstep: how many times faster than real time.

For each airframe an ``autopilot --lockstep`` subprocess flies a full mission
commanded over MAVLink by the ground-station library, which listens to all of
its telemetry the whole time. The figure is simulated seconds (the vehicle's
own boot clock, from ATTITUDE) per wall second; the baseline is real time (1×),
which is what SITL runs at by default. Prints a table, then one JSON line.

    python -m bench.mission_speed
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
import time

from gcs.api import connect
from gcs.link.codec import mavlink
from gcs.link.url import free_udp_port
from gcs.mission_item import MissionItem
from gcs.services.command import CommandFailed

__all__ = ["main", "fly_mission"]

EARTH_RADIUS = 6378137.0
GOAL = 50.0  # × real time, the target


def _offset(lat, lon, north, east):
    """Degrees of the point ``north``, ``east`` metres from (lat, lon) (flat earth, fine at 1 km)."""
    return (lat + math.degrees(north / EARTH_RADIUS),
            lon + math.degrees(east / (EARTH_RADIUS * math.cos(math.radians(lat)))))


def _mission(frame, home_lat, home_lon, home_alt):
    wp, rel = mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    items = [MissionItem(frame=mavlink.MAV_FRAME_GLOBAL, command=wp, x=home_lat, y=home_lon, z=home_alt)]
    # Both are whole flights from the ground: take-off, a circuit, back down and disarmed.
    if frame == "heli":
        items.append(MissionItem(frame=rel, command=mavlink.MAV_CMD_NAV_TAKEOFF, z=10.0))
        corners, radius = [(40, 0, 10.0), (40, 40, 10.0), (0, 40, 10.0)], 2.0
    else:  # the circuit of tests/system/data/plane_mission.plan, ending in a straight-in landing
        items.append(MissionItem(frame=rel, command=mavlink.MAV_CMD_NAV_TAKEOFF, param1=10.0,
                                 x=home_lat, y=home_lon, z=40.0))
        corners, radius = [(900, 0, 50.0), (900, 500, 50.0), (-300, 500, 40.0), (-300, 0, 30.0)], 0.0
    for north, east, alt in corners:
        lat, lon = _offset(home_lat, home_lon, north, east)
        items.append(MissionItem(frame=rel, command=wp, param2=radius, x=lat, y=lon, z=alt))
    if frame == "heli":
        items.append(MissionItem(frame=rel, command=mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH))
    else:
        lat, lon = _offset(home_lat, home_lon, 300, 0)
        items.append(MissionItem(frame=rel, command=mavlink.MAV_CMD_NAV_LAND, x=lat, y=lon, z=0.0))
    return items


def _arm(vehicle, deadline: float = 60.0) -> None:
    """Arm as soon as the pre-arm checks pass (the estimator aligns first)."""
    give_up = time.monotonic() + deadline
    while True:
        try:
            vehicle.arm()
            return
        except CommandFailed as exc:
            if time.monotonic() > give_up:
                said = " / ".join(t.text for t in list(vehicle.state.status_texts)[-3:])
                raise RuntimeError(f"{exc}; vehicle says: {said}") from None
            time.sleep(0.2)  # polling the vehicle's answer, not synchronising threads


def fly_mission(frame: str, timeout: float = 240.0) -> dict:
    """Fly one mission in lockstep; returns simulated and wall seconds and messages heard."""
    port = free_udp_port()
    args = [sys.executable, "-m", "autopilot.cli", "--frame", frame, "--lockstep", "--seed", "3",
            "--mavlink", f"udpout:127.0.0.1:{port}"]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    heard = [0]
    try:
        with connect(f"udpin:127.0.0.1:{port}") as gs:
            vehicle = gs.vehicle(1, timeout=60.0)
            vehicle.wait_for(lambda s: s.has_home and s.gps_fix_type and s.gps_fix_type >= 3, 60.0)
            state = vehicle.state
            items = _mission(frame, state.home_latitude_deg, state.home_longitude_deg,
                             state.home_altitude_msl)
            vehicle.mission.upload(items)
            last = len(items) - 1
            start_sim, start_wall = vehicle.state.time_boot, time.perf_counter()
            if frame == "heli":
                vehicle.set_mode("GUIDED")
            _arm(vehicle)
            vehicle.set_mode("AUTO")
            vehicle.wait_for(lambda s: s.last_reached == last and not s.armed, timeout)
            wall = time.perf_counter() - start_wall
            simulated = vehicle.state.time_boot - start_sim
            heard[0] = vehicle.link_status().packets
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
    return {"simulated_s": simulated, "wall_s": wall, "speedup": simulated / wall,
            "messages": heard[0]}


def main(argv=None) -> dict:
    result = {"bench": "mission_speed", "baseline": "real time (1x)", "goal_speedup": GOAL,
              "machine": f"{platform.machine()} {os.cpu_count()} cores", "date": time.strftime("%Y-%m-%d")}
    print(f"{'mission (lockstep, telemetry to a GCS)':40s} {'sim s':>7s} {'wall s':>7s} {'× real time':>12s}")
    for frame in ("heli", "plane"):
        r = fly_mission(frame)
        print(f"{frame:40s} {r['simulated_s']:7.1f} {r['wall_s']:7.2f} {r['speedup']:12.1f}")
        for key, value in r.items():
            result[f"{frame}_{key}"] = round(value, 2) if isinstance(value, float) else value
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
