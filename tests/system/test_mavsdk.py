"""MAVSDK-Python (4.x, the ctypes binding of libcmavsdk) flies a QGC plan on both airframes.

One flight per airframe, and the helicopter's MAVSDK-style take-off, against the
real ``autopilot`` process over UDP (``udpin://127.0.0.1:PORT`` on the MAVSDK
side). What they prove:

* MAVSDK discovers the vehicle as an ArduPilot autopilot of the right vehicle
  type and reads its parameters with the right types (a REAL32 as float, an
  INT8 as int, WRONG_TYPE for the other accessor), sets a float and an int one
  (the vehicle's PARAM_VALUE echo carries the value) and lists them all
  (``param_count`` of them);
* ``MissionRaw.import_qgroundcontrol_mission`` reads the QGroundControl ``.plan``
  in tests/system/data (yaw written as ``null``, as QGC does), the upload is
  accepted and a MAVSDK download gives the same items back;
* MAVSDK reports the vehicle healthy and armable, arms it and starts the
  mission, which takes off with the plan's TAKEOFF item (as ArduPlane, and
  ArduCopter from the ground, do); MAVSDK shows it as FlightMode.MISSION, sees
  it run to its end (``is_mission_finished``, progress N/N), and the vehicle
  lands and disarms by itself;
* every waypoint is reached within its acceptance radius: a pymavlink monitor on
  a second link records MISSION_ITEM_REACHED for every NAV item, in order, and
  the vehicle's GLOBAL_POSITION_INT just before each one is within the item's
  radius (param2, else WPNAV_RADIUS / WP_RADIUS) plus the distance flown
  between two position reports; the take-off reaches its altitude, and the
  touchdown is at the LAND point, on the approach line (the plane then rolls on);
* the helicopter also takes off the MAVSDK way (``action.takeoff``: GUIDED and
  NAV_TAKEOFF), and a mission started in the air skips its satisfied TAKEOFF
  item and flies on.

The vehicle runs at 20× real time; MAVSDK's timeouts are wall-clock and are
met at this rate (the vehicle answers every request within one poll).
"""

from __future__ import annotations

import asyncio
import json
import math
import time
from dataclasses import dataclass

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.param import ParamAsync, ParamError, ParamResult
from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState, TelemetryAsync
from mavsdk.autopilot import Autopilot
from mavsdk.vehicle import Vehicle

from .harness import DATA, M, distance_m, free_udp_port, ned_offset

pytestmark = [pytest.mark.slow, pytest.mark.timeout(180)]

NAV_TAKEOFF, NAV_WAYPOINT, NAV_LAND = M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LAND
AUTO = {"heli": 3, "plane": 10}  # ArduPilot custom_mode numbers


@dataclass(frozen=True)
class Flight:
    """What differs between the airframes' flights."""

    plan: str
    speedup: float
    vehicle: Vehicle
    float_param: tuple[str, float, float]   # name, default, value set
    int_param: tuple[str, int]              # name, default
    radius_param: str                       # default acceptance radius
    alt_tolerance: float                    # m, at a reached waypoint
    touchdown_tolerance: tuple              # (min, max) m along the approach, max m across
    rest_tolerance: tuple                   # the same for where the vehicle came to rest
    flight_time: float                      # wall s allowed for the mission


FLIGHTS = {
    "heli": Flight("heli_mission.plan", 20.0, Vehicle.MULTICOPTER, ("WPNAV_SPEED", 5.0, 6.0),
                   ("DISARM_DELAY", 10), "WPNAV_RADIUS", 1.5, (-2.0, 2.0, 2.0), (-2.0, 2.0, 2.0), 60.0),
    "plane": Flight("plane_mission.plan", 20.0, Vehicle.FIXED_WING, ("BATT_CAPACITY", 10000.0, 12000.0),
                    ("DISARM_DELAY", 10), "WP_RADIUS", 10.0, (-50.0, 150.0, 10.0),
                    (-50.0, 600.0, 15.0), 60.0),
}


async def poll(check, timeout: float, what: str, interval: float = 0.05):
    """Await ``check()`` until it returns something truthy; fail after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        value = await check()
        if value:
            return value
        if time.monotonic() >= deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        await asyncio.sleep(interval)  # polling interval of a condition wait


async def no_auto_disarm(param) -> None:
    """DISARM_DELAY = 0 (an INT8, set as int): no disarming for sitting landed 10 s.

    At 20× that delay is half a second of wall time, which a loaded machine can
    spend between MAVSDK's arm and its next command. Landing still disarms.
    """
    await param.set_param_int("DISARM_DELAY", 0)
    assert await param.get_param_int("DISARM_DELAY") == 0


async def in_thread(fn, *args):
    """Run a blocking monitor wait without stalling MAVSDK's event loop."""
    return await asyncio.get_running_loop().run_in_executor(None, fn, *args)


