"""Leader–follower formation flight against the real autopilot, as the thesis flew it.

Three helicopters in one ``autopilot --count 3`` process (5x speed-up, light Dryden
turbulence) follow the virtual leader of ``gcs formation`` (run as a user runs it, a
process of its own: take-off, assembly, 61 s of a figure-eight at 3 m/s). The
followers' positions are read by an independent pymavlink monitor on a link of its
own (their GLOBAL_POSITION_INT, stamped with the vehicles' time_boot_ms); the leader's
position at the same vehicle time is interpolated from what it broadcast (read back
from the ground station's .tlog, stamped on the vehicles' clock as the ground station
learnt it). After settling, every follower stays within ±1 m of its commanded offset
on each axis, altitude AMSL (FOLL_ALT_TYPE 0; the thesis: −1 to 2 m). When the command
ends the leader falls silent: each follower flies on for its 3 s timeout, reports
``Follow: lost leader``, and holds: its position stops moving.

The bad-input cases run ``gcs formation`` against a second, grounded swarm and check
that nothing reached the vehicles (no parameter echo, no command acted on, modes and
arming unchanged, read by the monitor).
"""

from __future__ import annotations

import bisect
import math
import subprocess
import sys

import pytest

from gcs.cli import main as cli_main
from gcs.files.tlog import iter_tlog_packets
from gcs.formation.geometry import offset_position
from .harness import HOME, REPO, AutopilotProcess, M, free_udp_port, ned_offset, stop_all, wait_until

pytestmark = pytest.mark.timeout(120)

SPEEDUP = 5.0  # the leader reaches the followers through the ground station, whose latency
# (tens of ms on two busy cores) costs speed-up x latency x 3 m/s of offset: 10x measured up to
# 1.6 m under load, 5x up to 0.8 m
LEADER = 200
FOLLOWERS = (1, 2, 3)
# behind-left, behind-right (2 m above), ahead-left: NED metres (FOLL_OFS_X/Y/Z). The swarm
# stands on a 10 m grid (1 at home, 2 10 m east, 3 10 m north); the leader starts 5 m
# north-east of home, so each follower takes off next to its place in the formation
OFFSETS = ((-5.0, -5.0, 0.0), (-5.0, 5.0, -2.0), (5.0, -5.0, 0.0))
START = (5.0, 5.0)
PATH = "figure8:speed=3,size=25,alt=10"
ASSEMBLE = 1.0    # m: the leader sets off once every follower is this close to its place
SETTLE = 15.0     # path seconds before errors count (the ramp to 3 m/s, the first turn-in)
MEASURE = 45.0    # path seconds measured after that (most of a lap of the figure-eight)
HOLD_AFTER = 3.0  # the followers' leader timeout, vehicle s


@pytest.fixture
def swarm(tmp_path):
    started = []

    def start(count, speedup, args=()):
        port = free_udp_port()
        ap = AutopilotProcess(tmp_path / f"swarm{len(started)}", frame="heli", sysid=1,
                              speedup=speedup, seed=1, client_ports=[port],
                              args=["--count", str(count), "--no-logs", *args])
        started.append(ap)
        return ap, port

    yield start
    stop_all(started)


def positions(monitor, sysid, since=0):
    """(time_boot s, lat, lon, altitude AMSL) of every GLOBAL_POSITION_INT of `sysid`."""
    return [(m.time_boot_ms / 1000.0, m.lat * 1e-7, m.lon * 1e-7, m.alt / 1000.0)
            for m in monitor.messages("GLOBAL_POSITION_INT", since) if m.get_srcSystem() == sysid]


def leader_broadcasts(tlog):
    """What the virtual leader sent, from the ground station's .tlog: (time_boot s, lat,
    lon, altitude AMSL) of each of its GLOBAL_POSITION_INT."""
    parser = M.MAVLink(None)
    out = []
    for _, packet in iter_tlog_packets(tlog):
        for m in parser.parse_buffer(packet) or []:
            if m.get_type() == "GLOBAL_POSITION_INT" and m.get_srcSystem() == LEADER:
                out.append((m.time_boot_ms / 1000.0, m.lat * 1e-7, m.lon * 1e-7, m.alt / 1000.0))
    return out


def leader_at(broadcasts, times, t):
    """The leader's (lat, lon, altitude AMSL) at vehicle time `t`, between broadcasts."""
    i = bisect.bisect_left(times, t)
    if i == 0 or i == len(times):
        return None
    a, b = broadcasts[i - 1], broadcasts[i]
    w = (t - a[0]) / (b[0] - a[0])
    return tuple(a[k] + w * (b[k] - a[k]) for k in (1, 2, 3))


