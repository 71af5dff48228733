"""Model files for ``gcs synth``.

Two formats are read: the identification side's ``skyloop-model`` files
(`gcs.ident.model_file`, recognised by their ``"format"`` key; plant from
``uncertainty.nominal`` or the single continuous transfer function, W2hat from
``uncertainty.weight``), and a simple JSON document for hand-written models::

    {"plant": {"num": [8, 22.16], "den": [2, 51.2, 34.5, 112.5]},
     "w2hat": {"num": [...], "den": [...]},          optional
     "g_r":   {"num": [1], "den": [0.0004, 0.04, 1]}, optional (default 1/(s/50+1)^2)
     "dt": 0.01}                                      optional on-board sample time (s)

Coefficients are in descending powers of s; the model is continuous-time.
"""

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import control as ct

from .errors import SynthesisError

__all__ = ["SynthModel", "read_model", "parse_model"]


@dataclass(frozen=True)
class SynthModel:
    """Plant, optional uncertainty weight and reference dynamics, on-board dt."""

    plant: ct.TransferFunction
    w2hat: ct.TransferFunction = None
    g_r: ct.TransferFunction = None
    dt: float = 0.01


def _tf(doc, key, where):
    if not isinstance(doc, dict) or "num" not in doc or "den" not in doc:
        raise SynthesisError(f"{where}: {key!r} must be an object with 'num' and 'den' lists")
    try:
        num = np.asarray(doc["num"], dtype=float)
        den = np.asarray(doc["den"], dtype=float)
    except (TypeError, ValueError):
        raise SynthesisError(f"{where}: {key}.num/den must be lists of numbers") from None
    if num.ndim != 1 or den.ndim != 1 or num.size == 0 or den.size == 0:
        raise SynthesisError(f"{where}: {key}.num and {key}.den must be non-empty 1-D lists "
                             "(SISO transfer functions only)")
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
        raise SynthesisError(f"{where}: {key} has non-finite coefficients")
    den = np.trim_zeros(den, "f")
    num = np.trim_zeros(num, "f")
    if den.size == 0:
        raise SynthesisError(f"{where}: {key}.den is all zeros")
    if num.size == 0:
        raise SynthesisError(f"{where}: {key}.num is all zeros")
    if num.size > den.size:
        raise SynthesisError(f"{where}: {key} is improper (numerator degree {num.size - 1} > "
                             f"denominator degree {den.size - 1})")
    return ct.tf(num, den)


def parse_model(doc, where="<model>"):
    """Build a `SynthModel` from a parsed JSON document."""
    if not isinstance(doc, dict):
        raise SynthesisError(f"{where}: the model must be a JSON object")
    if "plant" not in doc:
        raise SynthesisError(f"{where}: missing 'plant' (an object with 'num' and 'den')")
    plant = _tf(doc["plant"], "plant", where)
    w2hat = _tf(doc["w2hat"], "w2hat", where) if doc.get("w2hat") is not None else None
    g_r = _tf(doc["g_r"], "g_r", where) if doc.get("g_r") is not None else None
    dt = doc.get("dt", 0.01)
    if not isinstance(dt, (int, float)) or not np.isfinite(dt) or dt <= 0:
        raise SynthesisError(f"{where}: dt must be a positive number, got {dt!r}")
    return SynthModel(plant=plant, w2hat=w2hat, g_r=g_r, dt=float(dt))


def _from_ident(doc, where):
    """Map a ``skyloop-model`` file (gcs.ident.model_file) onto a `SynthModel`.

    Plant: ``uncertainty.nominal`` if present, else the only continuous transfer
    function; W2hat: ``uncertainty.weight``. A nonzero delay is refused (fold it into
    W2hat, as the seed paper does, or give a Padé-augmented model).
    """
    from gcs.ident.model_file import ModelFile
    mf = ModelFile.from_dict(doc, where)
    unc = mf.uncertainty or {}
    if unc.get("nominal") is not None:
        entry = unc["nominal"]
        delay, dt = entry.get("delay", 0.0) or 0.0, entry.get("dt")
        plant = _tf(entry, "uncertainty.nominal", where)
    else:
        cont = [t for t in mf.transfer_functions if t.dt is None]
        if len(cont) != 1:
            raise SynthesisError(f"{where}: need exactly one continuous transfer function or "
                                 f"uncertainty.nominal, found {len(cont)}")
        t = cont[0]
        delay, dt = t.delay or 0.0, t.dt
        plant = _tf({"num": t.num, "den": t.den}, "transfer_functions[0]", where)
    if dt is not None:
        raise SynthesisError(f"{where}: the plant must be continuous-time (dt is {dt})")
    if delay:
        raise SynthesisError(f"{where}: the plant has a {delay:g} s delay; fold it into the "
                             "uncertainty weight or use a Pade-augmented model")
    w2hat = _tf(unc["weight"], "uncertainty.weight", where) if unc.get("weight") is not None else None
    return SynthModel(plant=plant, w2hat=w2hat, g_r=None, dt=0.01)


def read_model(path):
    """Read a model file: a ``skyloop-model`` file or the simple format above."""
    text = Path(path).read_text(encoding="utf-8")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SynthesisError(f"{path}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    if isinstance(doc, dict) and "format" in doc:
        from gcs.errors import FileFormatError
        try:
            return _from_ident(doc, str(path))
        except FileFormatError as exc:
            raise SynthesisError(str(exc)) from None
    return parse_model(doc, str(path))