async def fly(ap, port: int, flight: Flight) -> dict:
    """Everything MAVSDK does in one flight; returns what the checks need."""
    mon = ap.monitor
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await sdk.first_autopilot(timeout_s=30.0)
        assert system is not None, "MAVSDK found no autopilot"
        assert await system.autopilot_type() == Autopilot.ARDUPILOT
        assert await system.vehicle_type() == flight.vehicle
        param, mission = ParamAsync(system), MissionRawAsync(system)
        action, telemetry = ActionAsync(system), TelemetryAsync(system)
        try:
            return await _fly(ap, mon, flight, param, mission, action, telemetry)
        finally:
            for plugin in (param, mission, action, telemetry):
                plugin.destroy()


async def _fly(ap, mon, flight, param, mission, action, telemetry) -> dict:
    # -- parameters ---------------------------------------------------------------
    name, default, new = flight.float_param
    assert await param.get_param_float(name) == pytest.approx(default)
    since = mon.mark()
    await param.set_param_float(name, new)
    # the vehicle broadcasts the new value (on every link: the monitor sees it too)
    await in_thread(lambda: mon.wait_for("PARAM_VALUE", lambda m: m.param_id == name and
                                         m.param_value == pytest.approx(new), since=since))
    assert await param.get_param_float(name) == pytest.approx(new)
    int_name, int_default = flight.int_param
    assert await param.get_param_int(int_name) == int_default
    with pytest.raises(ParamError) as wrong:
        await param.get_param_float(int_name)
    assert wrong.value.result == ParamResult.WRONG_TYPE
    await no_auto_disarm(param)
    everything = await param.get_all_params()
    count = mon.messages("PARAM_VALUE")[0].param_count
    assert len(everything.int_params) + len(everything.float_params) == count
    radius_default = await param.get_param_float(flight.radius_param)

    # -- the QGC plan ---------------------------------------------------------------
    plan_path = DATA / flight.plan
    plan = json.loads(plan_path.read_text())["mission"]
    imported = await mission.import_qgroundcontrol_mission(str(plan_path))
    items = imported.mission_items
    # ArduPilot: MAVSDK puts the planned home in front as item 0
    assert len(items) == len(plan["items"]) + 1
    home = items[0]
    assert (home.x, home.y) == tuple(round(v * 1e7) for v in plan["plannedHomePosition"][:2])
    for item, planned in zip(items[1:], plan["items"]):
        assert item.command == planned["command"]
        assert math.isnan(item.param4), "QGC's null yaw arrives as NaN"
    await mission.upload_mission(items)
    downloaded = await mission.download_mission()
    assert [(i.seq, i.command, i.frame, i.x, i.y) for i in downloaded[1:]] == \
        [(i.seq, i.command, i.frame, i.x, i.y) for i in items[1:]]
    assert [i.z for i in downloaded[1:]] == pytest.approx([i.z for i in items[1:]])
    assert [i.param4 for i in downloaded[1:]] == pytest.approx([0.0] * (len(items) - 1))

    # -- fly it -------------------------------------------------------------------------
    await telemetry.set_rate_position(10.0)  # SET_MESSAGE_INTERVAL(GLOBAL_POSITION_INT)
    await poll(telemetry.health_all_ok, 30, "MAVSDK health_all_ok")
    start = mon.mark()
    await action.arm()
    await poll(telemetry.armed, 10, "MAVSDK to see the vehicle armed")
    await mission.start_mission()

    async def in_mission():
        return await telemetry.flight_mode() == FlightMode.MISSION

    await poll(in_mission, 10, "FlightMode.MISSION")
    armed = M.MAV_MODE_FLAG_SAFETY_ARMED
    flying = await in_thread(lambda: mon.wait_record(
        "HEARTBEAT", lambda m: (m.get_srcSystem() == ap.sysid and m.base_mode & armed
                                and m.custom_mode == AUTO[ap.frame]),
        timeout=5, since=start, what="an armed HEARTBEAT in AUTO"))
    await in_thread(lambda: mon.wait_for(
        "HEARTBEAT", lambda m: m.get_srcSystem() == ap.sysid and not m.base_mode & armed,
        timeout=flight.flight_time, since=flying.index, what="the vehicle landing and disarming"))

    async def landed():
        return not await telemetry.armed() and await telemetry.landed_state() == LandedState.ON_GROUND

    await poll(landed, 10, "MAVSDK to see the vehicle landed and disarmed")
    try:
        finished = await poll(mission.is_mission_finished, 5, "MAVSDK is_mission_finished")
    except AssertionError:
        finished = False
    progress = await mission.mission_progress()
    return {"items": items, "radius": radius_default, "since": start, "finished": finished,
            "progress": (progress.current, progress.total)}


