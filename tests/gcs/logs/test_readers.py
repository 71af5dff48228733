"""Readers of .bin, .ulg, .tlog and CSV into the table with units (fixtures from tests/gcs/logs/fixtures.py)."""

import math

import numpy as np
import pytest

from gcs.errors import FileFormatError
from gcs.ident.errors import BadSamplesError, MissingFieldError
from gcs.logs import read_log
from tests.gcs.logs.fixtures import DataFlashWriter, write_tlog, write_ulog

pytestmark = pytest.mark.timeout(120)


def _bin_with_sidd(path, n=300):
    w = DataFlashWriter()
    w.define("SIDD", "Qfffffffff", "TimeUS,Time,Targ,F,Gx,Gy,Gz,Ax,Ay,Az", "ss-zkkk---", "0000000000")
    w.define("SIDS", "QBfffffff", "TimeUS,Ax,Mag,FSt,FSp,TFin,TC,TR,TFout", "s--zzssss", "000000000")
    w.define("MODE", "QMBB", "TimeUS,Mode,ModeNum,Rsn", "s---", "0---")
    w.write("MODE", 500_000, 25, 25, 0)
    w.write("SIDS", 900_000, 7, 0.1, 0.5, 5.0, 1.0, 4.0, 20.0, 1.0)
    for k in range(n):
        t = 1.0 + 0.01 * k
        w.write("SIDD", int(t * 1e6), t - 1.0, 0.1 * math.sin(3 * t), 0.5, 20 * math.sin(3 * t), 0, 0, 0, 0, -9.8)
    w.save(path)


def test_dataflash_with_sidd_units_and_events(tmp_path):
    p = tmp_path / "sweep.bin"
    _bin_with_sidd(p)
    table = read_log(p)
    assert table.format == "dataflash"
    gx = table["SIDD.Gx"]
    assert gx.unit == "rad/s"  # logged in deg/s, converted to SI
    assert gx.values[1] == pytest.approx(math.radians(20 * math.sin(3 * 1.01)), rel=1e-5)
    assert table.unit("SIDD.F") == "Hz"
    assert gx.time[0] == pytest.approx(1.0)
    kinds = [e.kind for e in table.events]
    assert "mode" in kinds and "sids" in kinds
    sids = next(e for e in table.events if e.kind == "sids")
    assert sids.data["FSt"] == pytest.approx(0.5)


def test_ulog_fixture_reads_and_round_trips_through_pyulog(tmp_path):
    from pyulog import ULog

    p = tmp_path / "rates.ulg"
    write_ulog(p, "vehicle_angular_velocity", ["xyz[0]", "xyz[1]"], [(10_000 * k, 0.01 * k, -0.5) for k in range(100)])
    table = read_log(p)
    s = table["vehicle_angular_velocity.xyz[0]"]
    assert s.time[1] == pytest.approx(0.01)
    assert s.values[10] == pytest.approx(0.1, rel=1e-6)
    again = tmp_path / "again.ulg"
    ULog(str(p)).write_ulog(str(again))  # pyulog's own writer, from the read-back object
    assert np.allclose(read_log(again)["vehicle_angular_velocity.xyz[1]"].values, -0.5)


def test_tlog_vehicle_clock_and_units(tmp_path):
    p = tmp_path / "flight.tlog"
    recs = [(1.7e9 + 0.1 * k + 0.003 * (k % 3), lambda mav, k=k: mav.attitude_encode(100 * k, 0.1, 0.2, 0.3, 0.01 * k, 0, 0))
            for k in range(40)]
    recs += [(1.7e9 + 0.05 + 0.1 * k, lambda mav: mav.heartbeat_encode(4, 3, 0, 25, 4)) for k in range(4)]
    write_tlog(p, recs)
    table = read_log(p)
    roll = table["ATTITUDE.rollspeed"]
    assert roll.unit == "rad/s"
    assert np.allclose(np.diff(roll.time), 0.1)  # vehicle clock, not the jittery arrival time
    assert table.events and table.events[0].data["mode"] == 25
    hb = table["HEARTBEAT.custom_mode"]
    assert hb.time[0] == pytest.approx(0.05, abs=0.01)  # arrival time mapped onto the boot clock


def test_csv_with_units_in_header_and_units_row(tmp_path):
    a = tmp_path / "a.csv"
    a.write_text("time[ms],p[deg/s],u[]\n" + "".join(f"{10 * k},{k},{0.5}\n" for k in range(20)))
    t = read_log(a)
    assert t["p"].unit == "rad/s" and t["p"].time[1] == pytest.approx(0.01)
    b = tmp_path / "b.csv"
    b.write_text("t,q\ns,rad/s\n" + "".join(f"{0.01 * k},{k}\n" for k in range(20)))
    assert read_log(b)["q"].unit == "rad/s"


def test_resample_to_uniform_grid_and_diagnostics(tmp_path):
    p = tmp_path / "sweep.bin"
    _bin_with_sidd(p)
    table = read_log(p)
    rec = table.resample(["SIDD.Targ", "SIDD.Gx"], rate_hz=50.0)
    assert rec.dt == pytest.approx(0.02) and rec.values.shape[1] == 2
    with pytest.raises(MissingFieldError, match="RATE.R"):
        table.resample(["RATE.R"])
    bad = tmp_path / "gap.csv"
    rows = [k * 0.01 for k in range(50)] + [2.0 + k * 0.01 for k in range(50)]
    bad.write_text("time,x\n" + "".join(f"{t},{t}\n" for t in rows))
    with pytest.raises(BadSamplesError, match="time jump"):
        read_log(bad).resample(["x"])


def test_unreadable_files(tmp_path):
    with pytest.raises(FileFormatError, match="no such file"):
        read_log(tmp_path / "missing.bin")
    junk = tmp_path / "junk.xyz"
    junk.write_bytes(b"hello")
    with pytest.raises(FileFormatError, match="unknown log format"):
        read_log(junk)
    c = tmp_path / "c.csv"
    c.write_text("time,x\n0,1\n0.1,abc\n")
    with pytest.raises(FileFormatError, match="line 3"):
        read_log(c)
