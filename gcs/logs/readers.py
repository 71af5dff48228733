"""Flight-log readers: DataFlash ``.bin``, MAVLink ``.tlog``, PX4 ``.ulg`` and CSV.

Every reader returns a `gcs.logs.table.LogTable` (signals in SI units on the log's clock,
plus mode and excitation events). `read_log` picks the reader from the file's first bytes
(DataFlash starts ``A3 95``, ULog ``ULog``), falling back on the extension.

Clocks: DataFlash and ULog signals use the vehicle's boot clock (``TimeUS``/``timestamp``,
µs). In a tlog each record carries the ground station's arrival time; messages with a
``time_boot_ms``/``time_usec`` field are put on the vehicle clock, and the others are
mapped onto it by the median offset between arrival and boot times of the messages that
carry both (so network jitter does not leak into the sampled signals). CSV files hold one
time column (``time``, ``t`` or ``timestamp``; unit from the header, default s).
"""

from __future__ import annotations

import csv
import math
import re
from collections import defaultdict
from pathlib import Path

import numpy as np

from gcs.errors import FileFormatError
from gcs.logs.table import LogEvent, LogTable, Series, to_si

__all__ = ["read_log", "read_dataflash", "read_tlog", "read_ulog", "read_csv"]

_SKIP_FIELDS = {"TimeUS", "TimeMS", "time_boot_ms", "time_usec", "timestamp", "mavpackettype"}
_TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9}


def read_log(path) -> LogTable:
    """Read any supported log (format from the first bytes, else the extension).

    Raises
    ------
    FileFormatError
        if the file is missing, empty or not a supported log.
    """
    path = Path(path)
    if not path.is_file():
        raise FileFormatError(path, None, None, "no such file")
    with open(path, "rb") as fh:
        head = fh.read(16)
    if not head:
        raise FileFormatError(path, None, None, "the file is empty")
    suffix = path.suffix.lower()
    if head[:2] == b"\xa3\x95":
        return read_dataflash(path)
    if head[:4] == b"ULog":
        return read_ulog(path)
    if suffix in (".tlog", ".mavlink"):
        return read_tlog(path)
    if suffix in (".csv", ".txt"):
        return read_csv(path)
    raise FileFormatError(path, None, None, f"unknown log format (extension {suffix!r}); expected .bin, .tlog, .ulg or .csv")


def _finish(path, columns, units, events, fmt) -> LogTable:
    series = {}
    for name, rows in columns.items():
        if not rows:
            continue
        t = np.array([r[0] for r in rows], float)
        v = np.array([r[1] for r in rows], float)
        order = np.argsort(t, kind="stable")
        vals, unit = to_si(v[order], units.get(name, ""))
        series[name] = Series(t[order], vals, unit)
    if not series:
        raise FileFormatError(path, None, None, "no numeric signals found")
    return LogTable(series, sorted(events, key=lambda e: e.time), str(path), fmt)


def _number(v):
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, (int, float)):
        return float(v)
    return None