def check_track(ap, flight: Flight, items, radius_default: float, since: int) -> list[str]:
    """Each NAV item reached in order, within its acceptance radius; landed at the LAND point.

    Returns a line per item saying how close it was (printed on failure).
    """
    mon = ap.monitor
    # for each reached item: the position reports just before and just after MISSION_ITEM_REACHED
    records = mon.records(("GLOBAL_POSITION_INT", "MISSION_ITEM_REACHED"), since)
    position, at_reach = None, {}
    for i, rec in enumerate(records):
        if rec.kind == "GLOBAL_POSITION_INT":
            position = rec.msg
        elif rec.msg.seq not in at_reach:
            after = next(r.msg for r in records[i:] if r.kind == "GLOBAL_POSITION_INT")
            at_reach[rec.msg.seq] = (position, after, rec.index)
    nav = [i for i, it in enumerate(items) if i > 0 and it.command in (NAV_TAKEOFF, NAV_WAYPOINT, NAV_LAND)]
    # in order, each once; whether the final LAND item was reached is checked by the caller
    assert list(at_reach) in (nav, nav[:-1]), (f"reached {list(at_reach)}, mission NAV items {nav} "
                                              f"({mon.lost} packets lost on the monitor link)")
    report, failures = [], []
    for seq in nav[:-1]:
        item, (pos, after, _) = items[seq], at_reach[seq]
        lat, lon = item.x * 1e-7, item.y * 1e-7
        alt = pos.relative_alt / 1000.0
        # the item was reached between these two reports: ``pos`` may be early by what
        # the vehicle flew until the next one
        dt = (after.time_boot_ms - pos.time_boot_ms) / 1000.0
        if item.command == NAV_TAKEOFF:
            # complete within 2 m of the altitude (ArduPlane; the helicopter is stricter)
            climb = abs(pos.vz) / 100.0 * dt
            report.append(f"#{seq} TAKEOFF reached at {alt:.1f} m (item {item.z:g} m, "
                          f"climb step {climb:.1f} m)")
            if alt < item.z - 2.0 - climb - 0.2:
                failures.append(report[-1])
        elif item.command == NAV_WAYPOINT:
            radius = item.param2 if item.param2 > 0 else radius_default
            step = math.hypot(pos.vx, pos.vy) / 100.0 * dt
            miss = distance_m(pos.lat * 1e-7, pos.lon * 1e-7, lat, lon)
            report.append(f"#{seq} WAYPOINT reached {miss:.1f} m away (radius {radius:g} m + step "
                          f"{step:.1f} m), at {alt:.1f} m (item {item.z:g} m)")
            if miss > radius + step + 0.5 or abs(alt - item.z) > flight.alt_tolerance:
                failures.append(report[-1])

    # the landing: touchdown (first report on the ground after the last waypoint) near the
    # LAND point, on the approach line, then at rest on the ground there
    land, before = items[nav[-1]], items[nav[-2]]
    assert land.command == NAV_LAND
    after_last_wp = at_reach[nav[-2]][2]
    reports = mon.messages("GLOBAL_POSITION_INT", after_last_wp)
    touchdown = next(m for m in reports if m.relative_alt < 500)
    final = reports[-1]
    ref = (land.x * 1e-7, land.y * 1e-7)
    along_n, along_e = ned_offset(ref[0], ref[1], before.x * 1e-7, before.y * 1e-7)
    length = math.hypot(along_n, along_e) or 1.0
    for name, msg, limit in (("touchdown", touchdown, flight.touchdown_tolerance),
                             ("rest", final, flight.rest_tolerance)):
        n, e = ned_offset(msg.lat * 1e-7, msg.lon * 1e-7, *ref)
        along = (n * along_n + e * along_e) / length
        cross = (e * along_n - n * along_e) / length
        report.append(f"#{nav[-1]} LAND {name} {along:+.1f} m along, {cross:+.1f} m across the approach, "
                      f"height {msg.relative_alt / 1000:.1f} m")
        if not (limit[0] <= along <= limit[1] and abs(cross) <= limit[2]):
            failures.append(report[-1])
    if abs(final.relative_alt) > 1000 or math.hypot(final.vx, final.vy) > 300:
        failures.append(f"not stopped on the ground: height {final.relative_alt / 1000:.1f} m, "
                        f"speed {math.hypot(final.vx, final.vy) / 100:.1f} m/s")
    assert not failures, "\n".join(["track check failed:", *failures, "whole flight:", *report])
    return report


