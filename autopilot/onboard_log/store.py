"""The on-board log directory: one ``NNNNNNNN.BIN`` per arming, numbered from 1.

As ArduPilot's file backend: names are the log number in eight digits, ``LASTLOG.TXT``
holds the last number, and numbers are never reused until the logs are erased.
"""

from __future__ import annotations

import os
import re
import zlib
from dataclasses import dataclass
from pathlib import Path

__all__ = ["LogInfo", "LogStore"]

_NAME = re.compile(r"^(\d{8})\.BIN$")


@dataclass(frozen=True)
class LogInfo:
    """One log file: ``id`` (from 1), ``size`` (bytes), ``time_utc`` (last write, Unix s)."""

    id: int
    size: int
    time_utc: int
    path: Path


class LogStore:
    """Log files in ``directory`` (created if missing).

    Parameters
    ----------
    directory : path
    """

    def __init__(self, directory: str | os.PathLike):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)

    def path(self, log_id: int) -> Path:
        return self.directory / f"{int(log_id):08d}.BIN"

    def logs(self) -> list[LogInfo]:
        """Every log, by id."""
        out = []
        for entry in os.scandir(self.directory):
            m = _NAME.match(entry.name)
            if m and entry.is_file():
                st = entry.stat()
                out.append(LogInfo(int(m.group(1)), st.st_size, int(st.st_mtime), Path(entry.path)))
        return sorted(out, key=lambda info: info.id)

    def info(self, log_id: int) -> LogInfo | None:
        path = self.path(log_id)
        try:
            st = path.stat()
        except OSError:
            return None
        return LogInfo(int(log_id), st.st_size, int(st.st_mtime), path)

    def last_id(self) -> int:
        """The highest number used so far (0 when none)."""
        ids = [info.id for info in self.logs()]
        try:
            ids.append(int((self.directory / "LASTLOG.TXT").read_text().strip() or 0))
        except (OSError, ValueError):
            pass
        return max(ids, default=0)

    def new_log(self) -> tuple[int, Path]:
        """Create the next log file (empty); returns ``(id, path)``.

        The file is created exclusively, so two processes sharing a directory never
        write the same log.
        """
        log_id = self.last_id() + 1
        while True:
            try:
                fd = os.open(self.path(log_id), os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                log_id += 1
                continue
            os.close(fd)
            break
        (self.directory / "LASTLOG.TXT").write_text(f"{log_id}\n")
        return log_id, self.path(log_id)

    def read(self, log_id: int, offset: int, count: int) -> bytes:
        """Up to ``count`` bytes of log ``log_id`` from ``offset`` (b"" past the end)."""
        with open(self.path(log_id), "rb") as fh:
            fh.seek(offset)
            return fh.read(count)

    def crc32(self, log_id: int, length: int | None = None) -> int:
        """CRC-32 (IEEE 802.3, as zlib) of the log's first ``length`` bytes (default all)."""
        crc = 0
        remaining = length
        with open(self.path(log_id), "rb") as fh:
            while remaining is None or remaining > 0:
                block = fh.read(1 << 16 if remaining is None else min(1 << 16, remaining))
                if not block:
                    break
                crc = zlib.crc32(block, crc)
                if remaining is not None:
                    remaining -= len(block)
        return crc & 0xFFFFFFFF

    def erase_all(self) -> int:
        """Delete every log (and LASTLOG.TXT); returns how many were removed."""
        removed = 0
        for info in self.logs():
            info.path.unlink(missing_ok=True)
            removed += 1
        (self.directory / "LASTLOG.TXT").unlink(missing_ok=True)
        return removed
