"""Tools for the ground-station acceptance tests: the real autopilot process, a monitor.

* :class:`Monitor` is a plain UDP socket with pymavlink's generated parser on a port of
  its own, read by a background thread that records every message. It is the
  *independent* observer: it reads the vehicle's parameters and mission itself, with no
  ``gcs`` code in the path, so what the ground station reports can be checked against it.
* :class:`AutopilotProcess` runs ``python -m autopilot.cli`` with one link to its monitor
  plus the links under test, waits (deadline) for the first HEARTBEAT, and on
  :meth:`~AutopilotProcess.stop` sends SIGTERM and checks a clean exit (status 0, no
  traceback on stderr).
* :func:`run_gcs` runs the ``gcs`` command line as a subprocess.
* :func:`make_mission` builds a mission whose every field survives MAVLink exactly
  (1e-7 degree positions, float32 parameters), so a round trip can be compared with ``==``.

Every wait is a poll of a condition with a deadline; nothing sleeps to synchronise.
"""

from __future__ import annotations

import math
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from dataclasses import fields
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.mission_item import MissionItem, is_global_frame, renumber
from tests.system.harness import PREARM_BIT, wait_until  # one condition wait for both harnesses

__all__ = [
    "mavlink", "REPO", "SPEEDUP", "MONITOR_SYSID", "free_udp_port", "wait_until",
    "Monitor", "AutopilotProcess", "run_gcs", "make_mission", "mission_differences",
    "f32", "offset", "heli_mission", "plane_mission", "home_of", "wire_values", "message_values",
    "arm_when_ready",
]

REPO = Path(__file__).resolve().parents[3]
_REL = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
SPEEDUP = 10.0
MONITOR_SYSID, MONITOR_COMPID = 250, 191  # not the GCS's 255/190: the vehicle keeps peers apart


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that nothing was bound to a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def f32(value):
    """`value` rounded to float32, as it travels in MAVLink float fields."""
    return struct.unpack("<f", struct.pack("<f", float(value)))[0]


