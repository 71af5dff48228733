"""``make demo``: two emulated vehicles and the terminal ground station.

In a terminal: starts a helicopter (system 1) and a plane already flying its
circuit (system 2) as ``autopilot`` subprocesses sending to one UDP port, and
opens the app connected to both (quit with ``ctrl+q``; both emulators stop with it).
Without a terminal (CI, a pipe): flies the app's short scripted mission headless
on the helicopter and prints the summary, exiting 0 only if it flew.

The emulators are started as commands, not imported: the ground station talks to
vehicles only over MAVLink.

    python -m gcs.demo [--headless] [--speedup X]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import signal
import subprocess
import sys

from gcs.app.headless import run_demo
from gcs.link.url import free_udp_port

__all__ = ["main", "start_vehicles"]


def start_vehicles(port: int, speedup: float, frames=("heli", "plane")) -> list[subprocess.Popen]:
    """Start one ``autopilot`` per frame (system ids 1, 2, …) sending to ``port``."""
    procs = []
    for sysid, frame in enumerate(frames, start=1):
        cmd = [sys.executable, "-m", "autopilot.cli", "--frame", frame, "--sysid", str(sysid),
               "--mavlink", f"udpout:127.0.0.1:{port}", "--speedup", f"{speedup:g}",
               "--seed", str(sysid)]
        if frame == "plane":
            cmd.append("--airborne")
        procs.append(subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE))
    return procs


def _stop(procs) -> None:
    for proc in procs:
        proc.send_signal(signal.SIGTERM)
    for proc in procs:
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m gcs.demo", description=__doc__.splitlines()[0])
    parser.add_argument("--headless", action="store_true", help="fly the scripted mission even in a terminal")
    parser.add_argument("--speedup", type=float, default=None,
                        help="emulator speed-up (default 1 in the app, 5 headless)")
    args = parser.parse_args(argv)
    headless = args.headless or not (sys.stdin.isatty() and sys.stdout.isatty())
    port = free_udp_port()
    frames = ("heli",) if headless else ("heli", "plane")
    speedup = args.speedup or (5.0 if headless else 1.0)
    procs = start_vehicles(port, speedup, frames)
    try:
        if headless:
            print(f"no terminal: flying a scripted mission on an emulated helicopter at {speedup:g}x")
            summary = asyncio.run(run_demo([f"udpin:127.0.0.1:{port}"]))
            print(json.dumps(summary), flush=True)
            return 0 if summary.get("ok") else 1
        from gcs.app import run_app  # Textual only when the app is wanted

        return run_app([f"udpin:127.0.0.1:{port}"])
    except KeyboardInterrupt:
        return 130
    finally:
        _stop(procs)


if __name__ == "__main__":
    sys.exit(main())
