"""File formats: QGC .plan, QGC WPL 110, .param, .tlog."""

from gcs.files.param_file import read_param_file, write_param_file
from gcs.files.plan import Plan, read_plan, write_plan
from gcs.files.tlog import TlogWriter, read_tlog
from gcs.files.wpl import read_wpl, write_wpl

__all__ = ["read_param_file", "write_param_file", "Plan", "read_plan", "write_plan",
           "TlogWriter", "read_tlog", "read_wpl", "write_wpl", "read_mission_file"]


def read_mission_file(path):
    """Read a .plan or QGC WPL file into the items to upload (home as item 0).

    Raises
    ------
    FileFormatError
    """
    with open(path, "rb") as f:
        head = f.read(16)
    if head.lstrip().startswith(b"QGC WPL"):
        return read_wpl(path)
    return read_plan(path).mission_items()
