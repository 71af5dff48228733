"""Export of verified controllers as ArduPilot-style ``.param`` files (``NAME,VALUE`` lines,
which MAVProxy's ``param load`` and Mission Planner read), or, for a ``.params`` path, in
QGC's five-column style with the slot's parameter types (QGC's loader checks them).

State-space controller (discrete, order n ≤ 9), prefix ``SSC`` by default:

=================  ===========================================================
name               value
=================  ===========================================================
SSC_ORDER          n
SSC_DT             sample time (s)
SSC_Aij            A[i, j], i, j = 0 … n−1 (row-major)
SSC_Bi             B[i, 0]
SSC_Ci             C[0, i]
SSC_D              D[0, 0]
SSC_UMIN/UMAX      output saturation (plant input units)
SSC_FF             reference-rate feed-forward (2-DOF; only when given: plane
                   altitude slot, rad of pitch demand per m/s of reference climb rate)
SSC_KV             inner climb-rate loop (cascade; only when given: plane altitude
                   slot, rad of pitch demand per m/s of reference − estimated climb rate)
SSC_CRC            checksum (INT32), below
=================  ===========================================================

Checksum: CRC-32 (zlib/IEEE 802.3 polynomial, as `zlib.crc32`) of the little-endian
IEEE-754 float32 bytes of, in this order, ORDER, DT, A row-major, B, C, D, UMIN, UMAX
and FF when FF or KV is not 0, then KV when it is not 0 (so a set without feed-forward
or rate loop keeps the checksum it always had) (each value first rounded to float32, which is what the vehicle stores), taken as an
unsigned 32-bit integer and written as the signed two's-complement INT32 (the vehicle
reinterprets the parameter as MAV_PARAM_TYPE_INT32). The autopilot recomputes it from
the values it holds and refuses the set on a mismatch. Names are ≤ 16 characters.
"""

import math
import re
import struct
import zlib
from pathlib import Path

import numpy as np
import control as ct

from gcs.files.param_file import format_param_text, style_for_path

from .errors import SynthesisError

__all__ = ["controller_params", "param_crc", "export_controller", "export_pid",
           "format_params"]

_NAME = re.compile(r"^[A-Z][A-Z0-9_]{0,15}$")


def _f32(x):
    return struct.unpack("<f", struct.pack("<f", float(x)))[0]


def param_crc(order, dt, A, B, C, D, umin, umax, ff=0.0, kv=0.0):
    """SSC_CRC as defined in the module docstring (signed INT32)."""
    values = [order, dt] + list(np.ravel(A)) + list(np.ravel(B)) + list(np.ravel(C)) + \
        list(np.ravel(D)) + [umin, umax] + ([ff] if _f32(ff) != 0.0 or _f32(kv) != 0.0 else []) + \
        ([kv] if _f32(kv) != 0.0 else [])
    data = b"".join(struct.pack("<f", float(v)) for v in values)
    crc = zlib.crc32(data) & 0xFFFFFFFF
    return crc - (1 << 32) if crc >= (1 << 31) else crc


