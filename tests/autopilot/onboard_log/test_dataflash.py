"""The DataFlash writer and the on-board logger, read back by pymavlink's DFReader and mavlogdump.py."""

import io
import os
import re
import shutil
import subprocess
import sys
import zlib

import pytest
from pymavlink import DFReader

from autopilot.onboard_log import MESSAGES, DataFlashWriter, LogStore
from autopilot.onboard_log.dataflash import FORMAT_CHARS, LOG_UNITS
from autopilot.runner import Runner, RunnerConfig

pytestmark = pytest.mark.timeout(90)

UNITS = dict(LOG_UNITS)
SAMPLE = {  # raw values per format character
    "b": -5, "B": 7, "h": -1234, "H": 54321, "i": -123456, "I": 3000000000, "f": 1.5, "d": 2.25,
    "n": b"ab", "N": b"name", "Z": b"a message", "c": -2345, "C": 35999, "e": 123456, "E": 654321,
    "L": 473977420, "M": 25, "q": -(2 ** 40), "Q": 2 ** 41,
}


def _expected(char, raw):
    if isinstance(raw, bytes):
        return raw.decode()
    if char in "cCeE":
        return raw / 100.0
    if char == "L":
        return raw / 1e7
    return raw


def test_every_message_round_trips_through_dfreader_with_its_units(tmp_path):
    path = tmp_path / "all.bin"
    with open(path, "wb") as fh:
        w = DataFlashWriter(fh, MESSAGES)
        w.write_header(1000)
        for fmt in MESSAGES:
            w.write(fmt.name, 2000, *(SAMPLE[c] for c in fmt.format[1:]))
    log = DFReader.DFReader_binary(str(path))
    seen = {}
    while True:
        m = log.recv_msg()
        if m is None:
            break
        seen.setdefault(m.get_type(), m)
    for fmt in MESSAGES:
        m = seen[fmt.name]
        assert m.TimeUS == 2000
        for char, column, unit_id in zip(fmt.format[1:], fmt.columns[1:], fmt.units[1:]):
            got = getattr(m, column)
            want = _expected(char, SAMPLE[char])
            if isinstance(want, str):
                assert got == want, (fmt.name, column)
            else:
                assert got == pytest.approx(want, rel=1e-6), (fmt.name, column)
        dfmt = log.formats[log.name_to_id[fmt.name]]
        units = [UNITS[u] for u in fmt.units]
        # DFReader prefixes the unit by the multiplier (e.g. TimeUS in µs)
        assert all(got.endswith(want) for got, want in zip(dfmt.units, units)), (fmt.name, dfmt.units)
    assert {"FMT", "UNIT", "MULT", "FMTU"} <= set(seen)


def test_record_layout_is_ardupilots():
    buf = io.BytesIO()
    w = DataFlashWriter(buf, MESSAGES)
    w.write_header(0)
    fmt_len = 3 + 1 + 1 + 4 + 16 + 64
    first = buf.getvalue()[:fmt_len]
    assert first[:3] == b"\xa3\x95\x80" and first[3] == 128 and first[4] == fmt_len
    assert first[5:8] == b"FMT" and first[9:14] == b"BBnNZ"
    att = next(f for f in MESSAGES if f.name == "ATT")
    assert att.length == 3 + 8 + 4 * 2 + 4 * 2 + 1
    assert set("".join(f.format for f in MESSAGES)) <= set(FORMAT_CHARS)


@pytest.fixture(scope="module")
def flown_log(tmp_path_factory):
    """Two armings of a helicopter; the first with a hover and a SYSTEMID chirp."""
    directory = tmp_path_factory.mktemp("logs")
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, seed=2, log_dir=str(directory)))
    fc = runner.flight
    assert runner.run_until(lambda r: fc.nav.health.ok and fc.home_set, timeout=10.0)
    assert fc.set_mode(4).ok and fc.arm().ok and fc.takeoff(5.0).ok
    size_after_1s = None
    runner.run_for(1.0)
    size_after_1s = (runner.logger.path.stat().st_size, runner.logger._writer.bytes_written)
    assert runner.run_until(lambda r: not fc.mode.taking_off, timeout=30.0)
    for name, value in dict(AXIS=8, MAGNITUDE=10.0, F_START_HZ=1.0, F_STOP_HZ=3.0, T_REC=5.0,
                            T_FADE_IN=1.0, T_FADE_OUT=1.0).items():
        runner.params.set("SID_" + name, value, persist=False)
    assert fc.set_mode(25).ok
    runner.run_until(lambda r: fc.mode.mode_number != 25, timeout=10.0)
    assert fc.land().ok and runner.run_until(lambda r: not fc.armed, timeout=60.0)
    runner.run_for(1.0)
    assert fc.set_mode(0).ok and fc.arm().ok
    runner.run_for(1.0)
    assert fc.disarm().ok
    runner.run_for(0.5)
    runner.close()
    return dict(directory=directory, store=LogStore(directory), size_after_1s=size_after_1s)


def test_one_log_per_arming_numbered_from_one(flown_log):
    logs = flown_log["store"].logs()
    assert [info.id for info in logs] == [1, 2]
    assert (flown_log["directory"] / "LASTLOG.TXT").read_text().strip() == "2"
    assert LogStore(flown_log["directory"]).new_log()[0] == 3  # numbers carry on across restarts


