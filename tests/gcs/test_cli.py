"""The ``gcs`` command in-process: exit codes and one-line errors, never a traceback."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

import gcs.vehicle
from gcs.cli import ExitCode, main
from gcs.files.param_file import read_param_file, write_param_file
from gcs.files.plan import Plan, read_plan, write_plan
from gcs.files.wpl import read_wpl
from gcs.mission_item import MissionItem
from tests.gcs.fake_vehicle import FakeVehicle

pytestmark = pytest.mark.timeout(120)


@pytest.fixture
def peer(gcs_port):
    with FakeVehicle(("127.0.0.1", gcs_port)) as p:
        yield p


@pytest.fixture
def plan_file(tmp_path):
    items = [MissionItem(command=mavlink.MAV_CMD_NAV_TAKEOFF, z=15.0)]
    items += [MissionItem(x=round(-35.3632 + i * 1e-4, 7), y=149.1652, z=15.0) for i in range(5)]
    items.append(MissionItem(command=mavlink.MAV_CMD_NAV_LAND, x=-35.3632, y=149.1652))
    path = tmp_path / "m.plan"
    write_plan(path, Plan(items=items, home=(-35.3632, 149.1652, 584.0)))
    return path


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, out, err


def link(port):
    return ["--connect", f"udpin:127.0.0.1:{port}", "--sysid", "1", "--wait", "5"]


def test_mission_upload_and_download(capsys, gcs_port, peer, plan_file, tmp_path):
    code, out, _ = run(capsys, "mission", "upload", plan_file, *link(gcs_port))
    assert code == 0 and "uploaded 8 mission items" in out
    assert len(peer.missions[0]) == 8
    out_plan, out_wpl = tmp_path / "back.plan", tmp_path / "back.waypoints"
    assert run(capsys, "mission", "download", out_plan, *link(gcs_port))[0] == 0
    assert run(capsys, "mission", "download", out_wpl, *link(gcs_port))[0] == 0
    assert read_plan(out_plan).items == read_plan(plan_file).items
    assert len(read_wpl(out_wpl)) == 8


def test_mission_fly_succeeds(capsys, gcs_port, peer, plan_file):
    code, out, err = run(capsys, "mission", "fly", plan_file, *link(gcs_port), "--timeout", "30")
    assert code == 0, err
    assert "mission complete (7 items), landed" in out and "item 7/7" in err
    assert not peer.armed and peer.landed


def test_mission_fly_reports_rejection(capsys, gcs_port, peer, plan_file):
    peer.deny_commands[mavlink.MAV_CMD_COMPONENT_ARM_DISARM] = mavlink.MAV_RESULT_DENIED
    code, _, err = run(capsys, "mission", "fly", plan_file, *link(gcs_port))
    assert code == ExitCode.FAILED
    assert err.splitlines()[-1] == "gcs: error: MAV_CMD_COMPONENT_ARM_DISARM: MAV_RESULT_DENIED"


def test_mission_fly_reports_link_loss(capsys, gcs_port, peer, plan_file, monkeypatch):
    monkeypatch.setattr(gcs.vehicle, "LINK_LOST_AFTER", 1.0)
    peer.item_period = 0.3
    original = peer._fly_step

    def vanish_mid_mission():
        original()
        if peer.mission_seq >= 4:
            peer.silent = True  # stops answering and sending, like a dead radio

    peer._fly_step = vanish_mid_mission
    code, _, err = run(capsys, "mission", "fly", plan_file, *link(gcs_port), "--timeout", "20")
    assert code == ExitCode.NO_VEHICLE and "lost" in err.splitlines()[-1], err
    assert "item 3/7" in err


def test_params_get_set_save_load_diff(capsys, gcs_port, peer, tmp_path):
    name = peer.param_names[3]
    code, out, _ = run(capsys, "params", "set", name, "77", *link(gcs_port))
    assert code == 0 and peer.params[name][0] == 77
    code, out, _ = run(capsys, "params", "get", name, *link(gcs_port))
    assert code == 0 and out.split() == [name, "77"]
    saved = tmp_path / "all.param"
    assert run(capsys, "params", "save", saved, *link(gcs_port))[0] == 0
    values = read_param_file(saved)
    qgc = tmp_path / "all.params"  # QGC's style, chosen by the extension
    assert run(capsys, "params", "save", qgc, *link(gcs_port))[0] == 0
    assert qgc.read_text().startswith("# Onboard parameters for Vehicle 1")
    assert read_param_file(qgc) == values
    assert len(values) == 20 and values[name] == 77
    assert run(capsys, "params", "diff", saved, *link(gcs_port))[0] == 0
    values[name] = 5
    write_param_file(saved, values)
    code, out, _ = run(capsys, "params", "diff", saved, *link(gcs_port))
    assert code == ExitCode.FAILED and f"{name}" in out and "1 differences" in out
    code, out, _ = run(capsys, "params", "load", saved, *link(gcs_port))
    assert code == 0 and "set 1 parameters" in out and peer.params[name][0] == 5


def test_params_load_refuses_unknown_names(capsys, gcs_port, peer, tmp_path):
    path = tmp_path / "x.param"
    path.write_text("NOT_ON_VEHICLE 1\n")
    code, _, err = run(capsys, "params", "load", path, *link(gcs_port))
    assert code == ExitCode.FAILED and "NOT_ON_VEHICLE" in err


def test_params_diff_two_files_offline(capsys, tmp_path):
    a, b = tmp_path / "a.param", tmp_path / "b.param"
    a.write_text("X 1\nY 2\n")
    b.write_text("X,1\nY,3\n")
    code, out, _ = run(capsys, "params", "diff", a, b)
    assert code == ExitCode.FAILED and "Y" in out and "X " not in out


@pytest.mark.parametrize("argv, code, words", [
    (["mission", "upload", "PLAN", "--connect", "udpin:127.0.0.1:notaport"], 2, "not a number"),
    (["mission", "upload", "PLAN", "--connect", "carrier-pigeon"], 2, "bad connection string"),
    (["mission", "upload", "PLAN", "--connect", "udpin:127.0.0.1:PORT", "--wait", "0.2"], 3, "no vehicle"),
    (["mission", "frobnicate"], 2, "invalid choice"),
    ([], 2, "missing command"),
])
def test_usage_and_connection_errors(capsys, gcs_port, tmp_path, argv, code, words):
    plan = tmp_path / "m.plan"
    write_plan(plan, Plan(items=[MissionItem(z=10.0)], home=(1.0, 2.0, 3.0)))
    argv = [a.replace("PLAN", str(plan)).replace("PORT", str(gcs_port)) for a in argv]
    got, _, err = run(capsys, *argv)
    assert got == code and words in err and err.startswith("gcs: error: ")


def test_unreadable_and_malformed_files(capsys, gcs_port, peer, tmp_path):
    code, _, err = run(capsys, "mission", "upload", tmp_path / "missing.plan", *link(gcs_port))
    assert code == ExitCode.BAD_INPUT and "missing.plan" in err
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\tx\t2\t3\t1\n")
    code, _, err = run(capsys, "mission", "upload", bad, *link(gcs_port))
    assert code == ExitCode.BAD_INPUT and "line 2" in err and "'x'" in err


def test_port_in_use_is_one_line(capsys, gcs_port, tmp_path):
    import socket
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", gcs_port))
        code, _, err = run(capsys, "params", "get", "X", "--connect", f"udpin:127.0.0.1:{gcs_port}")
    assert code == ExitCode.BAD_INPUT and "cannot open" in err


@pytest.mark.parametrize("argv, code", [
    (["synth", "{missing}", "--method", "hinf", "--out", "{out}"], 2),
    (["ident", "{missing}", "--input", "RCOU.C1", "--output", "ATT.Roll", "--out", "{out}"], 1),
])
def test_offline_commands_are_wired_and_fail_in_one_line(tmp_path, capsys, argv, code):
    """`gcs ident` and `gcs synth` reach their own code and refuse a missing file cleanly."""
    from gcs.cli import main

    args = [a.format(missing=tmp_path / "nope.json", out=tmp_path / "out") for a in argv]
    assert main(args) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope.json" in err[0]
    assert not (tmp_path / "out").exists()
