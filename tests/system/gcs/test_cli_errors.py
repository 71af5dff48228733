"""Bad input to the ``gcs`` command line, with the real autopilot running: one line, no traceback.

Each case is run as a subprocess and must print exactly one ``gcs: error: ...`` line on
stderr naming the problem (the connection string and why; the file, line and field; the
valid mode names; the system ids heard), exit with the documented code (2 bad input,
3 no vehicle, 1 refused by the vehicle) and leave the vehicle untouched: still disarmed,
in its first mode, with no mission and its parameters unchanged.
"""

import concurrent.futures
import json

import pytest

from gcs.files.plan import Plan, format_plan
from gcs.files.wpl import format_wpl
from tests.system.gcs.support import free_udp_port, heli_mission, home_of, run_gcs

pytestmark = pytest.mark.timeout(120)


def check(result, code, *needles):
    """Exit code `code` and a single stderr line containing every needle."""
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert "Traceback" not in result.stderr
    assert result.returncode == code, result.stderr
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("gcs: error: "), lines[0]
    for needle in needles:
        assert needle in lines[0], f"{needle!r} not in {lines[0]!r}"
    return lines[0]


def bad_files(tmp_path, home):
    """(path, the text the one-line error must contain) for unreadable mission files."""
    good = format_wpl(Plan(items=heli_mission(home), home=home).mission_items()).splitlines()
    cases = []
    wpl = list(good)
    fields = wpl[3].split("\t")
    fields[8] = "north"
    wpl[3] = "\t".join(fields)
    cases.append(("bad_field.waypoints", "\n".join(wpl), ", line 4, field 'x': 'north' is not a number"))
    wpl = list(good)
    wpl[2] = "\t".join(wpl[2].split("\t")[:-1])
    cases.append(("short_line.waypoints", "\n".join(wpl), ", line 3: expected 12 fields, found 11"))
    cases.append(("old.waypoints", "QGC WPL 100\n", ", line 1, field 'header': unsupported version"))
    plan = json.loads(format_plan(Plan(items=heli_mission(home), home=home)))
    plan["mission"]["items"][1]["params"][4] = "north"
    cases.append(("bad_param.plan", json.dumps(plan, indent=2),
                  "field 'mission.items[1].params[4]': 'north' is not a number"))
    text = format_plan(Plan(items=heli_mission(home), home=home)).splitlines()
    text.insert(6, '    "stray" token,')  # line 7: a key without its colon
    cases.append(("bad_json.plan", "\n".join(text), ", line 7: invalid JSON: Expecting ':'"))
    out = []
    for name, content, needle in cases:
        path = tmp_path / name
        path.write_text(content)
        out.append((path, needle))
    out.append((tmp_path / "missing.plan", "missing.plan: No such file or directory"))
    out.append((tmp_path, f"cannot access {tmp_path}: Is a directory"))
    return out


@pytest.mark.timeout(120)
def test_bad_input_gives_one_line_and_the_exit_code(autopilot, gcs_port, tmp_path):
    ap = autopilot("heli", links=[f"udpout:127.0.0.1:{gcs_port}"])
    home = home_of(ap)
    url = f"udpin:127.0.0.1:{gcs_port}"
    capacity = ap.monitor.read_param(1, "BATT_CAPACITY").param_value
    nobody = free_udp_port()
    closed = free_udp_port()

    # input refused before any vehicle is contacted (run side by side)
    offline = [
        (["params", "get", "BATT_CAPACITY", "--connect", "udpin:127.0.0.1:notaport"], 2,
         ["bad connection string 'udpin:127.0.0.1:notaport'", "port 'notaport' is not a number"]),
        (["params", "get", "BATT_CAPACITY", "--connect", "udpin:127.0.0.1:70000"], 2,
         ["port 70000 out of range"]),
        (["params", "get", "BATT_CAPACITY", "--connect", "carrier-pigeon:coop"], 2,
         ["bad connection string 'carrier-pigeon:coop'", "expected udpin:HOST:PORT"]),
        (["params", "get", "BATT_CAPACITY", "--connect", f"tcp:127.0.0.1:{closed}"], 2,
         [f"cannot open tcp:127.0.0.1:{closed}: connection refused"]),
        (["params", "get", "BATT_CAPACITY", "--connect", "udpout:no-such-host.invalid:14550"], 2,
         ["cannot open udpout:no-such-host.invalid:14550"]),
        (["params", "get", "BATT_CAPACITY", "--connect", "/dev/ttyNOSUCH,57600"], 2,
         ["no such device /dev/ttyNOSUCH"]),
        (["mission", "upload", tmp_path / "x.plan"], 2, ["--connect"]),
        (["mission"], 2, ["missing command"]),
    ]
    for path, needle in bad_files(tmp_path, home):
        offline.append((["mission", "fly", path, "--connect", url, "--sysid", "1"], 2,
                        [str(path.name) if path != tmp_path else str(path), needle]))
    with concurrent.futures.ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda case: run_gcs(*case[0], timeout=30), offline))
    for (args, code, needles), result in zip(offline, results):
        print(check(result, code, *needles))

    # against the vehicle (one at a time: each binds the GCS port)
    online = [
        (["params", "get", "BATT_CAPACITY", "--connect", f"udpout:127.0.0.1:{nobody}", "--wait", "2"],
         3, ["no vehicle heard within 2 s"]),
        (["params", "get", "BATT_CAPACITY", "--connect", url, "--sysid", "7", "--wait", "2"],
         3, ["no heartbeat from system 7 within 2 s; heard systems [1]"]),
        (["mode", "FLYHIGH", "--connect", url, "--sysid", "1"], 2,
         ["unknown mode 'FLYHIGH'; valid modes: ", "GUIDED", "LOITER", "RTL"]),
        (["mode", "FBWA", "--connect", url, "--sysid", "1"], 2,  # a plane mode on a heli
         ["unknown mode 'FBWA'"]),
        (["params", "get", "NO_SUCH_PARAM", "--connect", url, "--sysid", "1"], 1,
         ["no parameter 'NO_SUCH_PARAM'"]),
        (["params", "set", "BATT_CAPACITY", "lots", "--connect", url, "--sysid", "1"], 2,
         ["value 'lots' for BATT_CAPACITY is not a number"]),
        (["params", "set", "BATT_CAPACITY", "1e9", "--connect", url, "--sysid", "1"], 1,
         ["vehicle rejected BATT_CAPACITY = 1000000000.0: it kept"]),
    ]
    for args, code, needles in online:
        print(check(run_gcs(*args, timeout=30), code, *needles))

    # nothing reached the vehicle: first mode, disarmed, no mission, parameter unchanged
    hb = ap.monitor.heartbeat(1)
    assert hb.custom_mode == 0 and not hb.base_mode & 128
    assert len(ap.monitor.download_mission(1)) <= 1  # home only
    assert ap.monitor.read_param(1, "BATT_CAPACITY").param_value == capacity

    # and the same commands spelt right do work
    ok = run_gcs("mode", "guided", "--connect", url, "--sysid", "1", timeout=30)
    assert ok.returncode == 0 and "system 1 in mode GUIDED" in ok.stdout, ok.stderr
    assert ap.monitor.heartbeat(1).custom_mode == 4