@pytest.mark.slow  # ~25 s of wall time on a quiet machine (90 s of vehicle time at 5x)
@pytest.mark.timeout(180)
def test_three_helicopters_follow_a_virtual_leader_around_a_figure_eight(swarm, tmp_path):
    ap, port = swarm(3, SPEEDUP, ["--wind", "dryden:light"])
    mon = ap.monitor
    for s in FOLLOWERS:
        mon.wait_for("SYS_STATUS", lambda m, s=s: m.get_srcSystem() == s
                     and m.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK,
                     60, since=0, what=f"vehicle {s} ready to arm")
    tlog = tmp_path / "gcs.tlog"
    # the ground station in a process of its own, as a user runs it: it takes off, waits
    # for the followers to assemble, flies the leader SETTLE + MEASURE s, then falls silent
    rc, out, err = run_formation(
        "--connect", f"udpin:127.0.0.1:{port}", "--leader", "virtual", "--leader-sysid", str(LEADER),
        "--followers", ",".join(map(str, FOLLOWERS)),
        "--offsets", ";".join(",".join(f"{v:g}" for v in o) for o in OFFSETS), "--path", PATH,
        "--origin", "{:.7f},{:.7f},{:g}".format(*offset_position(HOME[0], HOME[1], *START), HOME[2]),
        "--takeoff", "10", "--assemble", f"{ASSEMBLE:g}", "--duration", f"{SETTLE + MEASURE + 1:g}",
        "--report", "10", "--wait", "20", "--tlog", str(tlog), timeout=150)
    print(out, err)
    assert rc == 0, err
    assert "formation assembled within 1 m" in err and "leader silent" in err
    assert out.strip().splitlines()[-1].startswith("t=")  # its own error report
    since_silent = mon.mark()

    broadcasts = leader_broadcasts(tlog)
    times = [b[0] for b in broadcasts]
    moving = next(i for i, b in enumerate(broadcasts) if b[1:3] != broadcasts[0][1:3])
    begin = times[moving - 1]
    worst = {}
    for s, (x, y, z) in zip(FOLLOWERS, OFFSETS):
        errors = []
        for t, lat, lon, alt in positions(mon, s):
            if not SETTLE <= t - begin <= SETTLE + MEASURE:
                continue
            lead = leader_at(broadcasts, times, t)
            if lead is None:
                continue
            north, east = ned_offset(lat, lon, lead[0], lead[1])
            errors.append((north - x, east - y, (lead[2] - z) - alt, t - begin))
        assert len(errors) >= MEASURE * 8, f"vehicle {s}: only {len(errors)} positions"
        worst[s] = [max(abs(e[k]) for e in errors) for k in range(3)]
        at = max(errors, key=lambda e: max(map(abs, e[:3])))
        print(f"vehicle {s}: worst at path t={at[3]:.1f} s: {[round(v, 2) for v in at[:3]]}")
        rms = math.sqrt(sum(e[0] ** 2 + e[1] ** 2 for e in errors) / len(errors))
        print(f"vehicle {s}: max |error| N/E/D {[round(w, 2) for w in worst[s]]} m, "
              f"horizontal RMS {rms:.2f} m")
    gaps = [b - a for a, b in zip(times, times[1:]) if SETTLE <= a - begin <= SETTLE + MEASURE]
    assert all(max(w) <= 1.0 for w in worst.values()), (
        worst, f"longest gap between the leader's broadcasts {max(gaps):.2f} s (vehicle time)")

    # the leader fell silent when the command ended: followers hold after their 3 s timeout
    last_sent = times[-1]
    for s in FOLLOWERS:
        rec = mon.wait_record("STATUSTEXT", lambda m, s=s: m.get_srcSystem() == s
                              and "lost leader" in m.text, 15, since=0,
                              what=f"vehicle {s}: Follow: lost leader")
        assert f"lost leader {LEADER}" in rec.msg.text
        # vehicle time when it said so: its next position report
        said = mon.wait_record("GLOBAL_POSITION_INT", lambda m, s=s: m.get_srcSystem() == s,
                               5, since=rec.index).msg.time_boot_ms / 1000.0
        assert HOLD_AFTER - 0.3 <= said - last_sent <= HOLD_AFTER + 1.0, (s, said - last_sent)
    # still flying on the leader's last velocity until the timeout, then holding still
    held_from = last_sent + HOLD_AFTER + 6.0  # braking from 3 m/s overshoots ~2 m, settles in ~5 s
    wait_until(lambda: positions(mon, FOLLOWERS[0], since_silent)[-1][0] >= held_from + 5.0, 30,
               "five vehicle seconds of holding")
    for s in FOLLOWERS:
        track = positions(mon, s)
        coasting = [p for p in track if last_sent <= p[0] <= last_sent + HOLD_AFTER - 0.5]
        held = [p for p in track if held_from <= p[0] <= held_from + 5.0]
        moved = math.hypot(*ned_offset(coasting[-1][1], coasting[-1][2], coasting[0][1], coasting[0][2]))
        drift = math.hypot(*ned_offset(held[-1][1], held[-1][2], held[0][1], held[0][2]))
        assert moved > 3.0, f"vehicle {s} stopped before the timeout ({moved:.2f} m in 2.5 s)"
        assert drift < 1.0, f"vehicle {s} moved {drift:.2f} m while holding"


