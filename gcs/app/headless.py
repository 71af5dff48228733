"""Headless demo: the app, without a terminal, flies a short scripted mission.

``python -m gcs.app.headless`` starts an ``autopilot`` subprocess (a command, not an
import: gcs never imports the autopilot), runs the ground-station app headless, flies
take-off → square → land through the app's session, and prints a summary. With
``--connect URL`` it flies a vehicle that is already running instead.

The last line printed is a JSON summary.
"""

import argparse
import asyncio
import json
import math
import signal
import subprocess
import sys
import time

from gcs.app.app import GroundStationApp
from gcs.app.capture import screen_text
from gcs.app.session import Session, ned_offset
from gcs.link.codec import mavlink
from gcs.link.url import free_udp_port
from gcs.mission_item import MissionItem, renumber

__all__ = ["run_demo", "demo_mission", "main"]

_REL = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT


def demo_mission(home, side=30.0, altitude=10.0):
    """Home, a square of `side` metres at `altitude`, then land at the start corner."""
    lat0, lon0 = home[0], home[1]
    per_lon = 111318.8 * math.cos(math.radians(lat0))

    def point(n, e):
        return lat0 + n / 111318.8, lon0 + e / per_lon

    corners = [point(side, 0), point(side, side), point(0, side), point(0, 0)]
    items = [MissionItem(frame=mavlink.MAV_FRAME_GLOBAL, x=lat0, y=lon0, z=home[2])]
    items += [MissionItem(frame=_REL, x=lat, y=lon, z=altitude) for lat, lon in corners]
    items.append(MissionItem(frame=_REL, command=mavlink.MAV_CMD_NAV_LAND, x=lat0, y=lon0))
    return renumber(items)


def _spawn_autopilot(port, speedup, frame="heli"):
    cmd = [sys.executable, "-m", "autopilot.cli", "--frame", frame, "--mavlink",
           f"udpout:127.0.0.1:{port}", "--speedup", f"{speedup:g}", "--seed", "1"]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


async def _until(pilot, condition, timeout, what):
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout:g} s waiting for {what}")
        await pilot.pause(0.1)


async def _step(report):
    if not report.ok:
        raise RuntimeError(report.text)
    return report


async def run_demo(urls, *, altitude=10.0, side=30.0, timeout=240.0, screenshot=None,
                   size=(160, 48), out=print):
    """Fly the demo mission on the first vehicle heard; returns the summary dict.

    Parameters
    ----------
    urls : list of str
    altitude, side : float
        m.
    timeout : float
        Wall-clock limit for the whole flight, s.
    screenshot : str, optional
        Write a plain-text capture of the fly screen (taken mid-mission) there.
    size : tuple of int
        Virtual terminal (columns, rows).
    out : callable
        Where progress lines go.
    """
    session = Session(urls, stream_rate=4.0)
    app = GroundStationApp(session)
    summary = {"ok": False}
    started = time.monotonic()
    async with app.run_test(size=size) as pilot:
        try:
            await _until(pilot, lambda: app.selected_view() is not None
                         and app.selected_view().home is not None, 30, "a vehicle with home")
            view = app.selected_view()
            sysid = view.system_id
            out(f"vehicle {sysid} ({'copter' if view.is_copter else 'plane'}) in {view.mode}")
            session.mission_items = demo_mission(view.home, side, altitude)
            await _step(await session.upload_mission(sysid))
            out(f"uploaded {len(session.mission_items)} items")
            if view.is_copter:
                await _step(await session.set_mode(sysid, "GUIDED"))
            deadline = time.monotonic() + 40
            while True:  # the vehicle may still be running its pre-arm checks
                report = await session.arm(sysid)
                if report.ok:
                    break
                if time.monotonic() > deadline:
                    raise RuntimeError(report.text)
                await pilot.pause(1.0)
            out("armed")
            if view.is_copter:
                await _step(await session.takeoff(sysid, altitude))
                await _until(pilot, lambda: (app.selected_view().altitude_relative or 0)
                             >= 0.9 * altitude, 60, "take-off altitude")
                out(f"at {app.selected_view().altitude_relative:.1f} m")
            await _step(await session.start_mission(sysid))
            out("mission started")
            last = len(session.mission_items) - 1
            shown = None
            captured = False
            max_alt = 0.0
            while True:
                v = app.selected_view()
                max_alt = max(max_alt, v.altitude_relative or 0.0)
                if v.mission_current != shown and v.mission_current is not None:
                    shown = v.mission_current
                    out(f"item {shown}/{last}")
                if not captured and (v.last_reached or 0) >= 2:
                    captured = True
                    await pilot.pause(0.6)
                    if screenshot:
                        with open(screenshot, "w", encoding="utf-8") as f:
                            f.write(screen_text(app))
                        out(f"wrote {screenshot}")
                if not v.armed and (v.last_reached or 0) >= last - 1:
                    break
                if not v.armed and shown is not None and shown < last - 1:
                    raise RuntimeError(f"disarmed at item {shown} in {v.mode}")
                if time.monotonic() - started > timeout:
                    raise TimeoutError("the mission did not end in time")
                await pilot.pause(0.2)
            v = app.selected_view()
            home = v.home
            north, east = ned_offset(v.latitude_deg, v.longitude_deg, home[0], home[1])
            summary = {
                "ok": True, "system_id": sysid, "items": last,
                "reached": sorted(set(session.vehicle(sysid).state.mission_reached)),
                "max_altitude_m": round(max_alt, 2),
                "landed_offset_m": round(math.hypot(north, east), 2),
                "wall_time_s": round(time.monotonic() - started, 1),
                "messages": len(session.log),
            }
            out("landed and disarmed")
        except (RuntimeError, TimeoutError) as exc:
            summary = {"ok": False, "error": str(exc),
                       "wall_time_s": round(time.monotonic() - started, 1)}
        finally:
            for entry in session.log[-12:]:
                out(f"  [{entry.source}] {entry.text}")
            await session.close()
    return summary


def main(argv=None):
    """Command line: ``python -m gcs.app.headless [--connect URL] [--speedup X]``."""
    parser = argparse.ArgumentParser(prog="python -m gcs.app.headless",
                                     description="fly a short scripted mission headless")
    parser.add_argument("--connect", action="append", metavar="URL",
                        help="fly this vehicle (default: start an autopilot subprocess)")
    parser.add_argument("--speedup", type=float, default=5.0,
                        help="speed-up of the autopilot subprocess (default 5)")
    parser.add_argument("--screenshot", metavar="FILE", help="write a text capture mid-mission")
    parser.add_argument("--timeout", type=float, default=240.0)
    args = parser.parse_args(argv)
    proc = None
    urls = args.connect
    if not urls:
        port = free_udp_port()
        proc = _spawn_autopilot(port, args.speedup)
        urls = [f"udpin:127.0.0.1:{port}"]
    try:
        summary = asyncio.run(run_demo(urls, timeout=args.timeout,
                                       screenshot=args.screenshot))
    except KeyboardInterrupt:
        summary = {"ok": False, "error": "interrupted"}
    finally:
        if proc is not None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
    print(json.dumps(summary), flush=True)
    return 0 if summary.get("ok") else 1


if __name__ == "__main__":
    sys.exit(main())