def read_dataflash(path) -> LogTable:
    """Read an ArduPilot DataFlash ``.bin`` log with pymavlink's DFReader.

    Units come from FMTU/UNIT/MULT where the log has them. ``MODE`` records become
    ``"mode"`` events (``mode`` = ModeNum); ``SIDS`` records become ``"sids"`` events and
    the ``SIDD`` samples are signals like any other.

    Raises
    ------
    FileFormatError
    """
    from pymavlink import DFReader

    path = Path(path)
    try:
        log = DFReader.DFReader_binary(str(path), zero_time_base=True)
    except Exception as exc:  # DFReader raises bare Exceptions on corrupt files
        raise FileFormatError(path, None, None, f"not a readable DataFlash log ({exc})") from None
    columns, units, events = defaultdict(list), {}, []
    skip_types = {"FMT", "FMTU", "UNIT", "MULT", "PARM", "MSG"}
    while True:
        try:
            m = log.recv_msg()
        except Exception as exc:
            raise FileFormatError(path, None, None, f"corrupt record ({exc})") from None
        if m is None:
            break
        mtype = m.get_type()
        if mtype in ("MSG",):
            events.append(LogEvent(float(m._timestamp), "text", {"text": str(getattr(m, "Message", ""))}))
            continue
        if mtype in skip_types or mtype == "BAD_DATA":
            continue
        fields = m.get_fieldnames()
        t = float(m.TimeUS) * 1e-6 if "TimeUS" in fields else float(m._timestamp)
        inst = ""
        if m.fmt.instance_field is not None:
            # pymavlink names the instance column (older versions gave its index)
            field = m.fmt.instance_field
            i = int(getattr(m, field if isinstance(field, str) else m.fmt.columns[field]))
            inst = f"[{i}]" if i else ""
        if mtype == "MODE":
            num = getattr(m, "ModeNum", getattr(m, "Mode", None))
            events.append(LogEvent(t, "mode", {"mode": int(num) if num is not None else None}))
        if mtype == "SIDS":
            data = {f: _number(getattr(m, f)) for f in fields if f != "TimeUS"}
            events.append(LogEvent(t, "sids", data))
        for f in fields:
            if f in _SKIP_FIELDS:
                continue
            v = _number(getattr(m, f))
            if v is None:
                continue
            name = f"{mtype}{inst}.{f}"
            columns[name].append((t, v))
            if name not in units:
                units[name] = m.fmt.get_unit(f) if m.fmt.units is not None else ""
    log.close()
    return _finish(path, columns, units, events, "dataflash")


def read_tlog(path) -> LogTable:
    """Read a MAVLink telemetry log with pymavlink (units from the message definitions).

    ``HEARTBEAT.custom_mode`` changes become ``"mode"`` events.

    Raises
    ------
    FileFormatError
    """
    from pymavlink import mavutil

    path = Path(path)
    try:
        conn = mavutil.mavlogfile(str(path), robust_parsing=True)
    except Exception as exc:
        raise FileFormatError(path, None, None, f"not a readable tlog ({exc})") from None
    raw = defaultdict(list)  # name -> (arrival, boot or nan, value)
    units, modes = {}, []
    offsets = []
    last_mode = None
    try:
        while True:
            m = conn.recv_match()
            if m is None:
                break
            mtype = m.get_type()
            if mtype == "BAD_DATA":
                continue
            arrival = float(getattr(m, "_timestamp", 0.0))
            d = m.to_dict()
            boot = math.nan
            if "time_boot_ms" in d:
                boot = d["time_boot_ms"] * 1e-3
            elif "time_usec" in d and d["time_usec"] < 1e12:  # since boot, not Unix time
                boot = d["time_usec"] * 1e-6
            if math.isfinite(boot):
                offsets.append(arrival - boot)
            if mtype == "HEARTBEAT" and d.get("custom_mode") != last_mode:
                last_mode = d.get("custom_mode")
                modes.append((arrival, boot, int(last_mode)))
            unit_map = getattr(m, "fieldunits_by_name", {}) or {}
            for f, v in d.items():
                if f in _SKIP_FIELDS:
                    continue
                x = _number(v)
                if x is None:
                    continue
                name = f"{mtype}.{f}"
                raw[name].append((arrival, boot, x))
                units.setdefault(name, unit_map.get(f, ""))
    finally:
        conn.close()
    if not raw:
        raise FileFormatError(path, None, None, "no MAVLink messages found")
    # Vehicle clock where known; arrival time shifted by the median offset otherwise.
    offset = float(np.median(offsets)) if offsets else float(min(r[0][0] for r in raw.values()))
    columns = {n: [(b if math.isfinite(b) else a - offset, v) for a, b, v in rows] for n, rows in raw.items()}
    events = [LogEvent(b if math.isfinite(b) else a - offset, "mode", {"mode": mode}) for a, b, mode in modes]
    return _finish(path, columns, units, events, "tlog")


