"""Mission and parameter files: exact round trips and errors that name line and field."""

import json
import math
import random

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.errors import FileFormatError
from gcs.files import read_mission_file
from gcs.files.param_file import (format_param_text, parse_param_text, read_param_file,
                                  style_for_path, write_param_file)
from gcs.files.plan import Plan, parse_plan, read_plan, write_plan
from gcs.files.wpl import parse_wpl, read_wpl, write_wpl
from gcs.mission_item import MissionItem, renumber

pytestmark = pytest.mark.timeout(120)


def mission(n, seed=0):
    rng = random.Random(seed)
    cmds = [mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_LOITER_TIME,
            mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.MAV_CMD_NAV_TAKEOFF]
    out = []
    for i in range(n):
        out.append(MissionItem(
            seq=i, frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, command=rng.choice(cmds),
            autocontinue=1, param1=rng.uniform(0, 10), param2=float(rng.randint(0, 5)),
            param3=0.0, param4=math.nan if i % 7 == 0 else rng.uniform(-180, 180),
            x=round(rng.uniform(-60, 60), 7), y=round(rng.uniform(-180, 180), 7),
            z=rng.uniform(5, 120)))
    return out


def test_wpl_round_trips_100_items_exactly(tmp_path):
    items = mission(100)
    path = tmp_path / "m.waypoints"
    write_wpl(path, items)
    assert path.read_text().splitlines()[0] == "QGC WPL 110"
    assert "\t" in path.read_text().splitlines()[1]
    assert read_wpl(path) == items
    assert read_mission_file(path) == items


def test_plan_round_trips_100_items_exactly(tmp_path):
    items = mission(101)
    home, rest = items[0], renumber(items[1:])
    plan = Plan(items=rest, home=(home.x, home.y, home.z))
    path = tmp_path / "m.plan"
    write_plan(path, plan)
    back = read_plan(path)
    assert back.items == rest and back.home == plan.home
    uploaded = read_mission_file(path)
    assert uploaded[0].x == home.x and uploaded[1:] == [
        MissionItem(**{**it.__dict__, "seq": i + 1}) for i, it in enumerate(rest)]


def test_plan_fence_and_rally_round_trip(tmp_path):
    doc = {
        "fileType": "Plan", "version": 1,
        "mission": {"version": 2, "items": [], "plannedHomePosition": [1, 2, 3]},
        "geoFence": {"version": 2, "circles": [{"inclusion": False, "circle": {"center": [1.5, 2.5], "radius": 30}}],
                     "polygons": [{"inclusion": True, "polygon": [[1, 1], [1, 2], [2, 2]]}]},
        "rallyPoints": {"version": 2, "points": [[1.1, 2.2, 30]]},
    }
    plan = parse_plan(json.dumps(doc))
    assert [it.command for it in plan.fence] == [5001, 5001, 5001, 5004]
    assert plan.rally[0].mission_type == 2
    path = tmp_path / "f.plan"
    write_plan(path, plan)
    back = read_plan(path)
    assert back.fence == plan.fence and back.rally == plan.rally


def test_plan_errors_name_the_place():
    with pytest.raises(FileFormatError, match="line 3"):
        parse_plan('{\n"fileType": "Plan",\n oops }')
    doc = {"fileType": "Plan", "mission": {"items": [
        {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0, 0, "x", 0, 0]}]}}
    with pytest.raises(FileFormatError, match=r"mission\.items\[0\]\.params\[4\]"):
        parse_plan(json.dumps(doc))
    doc["mission"]["items"][0] = {"type": "ComplexItem", "complexItemType": "survey"}
    with pytest.raises(FileFormatError, match="ComplexItem"):
        parse_plan(json.dumps(doc))
    with pytest.raises(FileFormatError, match="fileType"):
        parse_plan("{}")


@pytest.mark.parametrize("text, line, field", [
    ("QGC WPL 100\n", 1, "header"),
    ("hello\n", 1, "header"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\n", 2, None),
    ("QGC WPL 110\n0\t1\t0\tWP\t0\t0\t0\t0\t1\t2\t3\t1\n", 2, "command"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n0\t0\t3\t16\t0\t0\t0\t0\tnorth\t2\t3\t1\n", 3, "x"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n5\t0\t3\t16\t0\t0\t0\t0\t1\t2\t3\t1\n", 3, "index"),
])
def test_wpl_errors_name_line_and_field(text, line, field):
    with pytest.raises(FileFormatError) as info:
        parse_wpl(text, "m.txt")
    assert info.value.line == line and info.value.field == field
    assert f"line {line}" in str(info.value)


def test_param_file_forms():
    text = ("# comment\nRATE_P 0.15\nSID_AXIS,7\n  ATC_RAT_RLL_I\t0.1  # trailing\n\n"
            "1\t1\tQGC_NAME\t3.5\t9\n")
    assert parse_param_text(text) == {"RATE_P": 0.15, "SID_AXIS": 7, "ATC_RAT_RLL_I": 0.1,
                                      "QGC_NAME": 3.5}


@pytest.mark.parametrize("text, line, field", [
    ("A 1\nB\n", 2, None), ("A 1\nB x\n", 2, "value"), ("A-B 1\n", 1, "name"),
    ("ABCDEFGHIJKLMNOPQ 1\n", 1, "name"), ("A 1\nA 2\n", 2, "name"), ("A nan\n", 1, "value"),
])
def test_param_file_errors(text, line, field):
    with pytest.raises(FileFormatError) as info:
        parse_param_text(text, "x.param")
    assert (info.value.line, info.value.field) == (line, field)


def test_param_file_round_trip(tmp_path):
    values = {"A_FLOAT": 0.1, "B_INT": -3, "C_BIG": 123456, "D_SMALL": 1.2345e-5}
    for style in ("mavproxy", "missionplanner", "qgc"):
        path = tmp_path / f"{style}.param"
        write_param_file(path, values, style)
        back = read_param_file(path)
        assert back["B_INT"] == -3 and back["C_BIG"] == 123456
        assert back["A_FLOAT"] == pytest.approx(0.1, rel=1e-7)
        assert back["D_SMALL"] == pytest.approx(1.2345e-5, rel=1e-7)


def test_qgc_style_is_qgcs_five_tab_separated_columns_with_the_vehicles_types(tmp_path):
    path = tmp_path / "vehicle.params"
    write_param_file(path, {"SSC_ORDER": 3, "SSC_A00": 0.95, "ARMING_CHECK": 1}, "qgc",
                     sort=False, types={"SSC_ORDER": 2}, system_id=7)
    lines = path.read_text().splitlines()
    assert lines[0] == "# Onboard parameters for Vehicle 7"
    rows = [line.split("\t") for line in lines if not line.startswith("#")]
    # QGC's loader wants exactly these columns and checks TYPE against the vehicle's
    assert rows == [["7", "1", "SSC_ORDER", "3", "2"], ["7", "1", "SSC_A00", "0.95", "9"],
                    ["7", "1", "ARMING_CHECK", "1", "6"]]
    assert read_param_file(path) == {"SSC_ORDER": 3, "SSC_A00": 0.95, "ARMING_CHECK": 1}
    assert style_for_path(path) == "qgc" and style_for_path("x.param") == "mavproxy"
    with pytest.raises(ValueError, match="unknown parameter file style"):
        format_param_text({}, "matlab")
