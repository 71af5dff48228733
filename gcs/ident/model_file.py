"""The identified-model JSON file: what synthesis and the autopilot team read.

Layout (``"format": "skyloop-model"``, ``"version": 1``)::

    inputs / outputs        [{"name", "unit"}]
    transfer_functions      [{"input", "output", "num", "den", "delay", "dt"}]  (dt null: continuous s)
    state_space             {"A", "B", "C", "D", "states", "dt", "delay"} or null
    parameters              {name: {"value", "unit", "cramer_rao", "cramer_rao_percent",
                                    "insensitivity_percent"}}  (grey-box fits)
    uncertainty             {"nominal": tf, "weight": tf} or null
    figures                 {"J_avg", "J": {...}, "theil_u", "fit_percent", ...}
    provenance              {"log", "segments": [[t0, t1, source]], "method", "created", "tool"}

Coefficients are in descending powers of s (continuous) or of z (``dt`` set).
"""

from __future__ import annotations

import datetime
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from gcs.errors import FileFormatError

__all__ = ["ModelFile", "TransferFunctionEntry", "write_model", "read_model", "FORMAT", "VERSION"]

FORMAT = "skyloop-model"
VERSION = 1


@dataclass
class TransferFunctionEntry:
    """One transfer function of the file."""

    input: str
    output: str
    num: list
    den: list
    delay: float = 0.0
    dt: float | None = None


@dataclass
class ModelFile:
    """Contents of a model file (see the module docstring)."""

    inputs: list
    outputs: list
    transfer_functions: list = field(default_factory=list)
    state_space: dict | None = None
    parameters: dict = field(default_factory=dict)
    uncertainty: dict | None = None
    figures: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready dict (numpy arrays turned into lists)."""
        d = {"format": FORMAT, "version": VERSION}
        d.update(asdict(self))
        return _plain(d)

    @classmethod
    def from_dict(cls, d: dict, path="") -> "ModelFile":
        """Check and load a dict read from a model file.

        Raises
        ------
        FileFormatError
            naming the missing or wrong field.
        """
        if d.get("format") != FORMAT:
            raise FileFormatError(path, None, "format", f"expected {FORMAT!r}, got {d.get('format')!r}")
        if d.get("version") != VERSION:
            raise FileFormatError(path, None, "version", f"unsupported version {d.get('version')!r}")
        for key in ("inputs", "outputs"):
            if not isinstance(d.get(key), list):
                raise FileFormatError(path, None, key, "missing or not a list")
        tfs = []
        for k, t in enumerate(d.get("transfer_functions", [])):
            try:
                tfs.append(TransferFunctionEntry(**t))
            except TypeError as exc:
                raise FileFormatError(path, None, f"transfer_functions[{k}]", str(exc)) from None
        return cls(inputs=d["inputs"], outputs=d["outputs"], transfer_functions=tfs, state_space=d.get("state_space"),
                   parameters=d.get("parameters", {}), uncertainty=d.get("uncertainty"),
                   figures=d.get("figures", {}), provenance=d.get("provenance", {}))


def _plain(x):
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if np.isfinite(v) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, complex):
        return [x.real, x.imag]
    return x


def write_model(path, model: ModelFile) -> Path:
    """Write ``model`` as JSON (provenance gets a creation time if it has none)."""
    path = Path(path)
    model.provenance.setdefault("created", datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"))
    model.provenance.setdefault("tool", "skyloop gcs.ident")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(model.to_dict(), indent=2) + "\n")
    return path


def read_model(path) -> ModelFile:
    """Read a model file.

    Raises
    ------
    FileFormatError
    """
    path = Path(path)
    try:
        d = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, RecursionError, json.JSONDecodeError) as exc:
        raise FileFormatError(path, None, None, f"not a readable model file ({exc})") from None
    if not isinstance(d, dict):
        raise FileFormatError(path, None, None, "not a model file (expected a JSON object)")
    try:
        return ModelFile.from_dict(d, path)
    except (TypeError, AttributeError) as exc:
        # valid JSON of an unforeseen shape (found by fuzzing): still one line
        raise FileFormatError(path, None, None, f"unexpected model structure ({exc})") from None
