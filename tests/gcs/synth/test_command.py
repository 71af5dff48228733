import argparse
import json

import pytest

from gcs.files.param_file import read_param_file
from gcs.synth import command

W2HAT = {"num": [0.25, 0.7033 - 5.0, 0.4688 - 14.066, -9.376],
         "den": [0.002, 0.09 + 0.04, 1 + 1.8, 20]}


def _parse(argv):
    parser = argparse.ArgumentParser()
    command.add_parser(parser.add_subparsers(dest="cmd"))
    return parser.parse_args(["synth", *argv])


def _model(tmp_path, **extra):
    doc = {"plant": {"num": [8, 22.16], "den": [2, 51.2, 34.5, 112.5]}, "w2hat": W2HAT, "dt": 0.01}
    doc.update(extra)
    path = tmp_path / "model.json"
    path.write_text(json.dumps(doc))
    return path


def test_cli_hinf_exports(tmp_path, capsys):
    out = tmp_path / "k.param"
    args = _parse([str(_model(tmp_path)), "--method", "hinf", "--delta", "0.03", "--hbar",
                   "0.01", "--out", str(out)])
    assert command.run(args) == 0, capsys.readouterr()
    p = read_param_file(out)
    assert "SSC_CRC" in p and p["SSC_ORDER"] >= 1


def test_cli_pid_and_preview(tmp_path, capsys):
    out = tmp_path / "pid.param"
    args = _parse([str(_model(tmp_path)), "--method", "pid", "--crossover", "0.5", "--out", str(out)])
    assert command.run(args) == 0, capsys.readouterr()
    assert set(read_param_file(out)) == {"PID_P", "PID_I", "PID_D", "PID_FLTD"}
    out2 = tmp_path / "prv.param"
    args = _parse([str(_model(tmp_path)), "--method", "preview", "--np", "100", "--out", str(out2)])
    assert command.run(args) == 0, capsys.readouterr()
    assert read_param_file(out2)["PRV_N"] <= 100


@pytest.mark.parametrize("doc, word", [
    ({"plant": {"num": [1, 2, 3], "den": [1, 1]}}, "improper"),
    ({"plant": {"num": [[1], [2]], "den": [1, 1]}}, "1-D"),
    ({"model": {}}, "plant"),
])
def test_cli_bad_model_writes_nothing(tmp_path, capsys, doc, word):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    out = tmp_path / "k.param"
    assert command.run(_parse([str(path), "--method", "pid", "--crossover", "1", "--out", str(out)])) == 2
    assert word in capsys.readouterr().err
    assert not out.exists()


def test_cli_unmeetable_spec_writes_nothing(tmp_path, capsys):
    out = tmp_path / "k.param"
    args = _parse([str(_model(tmp_path)), "--method", "mixed", "--delta", "0.03", "--hbar",
                   "0.01", "--region", "halfplane:0.5", "--out", str(out)])
    assert command.run(args) == 2
    assert "region" in capsys.readouterr().err
    assert not out.exists()
