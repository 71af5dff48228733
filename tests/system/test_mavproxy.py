"""MAVProxy, run as a user runs it, works the autopilot.

``mavproxy.py --master=udpin:127.0.0.1:PORT`` is started with only the modules a
console session needs (ftp, param, wp, mode, cmdlong, arm, misc: no GUI) and
driven through a pipe on its standard input, its output read for markers. What
this proves, against the real ``autopilot`` process:

* MAVProxy connects ("Detected vehicle 1:1") and fetches every parameter: its
  "Received N parameters" has N = the vehicle's ``param_count``, and
  ``param save`` writes N parameters with the values the vehicle streamed;
* it first asks for ``@PARAM/param.pck`` over MAVLink FTP, the vehicle NAKs at
  once and MAVProxy falls back to PARAM_REQUEST_LIST (read from MAVProxy's own
  telemetry log, which records both directions);
* ``param set`` is applied (PARAM_VALUE echo), an out-of-range one is refused
  and MAVProxy shows the vehicle's STATUSTEXT reason;
* ``wp load`` of a ``QGC WPL 110`` file uploads it (MISSION_ACK ACCEPTED) and the
  vehicle then holds exactly that mission (downloaded again with pymavlink);
* ``mode NAME`` switches modes by name, acknowledged, and the vehicle's
  HEARTBEAT carries the ArduPilot mode number.

MAVProxy runs under a hard deadline (the test timeout) and is killed at the end.
"""

from __future__ import annotations

import re

import pytest
from pymavlink import mavutil

from .harness import DATA, MavproxyProcess, download_mission, free_udp_port, wait_ready, wait_until

pytestmark = [pytest.mark.slow, pytest.mark.timeout(150)]

MAVPROXY_SYSID = 250
MODES = {"heli": ("GUIDED", "LOITER", "ALT_HOLD", "STABILIZE"),
         "plane": ("FBWA", "GUIDED", "LOITER", "RTL", "MANUAL")}
PARAM = {"heli": ("WPNAV_SPEED", 7.5, 500.0), "plane": ("TECS_SPD_MAX", 30.0, 500.0)}


def read_waypoints(path):
    """The items of a ``QGC WPL 110`` file as tuples of numbers."""
    lines = path.read_text().splitlines()
    assert lines[0].strip() == "QGC WPL 110"
    return [tuple(float(v) for v in re.split(r"\s+", line.strip())) for line in lines[1:] if line.strip()]


@pytest.fixture
def mavproxy_session(start_autopilot, tmp_path, request):
    frame = request.param
    port = free_udp_port()
    ap = start_autopilot(frame, client_ports=[port])
    state = tmp_path / "mavproxy"
    state.mkdir()
    mp = MavproxyProcess(port, state, source_system=MAVPROXY_SYSID)
    try:
        yield frame, ap, mp
    finally:
        mp.close()


