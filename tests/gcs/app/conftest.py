"""Fixtures of the app tests: a real autopilot subprocess and a Pilot-driven app.

``autopilot`` (module scope: one vehicle per test file, to keep the suite short) runs
``python -m autopilot.cli --frame heli --speedup 10`` sending to a free loopback port;
``app_session`` gives a `Session` listening there. Every wait polls a condition with
a deadline (`wait_for`); nothing sleeps to synchronise.
"""

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
SPEEDUP = 10.0
APP_SIZE = (160, 50)


def free_udp_port():
    """A UDP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class AutopilotProcess:
    """``autopilot`` as a subprocess sending MAVLink to `port`.

    Parameters
    ----------
    port : int
    frame : str
    sysid : int
    extra : list of str
    """

    def __init__(self, port, frame="heli", sysid=1, extra=(), workdir=None):
        self.port = port
        self.sysid = sysid
        cmd = [sys.executable, "-m", "autopilot.cli", "--frame", frame, "--sysid", str(sysid),
               "--mavlink", f"udpout:127.0.0.1:{port}", "--speedup", str(SPEEDUP),
               "--seed", "1", *extra]
        self.stderr_path = Path(workdir or "/tmp") / f"autopilot-{port}.err"
        self._err = open(self.stderr_path, "wb")
        self.proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL,
                                     stderr=self._err, env={**os.environ, "PYTHONUNBUFFERED": "1"})
        self.stopped = False

    def pause(self):
        """SIGSTOP: the vehicle falls silent (link loss as the GCS sees it)."""
        self.proc.send_signal(signal.SIGSTOP)
        self.stopped = True

    def resume(self):
        """SIGCONT."""
        self.proc.send_signal(signal.SIGCONT)
        self.stopped = False

    def stop(self):
        """SIGTERM, then kill after a deadline; returns the exit status."""
        if self.stopped:
            self.resume()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        self._err.close()
        return self.proc.returncode

    def stderr(self):
        """What the process wrote on stderr."""
        return self.stderr_path.read_text(errors="replace")


@pytest.fixture(scope="module")
def autopilot(tmp_path_factory):
    """One real heli autopilot for the test module; yields the `AutopilotProcess`."""
    port = free_udp_port()
    workdir = tmp_path_factory.mktemp("autopilot")
    # no auto-disarm: at 10x a landed vehicle would disarm 1 s (wall) after arming
    params = workdir / "vehicle.param"
    params.write_text("DISARM_DELAY 0\n")
    ap = AutopilotProcess(port, workdir=workdir, extra=["--params", str(params)])
    yield ap
    ap.stop()
    assert "Traceback" not in ap.stderr(), ap.stderr()


@pytest.fixture
def app_session(autopilot):
    """A `Session` listening where the module's autopilot sends."""
    from gcs.app.session import Session
    session = Session([f"udpin:127.0.0.1:{autopilot.port}"], stream_rate=2.0, tick=0.1)
    yield session
    for entry in session.log:  # shown with a failure
        print(f"{entry.source} {entry.severity} {entry.text}")


async def wait_for(pilot, condition, timeout, what):
    """Let the app run until ``condition()`` is truthy; fail after `timeout` s."""
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        await pilot.pause(0.05)


async def click(pilot, selector):
    """Click a widget once pending layout (labels that just changed size) has settled."""
    await pilot.pause()
    await pilot.click(selector)