def test_log_is_flushed_while_armed(flown_log):
    # one second after arming, all but the last flush interval (0.5 s) is on disk
    on_disk, written = flown_log["size_after_1s"]
    print(f"\nafter 1 s armed: {on_disk} of {written} bytes written are on disk")
    assert on_disk > 10_000 and written - on_disk < 0.5 * 40_000


def test_flown_log_has_every_message_at_the_loop_rate(flown_log):
    log = DFReader.DFReader_binary(str(flown_log["store"].path(1)))
    counts, times = {}, {}
    while True:
        m = log.recv_msg()
        if m is None:
            break
        kind = m.get_type()
        counts[kind] = counts.get(kind, 0) + 1
        if hasattr(m, "TimeUS") and kind in ("ATT", "IMU", "SIDD", "CTUN"):
            times.setdefault(kind, []).append(m.TimeUS)
    for kind in ("FMT", "UNIT", "MULT", "FMTU", "PARM", "MSG", "MODE", "ATT", "RATE", "IMU", "GPS", "BARO",
                 "RCOU", "CTUN", "SIDS", "SIDD"):
        assert counts.get(kind, 0) > 0, kind
    for kind, rate in (("ATT", 100), ("IMU", 100), ("SIDD", 100), ("CTUN", 10)):
        steps = {b - a for a, b in zip(times[kind], times[kind][1:])}
        assert steps == {1_000_000 // rate}, (kind, sorted(steps)[:5])
    assert counts["SIDD"] == 500
    assert log.params["SID_AXIS"] == 8


def test_mavlogdump_reads_every_message_with_units(flown_log, tmp_path):
    path = tmp_path / "00000001.bin"  # mavlogdump picks the DataFlash reader by extension
    shutil.copy(flown_log["store"].path(1), path)
    script = shutil.which("mavlogdump.py", path=os.path.dirname(sys.executable))
    assert script, "mavlogdump.py not installed next to the interpreter"
    types = subprocess.run([sys.executable, script, "--show-types", str(path)], capture_output=True,
                           text=True, timeout=300)
    assert types.returncode == 0, types.stderr
    names = [fmt.name for fmt in MESSAGES]
    assert set(names) == {"ATT", "RATE", "IMU", "GPS", "BARO", "RCOU", "CTUN", "MODE", "PARM", "MSG", "SIDS",
                          "SIDD"}
    for kind in names:
        assert kind in types.stdout.split(), kind
    # every record type, at most one a second of each (PARM, MSG, MODE all); --reduce-rate
    # drops the first record of a type, so the single SIDS is dumped on its own
    out = ""
    for selection in (["--reduce-rate", "1"], ["--types", "SIDS"]):
        dump = subprocess.run([sys.executable, script, "--verbose", *selection, str(path)],
                              capture_output=True, text=True, timeout=300)
        assert dump.returncode == 0 and "Traceback" not in dump.stderr, dump.stderr
        out += dump.stdout
    records = _verbose_records(out)
    for fmt in MESSAGES:
        assert records.get(fmt.name), f"no {fmt.name} in the verbose dump"
        lines = records[fmt.name][0]
        assert [line.split(":", 1)[0] for line in lines] == list(fmt.columns), fmt.name
        for line, label, unit_id, char in zip(lines, fmt.columns, fmt.units, fmt.format):
            if unit_id == "-":
                continue
            unit = UNITS[unit_id]
            # the unit after the value: as FMTU names it, with the multiplier's prefix
            # (``µs``, ``cm/s/s``) unless the format character scales itself (c, e, L)
            ending = rf" (\S*|[0-9.e+-]+ ){re.escape(unit)}" if char not in "cCeEL" else f" {re.escape(unit)}"
            if unit.startswith("rad"):
                ending += r" \(\S+ " + re.escape(unit.replace("rad", "deg")) + r"\)"
            assert re.search(ending + "$", line), (fmt.name, label, line)
    for needle in ("F: ", "Hz", "Gx: ", "deg/s", "Az: ", "m/s/s", "Roll: ", "deg", "Lat: ", "deglatitude",
                   "Press: ", "Pa", "Mode: 25", "C1: ", " us", "GyrX: ", "rad/s", "ThO: ", "Name: SID_AXIS",
                   "Message: SystemID Finished"):
        assert needle in out, needle


def _verbose_records(text):
    """mavlogdump --verbose output as {type: [[field lines of one record], ...]}."""
    records, current = {}, None
    for line in text.splitlines():
        if line.startswith("    ") and current is not None:
            current.append(line.strip())
        elif ": " in line and not line.startswith(" "):
            current = []
            records.setdefault(line.rsplit(": ", 1)[1].strip(), []).append(current)
    return records


def test_store_crc32_is_zlibs(flown_log):
    store = flown_log["store"]
    data = store.path(1).read_bytes()
    assert store.crc32(1) == zlib.crc32(data)
    assert store.crc32(1, 1000) == zlib.crc32(data[:1000])
    assert store.read(1, 10, 20) == data[10:30]