class Monitor:
    """An independent MAVLink observer on its own UDP port (pymavlink parser only).

    The autopilot is started with ``--mavlink udpout:127.0.0.1:<port>`` to it; the
    monitor answers to the address the vehicle's packets came from.
    """

    def __init__(self):
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self._sock.bind(("127.0.0.1", 0))
        self._sock.settimeout(0.1)
        self.port = self._sock.getsockname()[1]
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self._encoder = mavlink.MAVLink(None, srcSystem=MONITOR_SYSID, srcComponent=MONITOR_COMPID)
        self._peer = None
        self._messages = []
        self._arrivals = []  # wall-clock (Unix) arrival time of each message
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, name=f"monitor:{self.port}", daemon=True)
        self._thread.start()

    # --- reading ------------------------------------------------------------------
    def _read(self):
        while not self._stop.is_set():
            try:
                data, addr = self._sock.recvfrom(65535)
            except (socket.timeout, OSError):
                continue
            msgs = [m for m in (self._parser.parse_buffer(data) or [])
                    if m.get_type() != "BAD_DATA"]
            now = time.time()
            with self._cond:
                self._peer = addr
                self._messages.extend(msgs)
                self._arrivals.extend([now] * len(msgs))
                self._cond.notify_all()

    def mark(self):
        """Index of the next message to arrive (pass as ``since``)."""
        with self._cond:
            return len(self._messages)

    def messages(self, kind=None, since=0):
        with self._cond:
            chosen = self._messages[since:]
        return [m for m in chosen if kind is None or m.get_type() == kind]

    def messages_between(self, start, end):
        """Messages that arrived between two Unix times."""
        with self._cond:
            pairs = list(zip(self._arrivals, self._messages))
        return [m for t, m in pairs if start <= t <= end]

    def wait_for(self, kind, condition=lambda m: True, timeout=10.0, since=None, what=None):
        """The first `kind` message from index `since` (default: now) satisfying `condition`."""
        start = self.mark() if since is None else since
        deadline = time.monotonic() + timeout
        with self._cond:
            scanned = start
            while True:
                for msg in self._messages[scanned:]:
                    if msg.get_type() == kind and condition(msg):
                        return msg
                scanned = len(self._messages)
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise AssertionError(f"monitor: no {what or kind} within {timeout:g} s")
                self._cond.wait(remaining)

    # --- sending ------------------------------------------------------------------
    def send(self, msg):
        if self._peer is None:
            raise AssertionError("monitor: nothing heard from the vehicle yet")
        self._sock.sendto(msg.pack(self._encoder), self._peer)
        self._encoder.seq = (self._encoder.seq + 1) % 256

    def request(self, msg, kind, condition, timeout=5.0, period=0.2, what=None):
        """Send `msg` (repeated every `period` s) until a matching `kind` reply arrives."""
        deadline = time.monotonic() + timeout
        while True:
            since = self.mark()
            self.send(msg)
            try:
                return self.wait_for(kind, condition, min(period, max(0.01, deadline - time.monotonic())),
                                     since, what)
            except AssertionError:
                if time.monotonic() >= deadline:
                    raise AssertionError(f"monitor: no {what or kind} within {timeout:g} s") from None

    # --- independent protocol reads ----------------------------------------------
    def read_param(self, sysid, name, timeout=5.0):
        """PARAM_REQUEST_READ by name; returns the PARAM_VALUE."""
        return self.request(
            mavlink.MAVLink_param_request_read_message(sysid, 1, name.encode(), -1), "PARAM_VALUE",
            lambda m: m.get_srcSystem() == sysid and m.param_id == name, timeout, what=f"PARAM {name}")

    def read_param_index(self, sysid, index, timeout=5.0):
        """PARAM_REQUEST_READ by index; returns the PARAM_VALUE."""
        return self.request(
            mavlink.MAVLink_param_request_read_message(sysid, 1, b"", index), "PARAM_VALUE",
            lambda m: m.get_srcSystem() == sysid and m.param_index == index, timeout,
            what=f"PARAM index {index}")

    def param_list(self, sysid, timeout=10.0):
        """Every parameter by PARAM_REQUEST_LIST (index → PARAM_VALUE); lossless loopback."""
        since = self.mark()
        self.send(mavlink.MAVLink_param_request_list_message(sysid, 1))
        first = self.wait_for("PARAM_VALUE", lambda m: m.get_srcSystem() == sysid, timeout, since)
        count = first.param_count

        def complete():
            got = {m.param_index: m for m in self.messages("PARAM_VALUE", since)
                   if m.get_srcSystem() == sysid and m.param_index < count}
            return got if len(got) == count else None

        return wait_until(complete, timeout, f"{count} PARAM_VALUE from system {sysid}")

    def heartbeat(self, sysid, timeout=5.0, since=None):
        return self.wait_for("HEARTBEAT", lambda m: m.get_srcSystem() == sysid
                             and m.get_srcComponent() == 1, timeout, since)

    def download_mission(self, sysid, timeout=10.0):
        """The vehicle's mission by the MAVLink mission protocol, as MISSION_ITEM_INT messages."""
        def mine(m):
            return (m.get_srcSystem() == sysid and m.target_system == MONITOR_SYSID
                    and m.mission_type == 0)

        count = self.request(mavlink.MAVLink_mission_request_list_message(sysid, 1, 0),
                             "MISSION_COUNT", mine, timeout, what="MISSION_COUNT").count
        items = []
        for seq in range(count):
            items.append(self.request(
                mavlink.MAVLink_mission_request_int_message(sysid, 1, seq, 0), "MISSION_ITEM_INT",
                lambda m, s=seq: mine(m) and m.seq == s, timeout, what=f"MISSION_ITEM_INT {seq}"))
        self.send(mavlink.MAVLink_mission_ack_message(sysid, 1, mavlink.MAV_MISSION_ACCEPTED, 0))
        return items

    def close(self):
        self._stop.set()
        self._thread.join(timeout=2)
        self._sock.close()