def run_formation(*args, timeout=60):
    """``gcs formation ...`` as a user runs it; returns (exit code, stdout, stderr)."""
    proc = subprocess.run([sys.executable, "-m", "gcs.cli", "formation", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)
    return proc.returncode, proc.stdout, proc.stderr


@pytest.mark.timeout(120)
def test_impossible_formations_are_refused_before_anything_is_sent(swarm, capsys):
    ap, port = swarm(3, 5.0)
    mon = ap.monitor
    for s in (1, 2, 3):
        mon.wait_for("HEARTBEAT", lambda m, s=s: m.get_srcSystem() == s, 30, since=0)
    url = f"udpin:127.0.0.1:{port}"
    base = ["--connect", url, "--wait", "2"]
    cases = [
        # (arguments, exit code, words in the one-line error)
        (["--leader", "virtual", "--followers", "2,3,2", "--offsets", "1,0,0;2,0,0;3,0,0"], 2,
         "duplicate follower system id(s) 2"),
        (["--leader", "2", "--followers", "2,3", "--offsets", "1,0,0;2,0,0"], 2,
         "the leader (2) is also listed as a follower"),
        (["--leader", "7", "--followers", "2,3", "--offsets", "-5,0,0;0,-5,0"], 2,
         "unknown leader id 7: no heartbeat within 2 s; heard systems 1, 2, 3"),
        (["--leader", "1", "--followers", "2,9", "--offsets", "-5,0,0;0,-5,0"], 2,
         "unknown follower id(s)"),
        (["--leader", "virtual", "--leader-sysid", "1", "--followers", "2,3",
          "--offsets", "-5,0,0;0,-5,0"], 2, "virtual leader id 1 is taken by a vehicle"),
        (["--leader", "virtual", "--followers", "2", "--offsets", "-5,0,0",
          "--path", str(REPO / "no-such-path.csv")], 2, "cannot access"),
        (["--leader", "1", "--followers", "2,3", "--offsets", "-90,-60,0;-5,0,0"], 2,
         "follower 2: offset -90,-60,0 is 108.2 m from the leader, beyond FOLL_DIST_MAX 100 m"),
    ]
    since = mon.mark()
    # the last vehicle case as a user runs it (a process of its own), the rest through the
    # same entry point in this process (the interpreter's start-up is the slow part here)
    for args, code, words in cases[:-1]:
        rc = cli_main(["formation", *base, *args])
        lines = capsys.readouterr().err.strip().splitlines()
        assert rc == code and len(lines) == 1 and words in lines[0], (args, rc, lines)
    for args, code, words in cases[-1:]:
        rc, out, err = run_formation(*base, *args)
        lines = err.strip().splitlines()
        assert rc == code and len(lines) == 1 and words in lines[0], (args, rc, err)
        assert "Traceback" not in err
    # nothing was set (a PARAM_SET is echoed with index 65535 on every link), no command
    # acted (only the ground station's requests for AUTOPILOT_VERSION/HOME were answered),
    # every vehicle still disarmed in STABILIZE
    changed = [m for m in mon.messages(("PARAM_VALUE", "COMMAND_ACK"), since)
               if (m.get_type() == "PARAM_VALUE" and m.param_index == 65535)
               or (m.get_type() == "COMMAND_ACK" and m.command != M.MAV_CMD_REQUEST_MESSAGE)]
    assert changed == [], [str(m) for m in changed]
    now = mon.mark()
    for s in (1, 2, 3):
        beat = mon.wait_for("HEARTBEAT", lambda m, s=s: m.get_srcSystem() == s, 10, since=now)
        assert beat.custom_mode == 0 and not beat.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