def controller_params(Kd, umin, umax, prefix="SSC", ff=None, kv=None):
    """Name → value dict for a discrete SISO state-space controller (values float32-rounded).

    ``ff``: the reference-rate feed-forward gain of a 2-DOF set (``<prefix>_FF``; None
    writes no FF, for a slot without one); ``kv``: a cascade's inner rate-loop gain
    (``<prefix>_KV``, ≥ 0; None writes none, and FF is then written as 0 when not given).
    """
    if not isinstance(Kd, (ct.StateSpace, ct.TransferFunction)):
        raise SynthesisError("the controller must be a python-control LTI object")
    if not ct.isdtime(Kd, strict=True):
        raise SynthesisError("export needs a discrete controller (discretise it at the on-board rate)")
    Kd = ct.ss(Kd)
    if Kd.ninputs != 1 or Kd.noutputs != 1:
        raise SynthesisError("only SISO controllers can be exported")
    n = Kd.nstates
    if n > 9:
        raise SynthesisError(f"controller order {n} > 9: reduce it first (names SSC_Aij need "
                             "single-digit indices)")
    if not (np.isfinite(umin) and np.isfinite(umax) and umin < umax):
        raise SynthesisError(f"need finite UMIN < UMAX, got {umin}, {umax}")
    if ff is not None and not np.isfinite(ff):
        raise SynthesisError(f"feed-forward gain {ff!r} is not finite")
    if kv is not None and not (np.isfinite(kv) and kv >= 0):
        raise SynthesisError(f"rate-loop gain {kv!r} must be finite and >= 0")
    if kv is not None and ff is None:
        ff = 0.0
    if not re.fullmatch(r"[A-Z][A-Z0-9]{0,7}", prefix):
        raise SynthesisError(f"bad prefix {prefix!r} (upper-case letters/digits, <= 8 chars)")
    mats = [Kd.A, Kd.B, Kd.C, Kd.D]
    if not all(np.all(np.isfinite(m)) for m in mats):
        raise SynthesisError("the controller has non-finite entries")
    dt = float(Kd.dt)
    A, B, C, D = (np.vectorize(_f32)(m) if m.size else m for m in mats)
    params = {f"{prefix}_ORDER": n, f"{prefix}_DT": _f32(dt)}
    for i in range(n):
        for j in range(n):
            params[f"{prefix}_A{i}{j}"] = float(A[i, j])
    for i in range(n):
        params[f"{prefix}_B{i}"] = float(B[i, 0])
    for i in range(n):
        params[f"{prefix}_C{i}"] = float(C[0, i])
    params[f"{prefix}_D"] = float(D[0, 0])
    params[f"{prefix}_UMIN"] = _f32(umin)
    params[f"{prefix}_UMAX"] = _f32(umax)
    if ff is not None:
        params[f"{prefix}_FF"] = _f32(ff)
    if kv is not None:
        params[f"{prefix}_KV"] = _f32(kv)
    params[f"{prefix}_CRC"] = param_crc(n, dt, A, B, C, D, umin, umax, 0.0 if ff is None else ff,
                                        0.0 if kv is None else kv)
    return params


# MAV_PARAM_TYPE of the integer entries, as the vehicle declares them (QGC's TYPE column)
_INT8_SUFFIXES = ("_ENABLE", "_ORDER")
_INT8, _INT32 = 2, 6


def _checked(params):
    """``params`` with plain int/float values; refuses bad names and non-float32 values."""
    checked = {}
    for name, value in params.items():
        if not _NAME.match(name):
            raise SynthesisError(f"bad parameter name {name!r} (A-Z, 0-9, _, <= 16 chars)")
        if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            checked[name] = int(value)
        elif not math.isfinite(_f32(value)):
            raise SynthesisError(f"{name}: value {value!r} does not fit a float32 parameter")
        else:
            checked[name] = float(value)
    return checked


def format_params(params, style="missionplanner"):
    """File text in insertion order: ``NAME,VALUE`` lines, or ``style="qgc"``."""
    values = _checked(params)
    types = {name: (_INT8 if name.endswith(_INT8_SUFFIXES) else _INT32)
             for name, v in values.items() if isinstance(v, int)}
    return format_param_text(values, style, sort=False, types=types)


def _write(path, params):
    style = "qgc" if style_for_path(path) == "qgc" else "missionplanner"
    Path(path).write_text(format_params(params, style), encoding="utf-8")


def _refuse_unless_passed(report):
    if report is None:
        raise SynthesisError("export needs a gate report: run gcs.synth.gate.verify_design first")
    report.raise_if_failed()


def export_controller(path, Kd, report, umin, umax, prefix="SSC", ff=None, kv=None):
    """Write a verified discrete controller as a ``.param`` file; returns the dict written.

    ``ff``: the 2-DOF set's feed-forward gain (the gate's ``GateSpec.feedforward`` checks);
    ``kv``: the cascade's rate-loop gain (``GateSpec.rate_feedback``).

    Raises
    ------
    SynthesisError
        (`GateFailure`) if ``report`` failed; nothing is written.
    """
    _refuse_unless_passed(report)
    params = controller_params(Kd, umin, umax, prefix, ff, kv)
    _write(path, params)
    return params


def export_pid(path, gains, report=None, require_report=True):
    """Write PID gains (``{name: value}``, names chosen by the caller) as a ``.param`` file."""
    if require_report:
        _refuse_unless_passed(report)
    if not gains:
        raise SynthesisError("no gains to export")
    for name, v in gains.items():
        if not np.isfinite(v):
            raise SynthesisError(f"gain {name} is not finite")
    _write(path, dict(gains))
    return dict(gains)