@pytest.mark.parametrize("frame", ["heli", "plane"])
def test_mavsdk_flies_qgc_plan(start_autopilot, frame):
    flight = FLIGHTS[frame]
    port = free_udp_port()
    ap = start_autopilot(frame, speedup=flight.speedup, seed=7, client_ports=[port])
    result = asyncio.run(fly(ap, port, flight))
    for line in check_track(ap, flight, result["items"], result["radius"], result["since"]):
        print(line)
    ap.assert_answering()

    # the mission ran to its end: the LAND item was reached and MAVSDK sees it finished
    last = len(result["items"]) - 1
    reached = [m.seq for m in ap.monitor.messages("MISSION_ITEM_REACHED", result["since"])]
    assert last in reached, f"no MISSION_ITEM_REACHED for the LAND item {last}: reached {reached}"
    assert result["finished"], f"MAVSDK: mission not finished, progress {result['progress']}"
    assert result["progress"] == (len(result["items"]), len(result["items"]))


def test_mavsdk_takeoff_then_mission_heli(start_autopilot):
    """MAVSDK's own take-off (GUIDED + NAV_TAKEOFF), then the mission from the air.

    What a MAVSDK script for a copter usually does: ``action.takeoff()``, wait for
    the altitude, ``start_mission()``. The plan's TAKEOFF item is then already
    satisfied and the mission must go on to its first waypoint, as ArduCopter does.
    """
    flight = FLIGHTS["heli"]
    port = free_udp_port()
    ap = start_autopilot("heli", speedup=flight.speedup, seed=11, client_ports=[port])
    mon = ap.monitor

    async def run():
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as sdk:
            await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = await sdk.first_autopilot(timeout_s=30.0)
            assert system is not None
            mission, action, telemetry = MissionRawAsync(system), ActionAsync(system), TelemetryAsync(system)
            param = ParamAsync(system)
            try:
                await no_auto_disarm(param)
                imported = await mission.import_qgroundcontrol_mission(str(DATA / flight.plan))
                await mission.upload_mission(imported.mission_items)
                await poll(telemetry.health_all_ok, 30, "MAVSDK health_all_ok")
                await action.arm()
                await action.set_takeoff_altitude(10.0)
                assert await action.get_takeoff_altitude() == pytest.approx(10.0)
                start = mon.mark()
                await action.takeoff()
                await in_thread(lambda: mon.wait_for(
                    "HEARTBEAT", lambda m: m.custom_mode == 4, timeout=5, since=start, what="GUIDED"))
                await in_thread(lambda: mon.wait_for(
                    "GLOBAL_POSITION_INT", lambda m: m.relative_alt >= 9500, timeout=30, since=start,
                    what="the take-off altitude"))
                assert await telemetry.in_air()
                since = mon.mark()
                await mission.start_mission()
                await in_thread(lambda: mon.wait_for(
                    "HEARTBEAT", lambda m: m.custom_mode == 3, timeout=5, since=since, what="AUTO"))
                await in_thread(lambda: mon.wait_for(
                    "MISSION_ITEM_REACHED", lambda m: m.seq == 2, timeout=10, since=since,
                    what="the first waypoint reached after the take-off item"))
                reached = [m.seq for m in mon.messages("MISSION_ITEM_REACHED", since)]
                # the TAKEOFF item completes at once (it may be reported twice: MAVSDK's
                # start_mission sends DO_SET_MODE(AUTO) and then MISSION_START, which restarts)
                assert 1 in reached and reached == sorted(reached), reached
            finally:
                for plugin in (mission, action, telemetry, param):
                    plugin.destroy()

    asyncio.run(run())
    ap.assert_answering()
