"""Live parameter values: lookup by name or index, checked sets, atomic persistence.

The index order is fixed by the registry, so ``param_index`` is stable for a
given build and ``param_count`` never changes at run time.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import Callable, Iterable

from autopilot.params.registry import build_registry
from autopilot.params.spec import ParamSpec, ParamType

__all__ = ["ParamStore", "ParamError", "parse_param_text"]

Listener = Callable[[str, float], None]


class ParamError(ValueError):
    """A parameter operation was refused; the message says which parameter and why."""


class ParamStore:
    """Parameter values backed by their specs.

    Parameters
    ----------
    groups : iterable of spec groups
    path : optional file where accepted sets are persisted (ArduPilot ``.param`` text)
    """

    def __init__(self, groups: Iterable[Iterable[ParamSpec]], path: str | os.PathLike | None = None):
        self.specs = build_registry(groups)
        self._index = {s.name: i for i, s in enumerate(self.specs)}
        self._values = [float(s.default) for s in self.specs]
        self._listeners: list[Listener] = []
        self.path = Path(path) if path is not None else None
        if self.path is not None and self.path.exists():
            self.load_file(self.path, persist=False)

    # -- lookup -----------------------------------------------------------
    def __len__(self) -> int:
        return len(self.specs)

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def __getitem__(self, name: str) -> float:
        return self.get(name)

    def get(self, name: str) -> float:
        try:
            return self._values[self._index[name]]
        except KeyError:
            raise ParamError(f"unknown parameter {name!r}") from None

    def index_of(self, name: str) -> int:
        try:
            return self._index[name]
        except KeyError:
            raise ParamError(f"unknown parameter {name!r}") from None

    def spec(self, name: str) -> ParamSpec:
        return self.specs[self.index_of(name)]

    def by_index(self, index: int) -> tuple[ParamSpec, float]:
        if not 0 <= index < len(self.specs):
            raise ParamError(f"parameter index {index} outside 0..{len(self.specs) - 1}")
        return self.specs[index], self._values[index]

    def items(self) -> list[tuple[str, float]]:
        return [(s.name, v) for s, v in zip(self.specs, self._values)]

    # -- changes ----------------------------------------------------------
    def subscribe(self, listener: Listener) -> None:
        """Call ``listener(name, value)`` after every accepted change."""
        self._listeners.append(listener)

    def check(self, name: str, value: float) -> str | None:
        """Why setting ``name`` to ``value`` would be refused, or None."""
        if name not in self._index:
            return f"unknown parameter {name!r}"
        return self.spec(name).check(value)

    def set(self, name: str, value: float, persist: bool = True) -> float:
        """Set a parameter; returns the stored value.

        Raises
        ------
        ParamError
            when the name is unknown or the value is refused (the old value stays).
        """
        problem = self.check(name, value)
        if problem:
            raise ParamError(problem)
        i = self._index[name]
        stored = float(value)
        if self.specs[i].type != ParamType.REAL32:
            stored = float(int(stored))
        changed = stored != self._values[i]
        self._values[i] = stored
        if changed:
            if persist:
                self.save()
            for listener in self._listeners:
                listener(name, stored)
        return stored

    def set_many(self, values: dict[str, float], persist: bool = True) -> None:
        """Set several parameters all or nothing (every value checked first)."""
        problems = [p for p in (self.check(n, v) for n, v in values.items()) if p]
        if problems:
            raise ParamError("; ".join(problems))
        for name, value in values.items():
            self.set(name, value, persist=False)
        if persist:
            self.save()

    # -- files ------------------------------------------------------------
    def save(self) -> None:
        """Write every value to :attr:`path`, atomically."""
        if self.path is None:
            return
        lines = [f"{s.name},{_format(v)}\n" for s, v in zip(self.specs, self._values)]
        write_atomic(self.path, "".join(lines))

    def load_file(self, path: str | os.PathLike, persist: bool = True) -> list[str]:
        """Apply a ``.param`` file; returns warnings for names this vehicle lacks."""
        values, warnings = parse_param_text(Path(path).read_text(), str(path))
        known = {n: v for n, v in values.items() if n in self._index}
        warnings += [f"{path}: unknown parameter {n} ignored" for n in values if n not in self._index]
        self.set_many(known, persist=persist)
        return warnings


def parse_param_text(text: str, source: str = "<text>") -> tuple[dict[str, float], list[str]]:
    """Parse ArduPilot/MAVProxy parameter text: ``NAME VALUE`` or ``NAME,VALUE`` per line.

    Raises
    ------
    ParamError
        naming the line of the first malformed entry.
    """
    values: dict[str, float] = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.replace(",", " ").replace("\t", " ").split()
        if len(parts) < 2:
            raise ParamError(f"{source}:{number}: expected NAME VALUE, got {raw.strip()!r}")
        name, text_value = parts[0], parts[1]
        try:
            value = float(text_value)
        except ValueError:
            raise ParamError(f"{source}:{number}: {name}: {text_value!r} is not a number") from None
        if not math.isfinite(value):
            raise ParamError(f"{source}:{number}: {name}: value must be finite")
        values[name] = value
    return values, []


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file, fsync and rename (never half-written)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


def _format(value: float) -> str:
    return repr(int(value)) if value == int(value) and abs(value) < 1e15 else repr(value)