class AutopilotProcess:
    """``python -m autopilot.cli`` with a monitor link; see the module docstring.

    Parameters
    ----------
    workdir : Path
        Where stderr (and the --params file, if asked for) go.
    frame : str
    sysid : int
    links : list of str
        Connection strings besides the monitor's.
    speedup : float
    params_file : bool
        Start with ``--params workdir/autopilot-<sysid>.param``.
    extra : list of str
        More arguments (``--airborne``).
    """

    def __init__(self, workdir, frame="heli", sysid=1, links=(), speedup=SPEEDUP,
                 params_file=False, extra=(), seed=0):
        self.frame, self.sysid = frame, sysid
        workdir = Path(workdir)
        workdir.mkdir(parents=True, exist_ok=True)
        self.monitor = Monitor()
        self.params_path = workdir / f"autopilot-{sysid}.param" if params_file else None
        self.stderr_path = workdir / f"autopilot-{frame}-{sysid}.stderr"
        cmd = [sys.executable, "-m", "autopilot.cli", "--frame", frame, "--sysid", str(sysid),
               "--speedup", f"{speedup:g}", "--seed", str(seed),
               "--mavlink", f"udpout:127.0.0.1:{self.monitor.port}"]
        for link in links:
            cmd += ["--mavlink", link]
        if self.params_path is not None:
            cmd += ["--params", str(self.params_path)]
        cmd += list(extra)
        self.command = cmd
        self._stderr = open(self.stderr_path, "w")
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=self._stderr,
                                     stderr=self._stderr, cwd=workdir)
        self.stopped = False

    def wait_ready(self, timeout=30.0):
        """Wait for the first HEARTBEAT on the monitor link (fails early if the process died)."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                return self.monitor.heartbeat(self.sysid, timeout=0.25, since=0)
            except AssertionError:
                if self.proc.poll() is not None:
                    raise AssertionError(f"autopilot exited with {self.proc.returncode} before "
                                         f"its first heartbeat:\n{self.stderr()}") from None
                if time.monotonic() >= deadline:
                    raise AssertionError(f"no heartbeat from the autopilot within {timeout:g} s:\n"
                                         f"{self.stderr()}") from None

    def stderr(self):
        self._stderr.flush()
        return self.stderr_path.read_text(errors="replace")

    def stop(self, timeout=15.0):
        """SIGTERM, then check exit status 0 and no traceback (AssertionError otherwise)."""
        if self.stopped:
            return
        self.stopped = True
        try:
            if self.proc.poll() is None:
                self.proc.send_signal(signal.SIGTERM)
            try:
                code = self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                raise AssertionError(f"autopilot sysid {self.sysid} ignored SIGTERM for "
                                     f"{timeout:g} s") from None
            text = self.stderr()
            assert code == 0, f"autopilot sysid {self.sysid} exited with {code}:\n{text}"
            assert "Traceback" not in text, f"autopilot sysid {self.sysid} printed a traceback:\n{text}"
        finally:
            self.monitor.close()
            self._stderr.close()

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def arm_when_ready(vehicle, timeout=30.0):
    """Arm a `gcs.api` vehicle once its SYS_STATUS says the pre-arm checks pass (the
    estimator has converged), rather than retrying the command."""
    vehicle.wait_for(lambda s: bool(s.sensors_healthy is not None and s.sensors_healthy & PREARM_BIT),
                     timeout, "the pre-arm checks to pass")
    vehicle.arm()


def run_gcs(*args, timeout=60.0, cwd=None):
    """Run the ``gcs`` command line; returns the CompletedProcess (text)."""
    return subprocess.run([sys.executable, "-m", "gcs.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, cwd=cwd, stdin=subprocess.DEVNULL,
                          env=dict(os.environ, PYTHONUNBUFFERED="1"))


# --- missions -----------------------------------------------------------------------
def make_mission(home, count=100):
    """`count` items (item 0 home) using every command the vehicle accepts.

    Positions are whole 1e-7 degrees and parameters float32 values, so each field has
    one exact MAVLink representation and survives upload, download and both file
    formats unchanged.
    """
    lat0, lon0, alt0 = round(home[0] * 1e7), round(home[1] * 1e7), f32(home[2])
    G, REL, MIS = mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_MISSION
    items = [MissionItem(frame=G, command=mavlink.MAV_CMD_NAV_WAYPOINT, x=lat0 / 1e7, y=lon0 / 1e7,
                         z=alt0)]
    items.append(MissionItem(frame=REL, command=mavlink.MAV_CMD_NAV_TAKEOFF, param1=15.0,
                             x=lat0 / 1e7, y=lon0 / 1e7, z=20.0))
    for i in range(2, count - 1):
        lat, lon = (lat0 + 137 * i) / 1e7, (lon0 - 71 * i + (i % 7) * 13) / 1e7
        alt = f32(20.0 + 0.37 * i)
        kind = i % 6
        if kind == 0:
            it = MissionItem(frame=MIS, command=mavlink.MAV_CMD_DO_CHANGE_SPEED, param1=1.0,
                             param2=f32(4.0 + i * 0.1), param3=-1.0, x=0.0, y=0.0, z=0.0)
        elif kind == 1:
            it = MissionItem(frame=REL, command=mavlink.MAV_CMD_NAV_LOITER_TIME,
                             param1=f32(2.5 + i), param2=0.0, param3=f32(12.5), param4=1.0,
                             x=lat, y=lon, z=alt)
        elif kind == 2 and i > 10:
            it = MissionItem(frame=MIS, command=mavlink.MAV_CMD_DO_JUMP, param1=float(i - 5),
                             param2=2.0, x=0.0, y=0.0, z=0.0)
        elif kind == 3:
            it = MissionItem(frame=G, command=mavlink.MAV_CMD_NAV_WAYPOINT, param1=1.0,
                             param2=f32(2.0 + 0.1 * i), param4=f32(0.01 * i), x=lat, y=lon,
                             z=f32(alt0 + alt), autocontinue=1)
        elif kind == 4:
            it = MissionItem(frame=REL, command=mavlink.MAV_CMD_NAV_LOITER_UNLIM, param3=-30.0,
                             x=lat, y=lon, z=alt, autocontinue=0)
        else:
            it = MissionItem(frame=REL, command=mavlink.MAV_CMD_NAV_WAYPOINT, param2=f32(3.3),
                             x=lat, y=lon, z=alt)
        items.append(it)
    items.append(MissionItem(frame=REL, command=mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH))
    return renumber(items)


def offset(home, north, east):
    """(lat, lon) `north`/`east` metres from home (flat earth)."""
    return (home[0] + north / 111319.5,
            home[1] + east / (111319.5 * math.cos(math.radians(home[0]))))


def heli_mission(home):
    """Two waypoints 25 m out at 10-12 m, then RTL (which lands): a flight of seconds."""
    a, b = offset(home, 25, 0), offset(home, 25, 25)
    return [MissionItem(frame=_REL, x=a[0], y=a[1], z=10.0),
            MissionItem(frame=_REL, x=b[0], y=b[1], z=12.0),
            MissionItem(frame=_REL, command=mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)]


def plane_mission(home):
    """NAV_TAKEOFF from the ground, then three waypoints of a 350 m box at 50 m."""
    a, b, c = offset(home, 350, 0), offset(home, 350, 350), offset(home, 0, 350)
    return [MissionItem(frame=_REL, command=mavlink.MAV_CMD_NAV_TAKEOFF, param1=10.0,
                        x=0.0, y=0.0, z=40.0),
            MissionItem(frame=_REL, x=a[0], y=a[1], z=50.0),
            MissionItem(frame=_REL, x=b[0], y=b[1], z=50.0),
            MissionItem(frame=_REL, x=c[0], y=c[1], z=50.0)]


def home_of(ap, timeout=15):
    """The vehicle's HOME_POSITION (lat, lon, alt AMSL) read by its monitor."""
    msg = ap.monitor.request(
        mavlink.MAVLink_command_long_message(ap.sysid, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                             mavlink.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0),
        "HOME_POSITION", lambda m: m.get_srcSystem() == ap.sysid and m.latitude != 0, timeout,
        period=0.5, what="HOME_POSITION")
    return msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3


