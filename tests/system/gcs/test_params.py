"""Parameter download from the real autopilot is complete and exact, for heli and plane.

What the ground station downloads is checked against two sources with no ``gcs`` code
in them: the vehicle's own answers to PARAM_REQUEST_READ (by name and by index, read by
a plain pymavlink monitor) and the ``--params`` file the autopilot rewrites atomically
after a set. Count, names, types and values (at float32, what MAVLink carries) match.

The same helicopter then serves the command line, as subprocesses on a link of their own:
``gcs params save`` writes every parameter, ``gcs params diff`` names what an edited
file changes (exit 1) and nothing once ``gcs params load`` has set it (exit 0; the
monitor and the vehicle's file agree), and ``gcs mission download`` writes a ``.plan``
holding the uploaded 100-item mission field for field.
"""

import math
from pathlib import Path

import pytest

from gcs.cli import ExitCode
from gcs.files.param_file import write_param_file
from gcs.files.plan import read_plan
from gcs.link.codec import mavlink
from tests.system.gcs.support import (f32, free_udp_port, make_mission, mission_differences,
                                      run_gcs, wait_until)


def read_param_file(path):
    values = {}
    for line in Path(path).read_text().splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            name, value = line.replace(",", " ").split()[:2]
            values[name] = float(value)
    return values


# in range on both airframes: one float and one integer parameter
CHANGES = {"BATT_CAPACITY": 12500.0, "DISARM_DELAY": 17}
EDITS = {"BATT_CAPACITY": 9000.0, "DISARM_DELAY": 12}  # then loaded from a file by `gcs`


@pytest.mark.timeout(90)
@pytest.mark.parametrize("frame", ["heli", "plane"])
def test_download_matches_the_vehicle_and_its_param_file(frame, autopilot, ground_station, gcs_port,
                                                         tmp_path):
    cli_port = free_udp_port()  # a second link, for the command line
    ap = autopilot(frame, links=[f"udpout:127.0.0.1:{gcs_port}", f"udpout:127.0.0.1:{cli_port}"],
                   params_file=True)
    gs = ground_station(f"udpin:127.0.0.1:{gcs_port}")
    v = gs.vehicle(1, timeout=15)

    params = v.params.download()

    # the count and every index the vehicle reports, read independently
    reference = ap.monitor.param_list(1)
    count = next(iter(reference.values())).param_count
    assert len(params) == count == len(reference)
    assert sorted(p.index for p in params.values()) == list(range(count))
    for index, msg in reference.items():
        p = params[msg.param_id]
        assert p.index == index and p.type == msg.param_type
        assert f32(p.value) == f32(msg.param_value), msg.param_id
    # a few by name, as a GCS that trusts nothing would re-read them
    for name in sorted(params)[:: max(1, count // 8)]:
        msg = ap.monitor.read_param(1, name)
        assert f32(params[name].value) == f32(msg.param_value)
        assert params[name].index == msg.param_index and msg.param_count == count
    int_params = [p for p in params.values() if p.type != mavlink.MAV_PARAM_TYPE_REAL32]
    assert int_params and all(isinstance(p.value, int) for p in int_params)  # C-cast decoded

    # a set is echoed, persisted atomically, and the file agrees with a fresh download
    assert params["DISARM_DELAY"].type != mavlink.MAV_PARAM_TYPE_REAL32
    for name, value in CHANGES.items():
        assert params[name].value != value
        assert v.params.set(name, value).value == value
        assert f32(ap.monitor.read_param(1, name).param_value) == value
    saved = wait_until(lambda: ap.params_path.exists() and read_param_file(ap.params_path),
                       10, "the autopilot's --params file")
    assert all(saved[n] == value for n, value in CHANGES.items())
    after = v.params.download()
    assert set(saved) == set(after) and len(saved) == count
    for n, p in after.items():
        assert f32(saved[n]) == f32(p.value), n
    assert all(after[n].value == value for n, value in CHANGES.items())
    assert not list(ap.params_path.parent.glob("*.tmp")), "temporary file left behind"
    assert all(math.isfinite(p.value) for p in after.values())

    if frame == "heli":  # the command line runs the same code for either airframe
        _command_line(ap, v, after, f"udpin:127.0.0.1:{cli_port}", tmp_path)


def _command_line(ap, v, params, url, tmp_path):
    """`gcs params save|diff|load` and `gcs mission download` against the same vehicle."""
    link = ["--connect", url, "--sysid", 1]

    def gcs(*args, code=ExitCode.OK):
        result = run_gcs(*args, *link)
        assert result.returncode == code and "Traceback" not in result.stderr, result.stderr
        return result.stdout.splitlines()

    saved, edited = tmp_path / "saved.param", tmp_path / "edited.param"
    assert gcs("params", "save", saved)[-1] == f"saved {len(params)} parameters to {saved}"
    on_file = read_param_file(saved)
    assert set(on_file) == set(params)
    assert all(f32(on_file[n]) == f32(p.value) for n, p in params.items())

    write_param_file(edited, {**on_file, **EDITS})
    lines = gcs("params", "diff", edited, code=ExitCode.FAILED)
    assert lines[-1] == f"{len(EDITS)} differences"
    shown = {}
    for line in lines[:-1]:  # NAME FILE=value vehicle=value
        name, ours, theirs = line.split()
        shown[name] = (float(ours.rpartition("=")[2]), float(theirs.removeprefix("vehicle=")))
    assert shown == {n: (value, params[n].value) for n, value in EDITS.items()}
    assert gcs("params", "load", edited)[-1] == \
        f"set {len(EDITS)} parameters ({len(on_file) - len(EDITS)} already equal)"
    for name, value in EDITS.items():
        assert f32(ap.monitor.read_param(1, name).param_value) == value
    wait_until(lambda: all(read_param_file(ap.params_path).get(n) == value
                           for n, value in EDITS.items()), 10, "the loaded values in --params")
    assert gcs("params", "diff", edited) == ["0 differences"]

    state = v.wait_for(lambda s: s.has_home, 10, "HOME_POSITION")
    mission = make_mission((state.home_latitude_deg, state.home_longitude_deg,
                            state.home_altitude_msl), 100)
    assert v.mission.upload(mission) == 100
    plan = tmp_path / "downloaded.plan"
    assert gcs("mission", "download", plan)[-1] == f"downloaded 100 mission items to {plan}"
    back = read_plan(plan).mission_items()
    assert len(back) == 100 and not mission_differences(mission[1:], back[1:])