@pytest.mark.parametrize("mavproxy_session", ["heli", "plane"], indirect=True)
def test_mavproxy_params_waypoints_and_modes(mavproxy_session, tmp_path):
    frame, ap, mp = mavproxy_session
    mon = ap.monitor

    mp.expect(r"Detected vehicle 1:1", timeout=30)
    received = int(mp.expect(r"Received (\d+) parameters", timeout=30).group(1))
    # the vehicle streamed them on every link: the monitor has them too (perhaps a moment later)
    wait_until(lambda: len({m.param_id for m in mon.messages("PARAM_VALUE")}) >= received, 10,
               f"the monitor to see {received} parameters")
    streamed = {msg.param_id: msg for msg in mon.messages("PARAM_VALUE")}
    count = next(iter(streamed.values())).param_count
    assert received == count == len(streamed)
    assert sorted(m.param_index for m in streamed.values()) == list(range(count))
    assert "(ftp)" not in mp.output(), "the vehicle has no FTP: parameters must come by PARAM_VALUE"

    saved = tmp_path / "saved.parm"
    since = mp.send(f"param save {saved}")
    assert int(mp.expect(r"Saved (\d+) parameters", since=since).group(1)) == count
    values = dict(line.split()[:2] for line in saved.read_text().splitlines() if line.strip())
    assert set(values) == set(streamed)
    for name, msg in streamed.items():
        assert float(values[name]) == pytest.approx(msg.param_value, rel=1e-6, abs=1e-6), name

    # parameters: a good set is applied, a bad one refused with the vehicle's reason shown
    name, good, bad = PARAM[frame]
    since_mon = mon.mark()
    mp.send(f"param set {name} {good}")
    mon.wait_for("PARAM_VALUE", lambda m: m.param_id == name and m.param_value == pytest.approx(good),
                 since=since_mon, what=f"the PARAM_VALUE echo of {name} = {good}")
    since = mp.send(f"param fetch {name}")  # read back from the vehicle
    assert float(mp.expect(rf"{name} = (\S+)", since=since).group(1)) == pytest.approx(good)
    since = mp.send(f"param set {name} {bad}")
    mp.expect(rf"AP: rejected: {name}: .*outside range", since=since)

    # waypoints: the QGC WPL 110 file is what the vehicle then holds
    path = DATA / f"{frame}_mavproxy.waypoints"
    expected = read_waypoints(path)
    since = mp.send(f"wp load {path}")
    mp.expect(rf"Loaded {len(expected)} waypoints", since=since)
    mp.expect(r"Got MISSION_ACK: TYPE_MISSION: ACCEPTED", since=since)
    items = download_mission(mon, ap.sysid)
    assert len(items) == len(expected)
    for got, want in zip(items[1:], expected[1:]):
        seq, _current, frame_no, command, p1, p2, p3, p4, lat, lon, alt, autocontinue = want
        assert (got.seq, got.frame, got.command, got.autocontinue) == (seq, frame_no, command, autocontinue)
        assert [got.param1, got.param2, got.param3, got.param4] == pytest.approx([p1, p2, p3, p4])
        assert (got.x, got.y) == (round(lat * 1e7), round(lon * 1e7))
        assert got.z == pytest.approx(alt)

    # modes by name (position modes need the position estimate: wait as a pilot waits for GPS)
    wait_ready(mon)
    mapping = mavutil.mode_mapping_bynumber(ap.heartbeat.type)
    numbers = {v: k for k, v in mapping.items()}
    for mode in MODES[frame]:
        since, since_mon = mp.send(f"mode {mode}"), mon.mark()
        mp.expect(r"Got COMMAND_ACK: DO_SET_MODE: ACCEPTED", since=since)
        mon.wait_for("HEARTBEAT", lambda m: m.custom_mode == numbers[mode], timeout=5, since=since_mon,
                     what=f"a HEARTBEAT in {mode}")
    # MAVProxy announces a mode change at most every 2 s: the last one it shows by name
    mp.expect(rf"Mode {MODES[frame][-1]}\b", since=since)

    mp.close()
    assert_ftp_then_param_request_list(mp.state_dir / "mav.tlog", ap.sysid)


def assert_ftp_then_param_request_list(tlog, vehicle: int) -> None:
    """MAVProxy asked for @PARAM/param.pck by FTP, got a NAK, then sent PARAM_REQUEST_LIST."""
    log = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    events = []
    while (msg := log.recv_match(type=["FILE_TRANSFER_PROTOCOL", "PARAM_REQUEST_LIST"])) is not None:
        src = msg.get_srcSystem()
        if msg.get_type() == "PARAM_REQUEST_LIST":
            events.append(("list", src))
            continue
        payload = bytes(msg.payload)
        opcode, req_opcode = payload[3], payload[5]
        if src == MAVPROXY_SYSID and opcode == 4:  # OpenFileRO
            events.append(("open", src, payload[12:12 + payload[4]].decode()))
        elif src == vehicle and opcode == 129:   # NAK
            events.append(("nak", src, req_opcode))
    opens = [i for i, e in enumerate(events) if e[0] == "open" and e[2].startswith("@PARAM/param.pck")]
    naks = [i for i, e in enumerate(events) if e[0] == "nak" and e[2] == 4]
    lists = [i for i, e in enumerate(events) if e == ("list", MAVPROXY_SYSID)]
    assert opens and naks and lists, events
    assert opens[0] < naks[0] < lists[0], events
