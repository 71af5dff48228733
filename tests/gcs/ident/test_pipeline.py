"""``identify`` and ``gcs ident`` end to end, and the diagnoses of bad input."""

import argparse
import dataclasses
import json

import numpy as np
import pytest

from gcs.ident import command
from gcs.ident.errors import (IdentError, LowCoherenceError, MissingFieldError, NoExcitationError,
                              RecordTooShortError)
from gcs.ident.model_file import read_model
from gcs.ident.pipeline import IdentRequest, identify
from gcs.ident.report import summary_text
from gcs.logs.table import LogEvent, LogTable, Series
from tests.gcs.ident.conftest import BAND
from tests.gcs.ident.heli_data import TRUTH

pytestmark = pytest.mark.timeout(120)


def _csv(path, rec, step=4, nan_at=None, jump_at=None):
    t = rec.time[::step].copy()
    cols = [rec.lat[::step], rec.lon[::step], rec.p[::step], rec.q[::step]]
    if jump_at is not None:
        t[jump_at:] += 1.0
    lines = ["time[s],lat[],lon[],p[rad/s],q[rad/s]"]
    for k in range(t.size):
        vals = [c[k] for c in cols]
        if nan_at is not None and k == nan_at:
            vals[2] = float("nan")
        lines.append(",".join(f"{v:.9g}" for v in [t[k]] + vals))
    path.write_text("\n".join(lines) + "\n")
    return path


def _run(argv):
    parser = argparse.ArgumentParser(prog="gcs")
    sub = parser.add_subparsers()
    command.add_parser(sub)
    return command.run(parser.parse_args(["ident"] + argv))


def _two_sweep_table(flights):
    """Roll then pitch sweep in one log, each announced by SIDS and logged as SIDD."""
    series, events, offset = {}, [], 0.0
    parts = {n: ([], []) for n in ("RCOU.lat", "RCOU.lon", "RATE.p", "RATE.q", "SIDD.Targ")}
    for axis, rec in ((1, flights["roll"]), (2, flights["pitch"])):
        t = rec.time[::4] + offset
        events.append(LogEvent(offset - 0.5, "sids", {"Ax": axis, "FSt": 0.3, "FSp": 6.0}))
        for name, v in (("RCOU.lat", rec.lat), ("RCOU.lon", rec.lon), ("RATE.p", rec.p), ("RATE.q", rec.q),
                        ("SIDD.Targ", rec.lat if axis == 1 else rec.lon)):
            parts[name][0].append(t)
            parts[name][1].append(v[::4])
        offset = t[-1] + 5.0
    for name, (ts, vs) in parts.items():
        unit = "rad/s" if name.startswith("RATE") else ""
        series[name] = Series(np.concatenate(ts), np.concatenate(vs), unit)
    return LogTable(series, events, "memory", "test")


def test_greybox_from_sidd_segments(heli_flights):
    table = _two_sweep_table(heli_flights)
    req = IdentRequest(inputs=("RCOU.lat", "RCOU.lon"), outputs=("RATE.p", "RATE.q"), method="greybox",
                       band=BAND, actuator=(TRUTH.servo_wn, TRUTH.servo_zeta))
    res = identify(table, req)
    assert [s.source for s in res.segments] == ["sidd", "sidd"]
    assert abs(res.greybox.values["Lbs"] / TRUTH.Lbs - 1) < 0.1
    assert res.model.state_space["A"].shape[0] == 12  # 8 rigid/flapping + 2 × 2 servo states
    assert res.model.figures["J_avg"] < 50


def test_cli_freq_writes_model_and_report(tmp_path, heli_flights, capsys):
    log = _csv(tmp_path / "roll.csv", heli_flights["roll"])
    out, rep = tmp_path / "m.json", tmp_path / "rep"
    code = _run([str(log), "--input", "lat", "--output", "p", "--segment", "0:40", "--band", "0.32:4.8",
                 "--orders", "0,2", "--out", str(out), "--report", str(rep)])
    assert code == 0, capsys.readouterr().err
    m = read_model(out)
    assert m.transfer_functions[0].output == "p" and m.figures["J_avg"] < 100
    assert m.outputs[0]["unit"] == "rad/s" and m.provenance["method"] == "freq"
    assert (rep / "report.md").exists() and list(rep.glob("bode_*.png"))
    assert "J =" in capsys.readouterr().out
    json.loads(out.read_text())


def test_cli_bj_reports_validation(tmp_path, heli_flights, capsys):
    log = _csv(tmp_path / "roll.csv", heli_flights["roll"], step=8)
    code = _run([str(log), "--input", "lat", "--output", "p", "--method", "bj", "--orders", "3,1,1,3,1",
                 "--rate", "50", "--report", str(tmp_path / "r")])
    assert code == 0, capsys.readouterr().err
    assert "Theil U" in capsys.readouterr().out


