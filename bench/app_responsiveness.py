"""Ground-station app responsiveness with 20 vehicles streaming telemetry at 10 Hz,
side by side with a light baseline (2 vehicles at the same rate) in the same run.

The load is a light pymavlink telemetry generator in a subprocess (not 20 autopilot
processes, which would saturate a 2-core machine by themselves): 20 system ids, each
flying a circle, sending HEARTBEAT at 1 Hz and GLOBAL_POSITION_INT, ATTITUDE, VFR_HUD,
NAV_CONTROLLER_OUTPUT and SERVO_OUTPUT_RAW at 10 Hz (plus SYS_STATUS, GPS_RAW_INT and
HOME_POSITION at 1 Hz), all to one UDP port.

The app runs headless (Textual's ``run_test``) on the fly screen, with every vehicle in
its list. A key press (``n``: select the next vehicle) is sent every 0.2 s; for each
press we time

* handler latency: from posting the key event to the binding's action running;
* paint latency: from posting to the flight panel rendering the newly selected vehicle.

CPU is the app process's user+system time over the measured window (the generator's
own CPU is not counted), as a percentage of one core.

Baseline: the same app, generator and presses with ``--baseline-vehicles`` (default 2:
the fewest for which ``n`` changes the selection, so the same repaint is timed), run
first, then the full fleet; the ratios (fleet / baseline) say what the fleet itself
costs on this machine at this moment. Prints a short report, then one JSON line.

    python -m bench.app_responsiveness [--vehicles 20] [--baseline-vehicles 2] [--rate 10]
                                       [--presses 100]
"""

import argparse
import asyncio
import json
import math
import os
import platform
import resource
import socket
import statistics
import subprocess
import sys
import time

__all__ = ["main", "generate", "measure"]

HOME = (47.397742, 8.545594, 488.0)