def read_ulog(path) -> LogTable:
    """Read a PX4 ULog with pyulog (PX4 logs SI values; units are not in the file).

    ``vehicle_status.nav_state`` changes become ``"mode"`` events.

    Raises
    ------
    FileFormatError
    """
    from pyulog import ULog

    path = Path(path)
    try:
        ulog = ULog(str(path))
    except Exception as exc:
        raise FileFormatError(path, None, None, f"not a readable ULog ({exc})") from None
    series, events = {}, []
    for d in ulog.data_list:
        if "timestamp" not in d.data:
            continue
        t = np.asarray(d.data["timestamp"], float) * 1e-6
        inst = f"[{d.multi_id}]" if d.multi_id else ""
        for f, v in d.data.items():
            if f == "timestamp" or np.asarray(v).dtype.kind not in "fiub":
                continue
            series[f"{d.name}{inst}.{f}"] = Series(t.copy(), np.asarray(v, float), "")
        if d.name == "vehicle_status" and "nav_state" in d.data:
            ns = np.asarray(d.data["nav_state"])
            change = np.r_[True, ns[1:] != ns[:-1]]
            events += [LogEvent(float(tt), "mode", {"mode": int(n)}) for tt, n in zip(t[change], ns[change])]
    if not series:
        raise FileFormatError(path, None, None, "no data messages with timestamps")
    return LogTable(series, events, str(path), "ulog")


_HEADER = re.compile(r"^\s*([^\[\]]+?)\s*(?:\[(.*)\])?\s*$")


def read_csv(path) -> LogTable:
    """Read a CSV log: a header row ``name[unit]``, or a header row then a units row.

    The time column is ``time``, ``t`` or ``timestamp`` (its unit scales it to s; default s).

    Raises
    ------
    FileFormatError
        naming the line of a non-numeric value or a missing time column.
    """
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except (UnicodeDecodeError, csv.Error) as exc:
        # a binary or corrupt file given as CSV: one line naming it, not a traceback
        raise FileFormatError(path, None, None, f"not a text CSV file: {exc}") from None
    rows = [r for r in rows if r and not r[0].lstrip().startswith("#")]
    if len(rows) < 2:
        raise FileFormatError(path, None, None, "needs a header row and data")
    parsed = [_HEADER.match(h) for h in rows[0]]
    names = [m.group(1) if m else h.strip() for m, h in zip(parsed, rows[0])]
    units = [(m.group(2) or "") if m else "" for m in parsed]
    first = 1

    def numeric(row):
        try:
            [float(x) for x in row]
            return True
        except ValueError:
            return False

    if not numeric(rows[1]):  # a units row
        units = [u.strip().strip("[]") for u in rows[1]]
        first = 2
    lower = [n.lower() for n in names]
    tcol = next((lower.index(k) for k in ("time", "t", "timestamp") if k in lower), None)
    if tcol is None:
        raise FileFormatError(path, 1, None, "no time column (time, t or timestamp)")
    scale = _TIME_UNITS.get(units[tcol] or "s")
    if scale is None:
        raise FileFormatError(path, 1, names[tcol], f"unknown time unit {units[tcol]!r}")
    data = []
    for k, row in enumerate(rows[first:], start=first + 1):
        if len(row) != len(names):
            raise FileFormatError(path, k, None, f"expected {len(names)} values, got {len(row)}")
        try:
            data.append([float(x) if x.strip() not in ("", "nan", "NaN") else math.nan for x in row])
        except ValueError:
            bad = next(i for i, x in enumerate(row) if not _is_float(x))
            raise FileFormatError(path, k, names[bad], f"not a number: {row[bad]!r}") from None
    arr = np.array(data, float)
    t = arr[:, tcol] * scale
    series = {}
    for i, (n, u) in enumerate(zip(names, units)):
        if i == tcol:
            continue
        vals, unit = to_si(arr[:, i], u)
        series[n] = Series(t.copy(), vals, unit)
    return LogTable(series, [], str(path), "csv")


def _is_float(x):
    try:
        float(x)
        return True
    except ValueError:
        return False
