"""Tools for the system tests: the ``autopilot`` process, a pymavlink monitor, MAVProxy.

Everything here talks to real processes over real UDP sockets on 127.0.0.1, and
every wait is a poll on a condition with a deadline (no sleeping to synchronise).

* :class:`Monitor` is a pymavlink ``udpin`` connection on a port of its own,
  read by a background thread that records every message in arrival order, so a
  test can wait for "the first X after this point" without racing the reader.
* :class:`AutopilotProcess` runs ``python -m autopilot.cli`` with one MAVLink link
  to its monitor (and more for the client under test), waits for the first
  HEARTBEAT, and on :meth:`~AutopilotProcess.stop` sends SIGTERM and checks a
  clean exit (status 0, no traceback on stderr).
* :class:`MavproxyProcess` drives ``mavproxy.py`` through a pipe on its standard
  input and reads its standard output for markers.

Timing: the vehicle runs on simulated time at ``--speedup`` (10 by default, 20
for the MAVSDK flights), so its heartbeat and its protocol timeouts (mission item
re-requests: 1 s simulated) run that much faster than the wall clock the ground
stations use, as ArduPilot SITL's do under speed-up. MAVSDK's 3 s heartbeat
timeout is wall time and easily met. Lockstep is not used: it runs the vehicle
100+ times faster than real time here, so the 1 s re-request timer would fire
within 10 ms of wall time, too tight for a wall-clock ground station on 2 busy
cores.

Child processes get SIGTERM if the test process dies (``PR_SET_PDEATHSIG``), so
a killed test run leaves no vehicle or MAVProxy behind.
"""

from __future__ import annotations

import math
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Sequence

os.environ.setdefault("MAVLINK20", "1")  # pymavlink sends MAVLink 2 from its first packet

import pytest  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as ardupilotmega_v20  # noqa: E402

__all__ = [
    "M", "DATA", "REPO", "DEFAULT_SPEEDUP", "HOME",
    "free_udp_port", "wait_until", "stop_all", "Monitor", "AutopilotProcess", "MavproxyProcess",
    "METRES_PER_DEGREE", "ned_offset", "distance_m", "Item", "upload_mission", "download_mission",
    "wait_ready", "PREARM_BIT", "free_udp_port_block", "UdpPeer",
]

# The MAVLink 2 dialect itself, not `mavutil.mavlink` (which follows the MAVLINK20
# environment variable of whoever imported pymavlink first).
M = ardupilotmega_v20
DATA = Path(__file__).with_name("data")
REPO = Path(__file__).resolve().parents[2]
DEFAULT_SPEEDUP = 10.0
HOME = (47.397742, 8.545594, 488.0)  # the autopilot's default home (PX4's SITL field)
GCS_SYSID, GCS_COMPID = 255, 190
METRES_PER_DEGREE = 111318.84502145034  # ArduPilot's LOCATION_SCALING_FACTOR × 1e7


def _die_with_parent() -> None:
    """In the child before exec: get SIGTERM when the test process dies (Linux).

    Keeps a killed pytest from leaving a vehicle or MAVProxy running behind it.
    """
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that nothing is bound to right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def free_udp_port_block(count: int, first: int = 20000, last: int = 30000, step: int = 101) -> int:
    """A base port with ``count`` consecutive free UDP ports on 127.0.0.1 (a swarm's
    ``--port-base``), below the ephemeral range so other sockets cannot take one meanwhile."""
    for base in range(first, last, step):
        socks = []
        try:
            for port in range(base, base + count):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("127.0.0.1", port))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise AssertionError(f"no {count} free UDP ports in {first}..{last}")


