"""`make demo` without a terminal: two commands' worth of set-up fly a real mission headless;
in a terminal (a pseudo-terminal here): the app shows both emulated vehicles, quits on its
quit key, and the emulators stop with it."""

import fcntl
import json
import os
import re
import select
import signal
import struct
import subprocess
import sys
import termios
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.timeout(120)


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_demo_without_a_terminal_flies_the_scripted_mission():
    done = subprocess.run([sys.executable, "-m", "gcs.demo"], stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=230)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    assert summary["ok"] and summary["reached"] == list(range(1, summary["items"] + 1))
    assert "Traceback" not in done.stderr


# --- `make demo` in a terminal --------------------------------------------------------
REPO = Path(__file__).resolve().parents[2]
ROWS, COLUMNS = 50, 160
# control sequences: CSI, OSC, DCS/SOS/PM/APC strings, then any other escape pair
_CONTROL = re.compile(rb"\x1b\[[0-?]*[ -/]*[@-~]|\x1b\][^\x07\x1b]*(?:\x07|\x1b\\)"
                      rb"|\x1b[PX^_][^\x1b]*\x1b\\|\x1b.")


class Terminal:
    """A pseudo-terminal of a fixed size; a thread keeps what the program writes."""

    def __init__(self):
        self.master, self.slave = os.openpty()
        fcntl.ioctl(self.slave, termios.TIOCSWINSZ, struct.pack("HHHH", ROWS, COLUMNS, 0, 0))
        self.output = bytearray()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self):
        while not self._stop.is_set():
            ready, _, _ = select.select([self.master], [], [], 0.05)
            if ready:
                try:
                    data = os.read(self.master, 65536)
                except OSError:  # every holder of the slave side has gone
                    return
                with self._lock:
                    self.output += data

    def text(self):
        """What was written, control sequences removed."""
        with self._lock:
            raw = bytes(self.output)
        return _CONTROL.sub(b"", raw).decode("utf-8", "replace")

    def send(self, data):
        os.write(self.master, data)

    def close(self):
        self._stop.set()
        self._thread.join(timeout=2)
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass


def _children(pid):
    """``{pid: command line}`` of the processes whose parent is `pid` (from /proc)."""
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
            found[int(entry.name)] = cmdline
    return found


def _alive(pid):
    """True while `pid` exists and is not a zombie."""
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _wait(condition, timeout, what):
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(0.05)


@pytest.mark.slow
@pytest.mark.timeout(60)
def test_demo_in_a_terminal_shows_both_vehicles_and_quits_cleanly():
    term = Terminal()
    env = {**os.environ, "TERM": "xterm-256color", "COLUMNS": str(COLUMNS), "LINES": str(ROWS)}
    env.pop("NO_COLOR", None)
    proc = subprocess.Popen([sys.executable, "-m", "gcs.demo"], stdin=term.slave,
                            stdout=term.slave, stderr=term.slave, cwd=REPO, env=env,
                            start_new_session=True)
    try:
        # the vehicle list: the helicopter (system 1) and the plane (system 2), both live
        _wait(lambda: re.search(r"[> ]1 +copter", term.text()) and re.search(r"[> ]2 +plane",
                                                                               term.text()),
              30, "both vehicles in the app's list")
        emulators = {pid: cmd for pid, cmd in _children(proc.pid).items() if "autopilot.cli" in cmd}
        assert sorted("--frame heli" in c or "--frame plane" in c for c in emulators.values()) \
            == [True, True], emulators
        assert proc.poll() is None
        term.send(b"\x11")  # ctrl+q: the app's quit key (footer "^q quit")
        assert proc.wait(timeout=20) == 0, term.text()[-2000:]
        _wait(lambda: not any(_alive(pid) for pid in emulators), 10, "the emulators to stop")
        assert "Traceback" not in term.text()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=5)
        term.close()