def mission_differences(expected, actual, skip=("current",)):
    """Field-by-field differences between two item lists, as readable lines."""
    out = []
    if len(expected) != len(actual):
        out.append(f"{len(expected)} items expected, {len(actual)} found")
    for a, b in zip(expected, actual):
        for f in fields(MissionItem):
            if f.name in skip:
                continue
            va, vb = getattr(a, f.name), getattr(b, f.name)
            same = va == vb or (isinstance(va, float) and isinstance(vb, float)
                                and math.isnan(va) and math.isnan(vb))
            if not same:
                out.append(f"item {a.seq}: {f.name} {va!r} != {vb!r}")
    return out


def wire_values(item):
    """The MISSION_ITEM_INT fields a gcs `MissionItem` travels as (what the vehicle holds)."""
    scale = 1e7 if is_global_frame(item.frame) else 1.0
    return (item.seq, item.frame, item.command, item.autocontinue, item.param1, item.param2,
            item.param3, item.param4, round(item.x * scale), round(item.y * scale), item.z)


def message_values(msg):
    """The same fields of a received MISSION_ITEM_INT."""
    return (msg.seq, msg.frame, msg.command, msg.autocontinue, msg.param1, msg.param2,
            msg.param3, msg.param4, msg.x, msg.y, msg.z)