class UdpPeer:
    """A ground-station socket sending to one vehicle port and decoding every reply
    (non-blocking; :meth:`read` drains what arrived)."""

    def __init__(self, port: int, source_system: int = GCS_SYSID, source_component: int = GCS_COMPID):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.dest = ("127.0.0.1", port)
        self.encoder = M.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
        self.parser = M.MAVLink(None)
        self.messages: list = []

    def send(self, msg) -> None:
        self.sock.sendto(msg.pack(self.encoder), self.dest)

    def heartbeat(self) -> None:
        self.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3))

    def request_version(self, target: int) -> None:
        self.send(M.MAVLink_command_long_message(target, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                                 M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0))

    def read(self) -> list:
        while True:
            try:
                data = self.sock.recv(65535)
            except BlockingIOError:
                return self.messages
            self.messages += [m for m in (self.parser.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]

    def sources(self, kind: str) -> set[int]:
        """System ids that sent ``kind`` so far."""
        return {m.get_srcSystem() for m in self.read() if m.get_type() == kind}

    def close(self) -> None:
        self.sock.close()


def wait_until(condition: Callable[[], object], timeout: float, what: str, interval: float = 0.02):
    """Poll ``condition`` until it returns something truthy; fail after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() >= deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(interval)  # polling interval of a condition wait, not a synchronisation sleep


def ned_offset(lat: float, lon: float, ref_lat: float, ref_lon: float) -> tuple[float, float]:
    """North and east metres of (lat, lon) from (ref_lat, ref_lon), flat earth."""
    north = (lat - ref_lat) * METRES_PER_DEGREE
    east = (lon - ref_lon) * METRES_PER_DEGREE * math.cos(math.radians(0.5 * (lat + ref_lat)))
    return north, east


def distance_m(lat: float, lon: float, ref_lat: float, ref_lon: float) -> float:
    """Horizontal distance in metres (flat earth, fine over a few km)."""
    return math.hypot(*ned_offset(lat, lon, ref_lat, ref_lon))


@dataclass(frozen=True)
class Record:
    """One received message with its wall-clock arrival time."""

    index: int
    wall: float
    msg: object

    @property
    def kind(self) -> str:
        return self.msg.get_type()


def _enlarge_receive_buffer(sock, size: int = 8 << 20) -> None:
    """At a 20× speed-up the vehicle streams thousands of packets a second; a reader
    thread starved of CPU for a moment must not lose one (the default buffer holds
    ~0.2 s of them). SO_RCVBUFFORCE passes the rmem_max cap when we may."""
    for option in (getattr(socket, "SO_RCVBUFFORCE", None), socket.SO_RCVBUF):
        if option is None:
            continue
        try:
            sock.setsockopt(socket.SOL_SOCKET, option, size)
            return
        except OSError:
            continue


def stop_all(processes) -> None:
    """Stop every autopilot process (newest first), SIGKILL any left; fail the test
    if one did not exit cleanly (status 0, no traceback on stderr)."""
    problems = []
    for ap in reversed(processes):
        try:
            ap.stop()
        except AssertionError as exc:
            problems.append(str(exc))
        finally:
            ap.kill()
    if problems:
        pytest.fail("autopilot did not exit cleanly:\n" + "\n\n".join(problems), pytrace=False)


class Monitor:
    """A pymavlink ground station on its own UDP port, recording everything it hears.

    Parameters
    ----------
    port : int
        Port to listen on (0: any free port; read :attr:`port` afterwards).
    source_system, source_component : int
        Our MAVLink identity when sending.
    """

    def __init__(self, port: int = 0, source_system: int = GCS_SYSID,
                 source_component: int = GCS_COMPID):
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=source_system,
                                               source_component=source_component, dialect="ardupilotmega")
        self.port = self.conn.port.getsockname()[1]
        _enlarge_receive_buffer(self.conn.port)
        self.sysid, self.compid = source_system, source_component
        self.lost = 0          # packets missing from the senders' sequence numbers
        self._last_seq: dict[tuple[int, int], int] = {}
        self._records: list[Record] = []
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, name=f"monitor:{self.port}", daemon=True)
        self._thread.start()

    # -- reading ----------------------------------------------------------------
    def _read(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self.conn.recv_match(blocking=True, timeout=0.1)
            except OSError:
                if self._stop.is_set():
                    return
                continue  # e.g. ECONNREFUSED reported for an earlier send
            if msg is None or msg.get_type() == "BAD_DATA":
                continue
            self._count_loss(msg)
            with self._cond:
                self._records.append(Record(len(self._records), time.monotonic(), msg))
                self._cond.notify_all()

    def _count_loss(self, msg) -> None:
        key = (msg.get_srcSystem(), msg.get_srcComponent())
        last = self._last_seq.get(key)
        if last is not None:
            self.lost += (msg.get_seq() - last - 1) % 256
        self._last_seq[key] = msg.get_seq()

    def mark(self) -> int:
        """The index the next message will get: pass it as ``since`` to later waits."""
        with self._cond:
            return len(self._records)

    def records(self, kinds: str | Iterable[str] | None = None, since: int = 0) -> list[Record]:
        """Recorded messages (of ``kinds``) from index ``since`` on."""
        wanted = {kinds} if isinstance(kinds, str) else (set(kinds) if kinds is not None else None)
        with self._cond:
            chosen = self._records[since:]
        return [r for r in chosen if wanted is None or r.kind in wanted]

    def messages(self, kinds: str | Iterable[str] | None = None, since: int = 0) -> list:
        return [r.msg for r in self.records(kinds, since)]

    def wait_record(self, kinds: str | Sequence[str], condition: Callable[[object], bool] = lambda m: True,
                    timeout: float = 10.0, since: int | None = None, what: str | None = None) -> Record:
        """The first record of one of ``kinds`` from index ``since`` (default: now) on whose
        message satisfies ``condition``; fail at the deadline."""
        wanted = {kinds} if isinstance(kinds, str) else set(kinds)
        start = self.mark() if since is None else since
        deadline = time.monotonic() + timeout
        with self._cond:
            scanned = start
            while True:
                for rec in self._records[scanned:]:
                    if rec.kind in wanted and condition(rec.msg):
                        return rec
                scanned = len(self._records)
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise AssertionError(f"no {what or ' or '.join(sorted(wanted))} within {timeout:g} s")
                self._cond.wait(remaining)

    def wait_for(self, kind: str | Sequence[str], condition: Callable[[object], bool] = lambda m: True,
                 timeout: float = 10.0, since: int | None = None, what: str | None = None):
        """As :meth:`wait_record`, returning the message."""
        return self.wait_record(kind, condition, timeout, since, what).msg

    def statustexts(self, since: int = 0) -> list[str]:
        """STATUSTEXT texts from ``since`` on, MAVLink 2 chunks reassembled."""
        texts: list[str] = []
        chunks: dict[int, list[str]] = {}
        for msg in self.messages("STATUSTEXT", since):
            text = msg.text if isinstance(msg.text, str) else msg.text.decode("ascii", "replace")
            if msg.id == 0:
                texts.append(text)
                continue
            parts = chunks.setdefault(msg.id, [])
            parts.append(text)
            if len(text) < 50:
                texts.append("".join(chunks.pop(msg.id)))
        return texts + ["".join(p) for p in chunks.values()]

    def wait_text(self, pattern: str, timeout: float = 10.0, since: int = 0) -> str:
        """The first STATUSTEXT matching regex ``pattern`` (from ``since``)."""
        regex = re.compile(pattern)
        return wait_until(lambda: next((t for t in self.statustexts(since) if regex.search(t)), None),
                          timeout, f"STATUSTEXT /{pattern}/; got {self.statustexts(since)}")

    def for_me(self, msg) -> bool:
        """Whether ``msg`` is addressed to this monitor (or to everybody)."""
        return getattr(msg, "target_system", 0) in (0, self.sysid)

    # -- sending ----------------------------------------------------------------
    @property
    def mav(self):
        return self.conn.mav

    def command(self, target: int, command: int, *params: float, confirmation: int = 0,
                timeout: float = 10.0):
        """Send COMMAND_LONG and return its COMMAND_ACK."""
        p = list(params) + [0.0] * (7 - len(params))
        since = self.mark()
        self.mav.command_long_send(target, 1, command, confirmation, *p)
        return self.wait_for("COMMAND_ACK", lambda m: self.for_me(m) and m.command == command, timeout, since,
                             what=f"COMMAND_ACK for command {command}")

    def send_raw(self, data: bytes) -> None:
        """Write raw bytes to the vehicle (its last known address)."""
        self.conn.write(data)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.conn.close()


PREARM_BIT = M.MAV_SYS_STATUS_PREARM_CHECK


def wait_ready(monitor: Monitor, timeout: float = 30.0) -> None:
    """Wait for SYS_STATUS to report the pre-arm checks passing (position and home known)."""
    monitor.wait_for("SYS_STATUS", lambda m: m.onboard_control_sensors_health & PREARM_BIT,
                     timeout, since=0, what="SYS_STATUS with the pre-arm checks passing")


@dataclass(frozen=True)
class Item:
    """A mission item as a ground station writes it (degrees, metres)."""

    command: int
    lat: float = 0.0
    lon: float = 0.0
    alt: float = 0.0
    frame: int = M.MAV_FRAME_GLOBAL_RELATIVE_ALT
    params: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    autocontinue: int = 1


def upload_mission(monitor: Monitor, target: int, items: Sequence[Item], timeout: float = 10.0,
                   mission_type: int = M.MAV_MISSION_TYPE_MISSION):
    """The mission protocol upload as a ground station does it; returns the MISSION_ACK."""
    since = monitor.mark()
    monitor.mav.mission_count_send(target, 1, len(items), mission_type)
    deadline = time.monotonic() + timeout
    scanned = since
    while True:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise AssertionError(f"mission upload of {len(items)} items: no MISSION_ACK in {timeout:g} s")
        rec = monitor.wait_record(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"),
                                  monitor.for_me, timeout=remaining, since=scanned)
        scanned, msg = rec.index + 1, rec.msg
        if msg.get_type() == "MISSION_ACK":
            return msg
        it = items[msg.seq]
        x, y = (int(round(it.lat * 1e7)), int(round(it.lon * 1e7))) if it.frame in _GLOBAL else \
            (int(it.lat), int(it.lon))
        monitor.mav.mission_item_int_send(target, 1, msg.seq, it.frame, it.command, int(msg.seq == 0),
                                          it.autocontinue, *it.params, x, y, it.alt, mission_type)


_GLOBAL = {M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
           M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_FRAME_GLOBAL_TERRAIN_ALT,
           M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT}


def download_mission(monitor: Monitor, target: int, timeout: float = 10.0,
                     mission_type: int = M.MAV_MISSION_TYPE_MISSION) -> list:
    """MISSION_REQUEST_LIST → every MISSION_ITEM_INT (one request at a time) → ACK."""
    since = monitor.mark()
    monitor.mav.mission_request_list_send(target, 1, mission_type)
    count = monitor.wait_for("MISSION_COUNT", lambda m: monitor.for_me(m) and m.mission_type == mission_type,
                             timeout, since).count
    items = []
    for seq in range(count):
        since = monitor.mark()
        monitor.mav.mission_request_int_send(target, 1, seq, mission_type)
        items.append(monitor.wait_for("MISSION_ITEM_INT", lambda m, s=seq: monitor.for_me(m) and m.seq == s,
                                      timeout, since))
    monitor.mav.mission_ack_send(target, 1, M.MAV_MISSION_ACCEPTED, mission_type)
    return items


class AutopilotProcess:
    """``python -m autopilot.cli`` with a monitor link, started and stopped cleanly.

    Parameters
    ----------
    workdir : Path
        Where stdout/stderr logs are written.
    frame : ``"heli"`` or ``"plane"``
    sysid, speedup, seed : as the CLI options
    client_ports : sequence of int
        Extra ``udpout:127.0.0.1:PORT`` links (for MAVSDK, MAVProxy, ...).
    args : sequence of str
        More CLI arguments (``--params FILE``, ``--wind ...``). On-board logs go
        to ``workdir`` unless ``--log-dir`` or ``--no-logs`` is given.
    start_timeout : float
        Wall seconds to wait for the first HEARTBEAT (a cold numba cache compiles
        the airframe first: about 10 s here).
    """

    def __init__(self, workdir: Path, frame: str = "heli", sysid: int = 1,
                 speedup: float = DEFAULT_SPEEDUP, seed: int = 1,
                 client_ports: Sequence[int] = (), args: Sequence[str] = (),
                 start_timeout: float = 60.0):
        self.frame = frame
        self.sysid = sysid
        self.speedup = speedup
        self.monitor = Monitor()
        links = [self.monitor.port, *client_ports]
        self.command = [sys.executable, "-m", "autopilot.cli", "--frame", frame, "--sysid", str(sysid),
                        "--speedup", f"{speedup:g}", "--seed", str(seed)]
        for port in links:
            self.command += ["--mavlink", f"udpout:127.0.0.1:{port}"]
        stem = f"autopilot-{frame}-{sysid}-{self.monitor.port}"
        if not any(a in ("--log-dir", "--no-logs") for a in args):
            # on-board logs of this test's vehicle only, removed with the test's tmp_path
            self.command += ["--log-dir", str(workdir / f"{stem}-logs")]
        self.command += list(args)
        workdir.mkdir(parents=True, exist_ok=True)
        self.stdout_path = workdir / f"{stem}.out"
        self.stderr_path = workdir / f"{stem}.err"
        self._stdout = open(self.stdout_path, "wb")
        self._stderr = open(self.stderr_path, "wb")
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen(self.command, stdout=self._stdout, stderr=self._stderr,
                                     stdin=subprocess.DEVNULL, cwd=REPO, env=env,
                                     preexec_fn=_die_with_parent)
        self.exit_code: int | None = None
        try:
            self.heartbeat = wait_until(self._first_heartbeat, start_timeout,
                                        f"the first HEARTBEAT of {' '.join(self.command)}")
        except BaseException:
            self.kill()
            raise

    def _first_heartbeat(self):
        if self.proc.poll() is not None:
            raise AssertionError(f"autopilot exited with {self.proc.returncode} before its first "
                                 f"heartbeat; stderr:\n{self.stderr()}")
        beats = [m for m in self.monitor.messages("HEARTBEAT")
                 if m.get_srcSystem() == self.sysid and m.get_srcComponent() == 1]
        return beats[0] if beats else None

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None

    def stderr(self) -> str:
        self._stderr.flush()
        return self.stderr_path.read_text(errors="replace")

    def assert_answering(self, timeout: float = 10.0, retry: float = 1.0) -> None:
        """The process is running and still answers a request for AUTOPILOT_VERSION.

        The request is repeated every ``retry`` s, as a ground station does: after a
        flood the kernel may have dropped datagrams from a full receive buffer.
        """
        deadline = time.monotonic() + timeout
        while True:
            assert self.alive, f"autopilot died (exit {self.proc.returncode}); stderr:\n{self.stderr()}"
            try:
                ack = self.monitor.command(self.sysid, M.MAV_CMD_REQUEST_MESSAGE,
                                           M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                                           timeout=min(retry, max(0.05, deadline - time.monotonic())))
            except AssertionError:
                if time.monotonic() >= deadline:
                    raise AssertionError(f"autopilot alive but not answering for {timeout:g} s") from None
                continue
            assert ack.result == M.MAV_RESULT_ACCEPTED
            return

    def stop(self, timeout: float = 20.0) -> str:
        """SIGTERM, wait, and check a clean exit; returns stderr. Idempotent."""
        if self.exit_code is None:
            if self.proc.poll() is None:
                self.proc.send_signal(signal.SIGTERM)
                try:
                    self.proc.wait(timeout)
                except subprocess.TimeoutExpired:
                    self.kill()
                    raise AssertionError(f"autopilot ignored SIGTERM for {timeout:g} s") from None
            self.exit_code = self.proc.returncode
            self._close_files()
        err = self.stderr_path.read_text(errors="replace")
        assert self.exit_code == 0, f"autopilot exit status {self.exit_code}; stderr:\n{err}"
        assert "Traceback" not in err, f"traceback on autopilot stderr:\n{err}"
        return err

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)
        self.exit_code = self.proc.returncode if self.exit_code is None else self.exit_code
        self._close_files()

    def _close_files(self) -> None:
        self.monitor.close()
        for f in (self._stdout, self._stderr):
            if not f.closed:
                f.close()


class MavproxyProcess:
    """``mavproxy.py`` on ``udpin:127.0.0.1:PORT``, driven through its standard input.

    MAVProxy's interactive shell reads commands line by line from a pipe as from a
    terminal; its output (merged stderr) is read by a thread into a list so tests
    can wait for markers such as ``Received 80 parameters``. Only the modules the
    tests need are loaded (no GUI modules), state goes to ``state_dir``, and the
    process is killed by :meth:`close` whatever happened.
    """

    MODULES = "ftp,param,wp,mode,cmdlong,arm,misc"

    def __init__(self, port: int, state_dir: Path, modules: str = MODULES, source_system: int = 250,
                 extra_args: Sequence[str] = ()):
        exe = Path(sys.executable).with_name("mavproxy.py")
        command = [sys.executable, str(exe)] if exe.exists() else ["mavproxy.py"]
        self.source_system = source_system
        self.command = command + [f"--master=udpin:127.0.0.1:{port}", f"--state-basedir={state_dir}",
                                  f"--default-modules={modules}", f"--source-system={source_system}",
                                  *extra_args]
        self.proc = subprocess.Popen(self.command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, bufsize=1, cwd=state_dir,
                                     env=dict(os.environ, PYTHONUNBUFFERED="1"),
                                     preexec_fn=_die_with_parent)
        self.state_dir = state_dir
        self.lines: list[str] = []
        self._lock = threading.Lock()
        self._reader = threading.Thread(target=self._read, name="mavproxy-stdout", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            with self._lock:
                self.lines.append(line.rstrip("\n"))

    def mark(self) -> int:
        with self._lock:
            return len(self.lines)

    def output(self, since: int = 0) -> str:
        with self._lock:
            return "\n".join(self.lines[since:])

    def send(self, command: str) -> int:
        """Type ``command``; returns the output mark from before it."""
        since = self.mark()
        assert self.proc.poll() is None, f"MAVProxy exited early:\n{self.output()}"
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()
        return since

    def expect(self, pattern: str, timeout: float = 15.0, since: int = 0) -> re.Match:
        """Wait for regex ``pattern`` in the output from line ``since`` on."""
        regex = re.compile(pattern)

        def found():
            if self.proc.poll() is not None and not regex.search(self.output(since)):
                raise AssertionError(f"MAVProxy exited ({self.proc.returncode}) without /{pattern}/:\n"
                                     f"{self.output()}")
            return regex.search(self.output(since))

        try:
            return wait_until(found, timeout, f"MAVProxy output /{pattern}/")
        except AssertionError as exc:
            raise AssertionError(f"{exc}\n--- MAVProxy output ---\n{self.output()}") from None

    def close(self, timeout: float = 5.0) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.close()  # end of input: MAVProxy's shell exits
            except OSError:
                pass
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self._reader.join(timeout=2)