@pytest.mark.parametrize("argv,message", [
    (["--input", "nope", "--output", "p", "--segment", "0:40"], "'nope' is not in the log"),
    (["--input", "lat", "--output", "p", "--segment", "0:3", "--band", "0.1:2"], "too short"),
    (["--input", "lat", "--output", "p", "--segment", "40:10"], "STOP must be greater"),
])
def test_cli_errors_are_one_line(tmp_path, heli_flights, capsys, argv, message):
    log = _csv(tmp_path / "roll.csv", heli_flights["roll"])
    code = _run([str(log)] + argv)
    err = capsys.readouterr().err
    assert code in (1, 2) and message in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_bad_logs_are_diagnosed(tmp_path, heli_flights):
    rec = heli_flights["roll"]
    req = IdentRequest(inputs=("lat",), outputs=("p",), segment=(0.0, 40.0), band=(2.0, 30.0))
    from gcs.logs import read_log
    with pytest.raises(IdentError, match="NaN"):
        identify(read_log(_csv(tmp_path / "nan.csv", rec, nan_at=500)), req)
    with pytest.raises(IdentError, match="time jump"):
        identify(read_log(_csv(tmp_path / "jump.csv", rec, jump_at=2000)), req)
    quiet = LogTable({"lat": Series(rec.time, np.full(rec.time.size, 0.02)), "p": Series(rec.time, rec.p)})
    with pytest.raises(NoExcitationError):
        identify(quiet, IdentRequest(inputs=("lat",), outputs=("p",)))
    with pytest.raises(MissingFieldError):
        identify(quiet, IdentRequest(inputs=("lat",), outputs=("q",), segment=(0, 10)))
    with pytest.raises(RecordTooShortError):
        identify(read_log(_csv(tmp_path / "ok.csv", rec)),
                 IdentRequest(inputs=("lat",), outputs=("p",), segment=(0.0, 5.0), band=(0.5, 20.0)))


def test_low_coherence_is_reported(tmp_path, heli_flights):
    rec = heli_flights["roll"]
    rng = np.random.default_rng(0)

    def table(noise):
        return LogTable({"lat": Series(rec.time, rec.lat),
                         "p": Series(rec.time, rec.p + noise * rng.standard_normal(rec.time.size))})

    req = IdentRequest(inputs=("lat",), outputs=("p",), segment=(0, 40), band=(2.0, 60.0))
    res = identify(table(0.8), req)
    assert any("low coherence" in w for w in res.warnings)
    assert res.model.figures["warnings"]
    with pytest.raises(LowCoherenceError, match="γ²"):
        identify(table(5.0), req)


@pytest.mark.timeout(60)
def test_instrument_gives_the_joint_estimate_and_bad_instruments_are_named(heli_flights):
    table = _two_sweep_table(heli_flights)
    seg = table["SIDD.Targ"].time
    roll = (float(seg[0]), float(seg[seg.size // 2 - 1]))  # the first SIDD run
    req = IdentRequest(inputs=("RCOU.lat",), outputs=("RATE.p",), segment=roll, band=BAND, orders=(0, 2))
    res = identify(table, dataclasses.replace(req, instrument=("SIDD.Targ",)))
    fr = res.responses[("RCOU.lat", "RATE.p")]
    assert fr.kind == "composite-instrumental" and fr.mean_coherence(BAND) > 0.8
    assert "joint input-output" in summary_text(res)
    with pytest.raises(IdentError, match="one per input"):
        identify(table, dataclasses.replace(req, inputs=("RCOU.lat", "RCOU.lon"), instrument=("SIDD.Targ",)))
    with pytest.raises(MissingFieldError, match="'SIDD.X' is not in the log"):
        identify(table, dataclasses.replace(req, instrument=("SIDD.X",)))


@pytest.mark.timeout(60)
def test_a_family_member_without_coherent_data_is_named(heli_flights):
    # a family of two roll-rate records, the second buried in sensor noise: that member has
    # no coherent band of its own, and the diagnosis names its segment
    table = _two_sweep_table(heli_flights)
    p = table["RATE.p"]
    second = p.time > p.time[0] + 0.5 * (p.time[-1] - p.time[0])
    noisy = p.values + np.where(second, 1.0 * np.random.default_rng(3).standard_normal(p.time.size), 0.0)
    series = dict(table.series, **{"RATE.p": Series(p.time, noisy, p.unit)})
    table = LogTable(series, table.events, table.source, table.format)
    req = IdentRequest(inputs=("RCOU.lat",), outputs=("RATE.p",), method="bj")  # BJ fits the pooled data anyway
    with pytest.raises(LowCoherenceError, match=r"segment 4.* RATE.p/RCOU.lat is coherent .* excite harder"):
        identify(table, req)