def _free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def generate(port, vehicles, rate, seconds):
    """Send the telemetry of `vehicles` systems to 127.0.0.1:`port` (blocking)."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    links = []
    for sysid in range(1, vehicles + 1):
        link = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
        links.append((sysid, link))
    period = 1.0 / rate
    start = time.monotonic()
    tick = 0
    while time.monotonic() - start < seconds:
        t = time.monotonic() - start
        for sysid, link in links:
            phase = t * 0.2 + sysid
            north, east = 50 * math.cos(phase) + 20 * sysid, 50 * math.sin(phase)
            lat = HOME[0] + north / 111318.8
            lon = HOME[1] + east / (111318.8 * math.cos(math.radians(HOME[0])))
            msgs = [
                mavlink.MAVLink_global_position_int_message(
                    int(t * 1000), int(lat * 1e7), int(lon * 1e7), int((HOME[2] + 20) * 1000),
                    20000, int(-10 * math.sin(phase) * 100), int(10 * math.cos(phase) * 100), 0,
                    int((math.degrees(phase) + 90) % 360 * 100)),
                mavlink.MAVLink_attitude_message(int(t * 1000), 0.1 * math.sin(t), 0.05, phase,
                                                 0.0, 0.0, 0.2),
                mavlink.MAVLink_vfr_hud_message(10.0, 10.0, int(math.degrees(phase)) % 360, 50,
                                                20.0, 0.0),
                mavlink.MAVLink_nav_controller_output_message(0, 0, 0, 0, 40, 0.3, 0.0, 1.2),
                mavlink.MAVLink_servo_output_raw_message(
                    int(t * 1e6) & 0xFFFFFFFF, 0, *[1500 + int(100 * math.sin(t + k))
                                                    for k in range(8)]),
            ]
            if tick % rate == 0:
                msgs += [
                    mavlink.MAVLink_heartbeat_message(
                        mavlink.MAV_TYPE_HELICOPTER, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                        mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                        | mavlink.MAV_MODE_FLAG_SAFETY_ARMED, 3, mavlink.MAV_STATE_ACTIVE, 3),
                    mavlink.MAVLink_sys_status_message(0, 0, 0, 500, 16000, 1000, 80, 0, 0, 0,
                                                       0, 0, 0),
                    mavlink.MAVLink_gps_raw_int_message(0, 3, int(lat * 1e7), int(lon * 1e7),
                                                        0, 100, 100, 1000, 0, 12),
                    mavlink.MAVLink_home_position_message(
                        int(HOME[0] * 1e7), int(HOME[1] * 1e7), int(HOME[2] * 1000), 0, 0, 0,
                        [1, 0, 0, 0], 0, 0, 0),
                ]
            for msg in msgs:
                sock.sendto(msg.pack(link), ("127.0.0.1", port))
        tick += 1
        delay = start + tick * period - time.monotonic()
        if delay > 0:
            time.sleep(delay)


def _percentile(values, q):
    ordered = sorted(values)
    k = (len(ordered) - 1) * q
    lo, hi = math.floor(k), math.ceil(k)
    return ordered[lo] + (ordered[hi] - ordered[lo]) * (k - lo)


async def measure(port, vehicles, presses, interval):
    """Run the app against the generator; returns the figures as a dict."""
    from gcs.app import GroundStationApp, Session
    from gcs.app.widgets.flight_panel import FlightPanel

    painted = {}
    original_render = FlightPanel.render

    def render(panel):
        if panel.view is not None:
            painted.setdefault(panel.view.system_id, time.perf_counter())
        return original_render(panel)

    FlightPanel.render = render
    handled = []

    class BenchApp(GroundStationApp):
        def action_next_vehicle(self):
            handled.append(time.perf_counter())
            super().action_next_vehicle()

    app = BenchApp(Session([f"udpin:127.0.0.1:{port}"], stream_rate=None))
    handler_ms, paint_ms = [], []
    async with app.run_test(size=(160, 48)) as pilot:
        deadline = time.monotonic() + 30
        while len(app.fleet) < vehicles:
            if time.monotonic() > deadline:
                raise RuntimeError(f"only {len(app.fleet)} of {vehicles} vehicles heard")
            await pilot.pause(0.1)
        await pilot.pause(2.0)  # history and list settle
        usage0 = resource.getrusage(resource.RUSAGE_SELF)
        wall0 = time.monotonic()
        for _ in range(presses):
            before = app.selected
            target = before % vehicles + 1
            painted.pop(target, None)
            count = len(handled)
            t0 = time.perf_counter()
            app.simulate_key("n")
            end = time.monotonic() + 5
            while (len(handled) == count or target not in painted) and time.monotonic() < end:
                await asyncio.sleep(0.001)
            if len(handled) > count:
                handler_ms.append(1000 * (handled[count] - t0))
            if target in painted:
                paint_ms.append(1000 * (painted[target] - t0))
            await asyncio.sleep(interval)
        usage1 = resource.getrusage(resource.RUSAGE_SELF)
        wall = time.monotonic() - wall0
        cpu = (usage1.ru_utime + usage1.ru_stime - usage0.ru_utime - usage0.ru_stime) / wall
        rate = sum(v.rate for v in app.fleet)
        stale = sum(1 for v in app.fleet if v.stale)
        await app.session.close()
    FlightPanel.render = original_render
    return {
        "vehicles": vehicles, "presses": presses, "handled": len(handler_ms),
        "painted": len(paint_ms),
        "handler_ms_median": round(statistics.median(handler_ms), 2),
        "handler_ms_p95": round(_percentile(handler_ms, 0.95), 2),
        "paint_ms_median": round(statistics.median(paint_ms), 2),
        "paint_ms_p95": round(_percentile(paint_ms, 0.95), 2),
        "cpu_percent": round(100 * cpu, 1), "packets_per_s": round(rate),
        "stale_vehicles": stale,
    }


FIGURES = ("handler_ms_median", "handler_ms_p95", "paint_ms_median", "paint_ms_p95",
           "cpu_percent")


def run(vehicles, rate, presses, interval):
    """One measurement: a generator subprocess for `vehicles`, the app against it."""
    port = _free_port()
    gen = subprocess.Popen([sys.executable, "-m", "bench.app_responsiveness", "--generate",
                            str(port), "--vehicles", str(vehicles), "--rate", str(rate)],
                           cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    try:
        return asyncio.run(measure(port, vehicles, presses, interval))
    finally:
        gen.terminate()
        gen.wait(timeout=5)


def _report(result, rate):
    print(f"{result['vehicles']} vehicles at {rate} Hz ({result['packets_per_s']} packets/s "
          f"heard), {result['handled']} key presses")
    print(f"  key handler latency: median {result['handler_ms_median']} ms, "
          f"p95 {result['handler_ms_p95']} ms")
    print(f"  to repaint:          median {result['paint_ms_median']} ms, "
          f"p95 {result['paint_ms_p95']} ms")
    print(f"  app CPU: {result['cpu_percent']} % of one core")


def main(argv=None):
    """Run the benchmark; prints a report and one JSON line."""
    parser = argparse.ArgumentParser(prog="python -m bench.app_responsiveness")
    parser.add_argument("--vehicles", type=int, default=20)
    parser.add_argument("--baseline-vehicles", type=int, default=2)
    parser.add_argument("--rate", type=int, default=10, help="telemetry rate per vehicle, Hz")
    parser.add_argument("--presses", type=int, default=100)
    parser.add_argument("--interval", type=float, default=0.2, help="between presses, s")
    parser.add_argument("--generate", type=int, metavar="PORT", help=argparse.SUPPRESS)
    parser.add_argument("--seconds", type=float, default=600.0, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.generate:
        generate(args.generate, args.vehicles, args.rate, args.seconds)
        return 0
    if args.baseline_vehicles < 2:
        parser.error("--baseline-vehicles must be at least 2 (n must change the selection)")
    load_before = os.getloadavg()[0]
    baseline = run(args.baseline_vehicles, args.rate, args.presses, args.interval)
    result = run(args.vehicles, args.rate, args.presses, args.interval)
    result["baseline"] = baseline
    result["ratio"] = {k: round(result[k] / max(baseline[k], 1e-9), 2) for k in FIGURES}
    result.update({"rate_hz": args.rate, "cpus": os.cpu_count(),
                   "load_avg_1m_before": round(load_before, 2),
                   "load_avg_1m": round(os.getloadavg()[0], 2),
                   "python": platform.python_version()})
    print("baseline:")
    _report(baseline, args.rate)
    print("fleet:")
    _report(result, args.rate)
    print("  fleet / baseline: " + ", ".join(f"{k} x{v}" for k, v in result["ratio"].items()))
    print(f"  (load average {result['load_avg_1m_before']} before, {result['load_avg_1m']} "
          f"after, on {result['cpus']} CPUs)")
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
