"""`MissionTable`: the mission items, with the vehicle's current and reached items marked."""

import math

from rich.text import Text
from textual.widgets import DataTable

from gcs.link.codec import mavlink

__all__ = ["MissionTable"]

_COLUMNS = ("", "seq", "command", "frame", "p1", "p2", "p3", "p4", "x/lat", "y/lon", "z/alt")


def _frame_name(frame):
    entry = mavlink.enums["MAV_FRAME"].get(frame)
    return entry.name[len("MAV_FRAME_"):] if entry is not None else str(frame)


def _num(value, digits=2):
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    return f"{value:.{digits}f}".rstrip("0").rstrip(".") if digits else str(value)


class MissionTable(DataTable):
    """Items as rows (key: seq); call `show(items, current, reached)`."""

    DEFAULT_CSS = """
    MissionTable { height: 1fr; }
    """

    def __init__(self, **kwargs):
        super().__init__(cursor_type="row", zebra_stripes=True, **kwargs)
        self.items = []
        self.marks = (None, None)

    def on_mount(self):
        for name in _COLUMNS:
            self.add_column(name, key=name or "mark")

    def show(self, items, current=None, reached=None):
        """Rebuild when the number of items changes; otherwise update cells in place."""
        items = list(items)
        if len(items) != len(self.items) or len(items) != self.row_count:
            row = self.cursor_row
            self.clear()
            for it in items:
                self.add_row(*self._cells(it, current, reached), key=str(it.seq))
            if items:
                self.move_cursor(row=min(row, len(items) - 1))
        else:
            for old, it in zip(self.items, items):
                if old != it:
                    for name, cell in zip(_COLUMNS, self._cells(it, current, reached)):
                        self.update_cell(str(it.seq), name or "mark", cell)
            if (current, reached) != self.marks:
                for it in items:
                    self.update_cell(str(it.seq), "mark", self._mark(it.seq, current, reached))
        self.items = items
        self.marks = (current, reached)

    def _cells(self, it, current, reached):
        return (self._mark(it.seq, current, reached), str(it.seq), it.command_name,
                _frame_name(it.frame), _num(it.param1), _num(it.param2), _num(it.param3),
                _num(it.param4), _num(it.x, 7), _num(it.y, 7), _num(it.z))

    @staticmethod
    def _mark(seq, current, reached):
        if seq == current:
            return Text("▶", style="bold yellow")
        if reached is not None and seq <= reached and seq > 0:
            return Text("✓", style="green")
        return ""
