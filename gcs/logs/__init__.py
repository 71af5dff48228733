"""Flight-log readers into one time-series table with units (see `gcs.logs.table`)."""

from gcs.logs.readers import read_csv, read_dataflash, read_log, read_tlog, read_ulog
from gcs.logs.table import LogEvent, LogTable, Series, UniformRecord, to_si

__all__ = ["read_log", "read_dataflash", "read_tlog", "read_ulog", "read_csv",
           "LogTable", "Series", "LogEvent", "UniformRecord", "to_si"]
