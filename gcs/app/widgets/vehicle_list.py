"""`VehicleList`: every system heard, its link quality and last-heard age."""

from rich.text import Text
from textual.message import Message
from textual.widgets import DataTable

__all__ = ["VehicleList"]

_COLUMNS = ("sys", "type", "mode", "armed", "loss %", "rate/s", "age s", "link")


def _type_name(view):
    return "copter" if view.is_copter else "plane"


class VehicleList(DataTable):
    """A table of vehicles; choosing a row posts `VehicleList.Chosen`.

    Set `show` with the fleet's views; the selected system id is marked with ``>``.
    """

    DEFAULT_CSS = """
    VehicleList { height: auto; max-height: 12; }
    """

    class Chosen(Message):
        """The user picked a vehicle.

        Parameters
        ----------
        system_id : int
        """

        def __init__(self, system_id):
            super().__init__()
            self.system_id = system_id

    def __init__(self, **kwargs):
        super().__init__(cursor_type="row", zebra_stripes=True, **kwargs)
        self._rows = set()
        self.selected = None

    def on_mount(self):
        for name in _COLUMNS:
            self.add_column(name, key=name)

    def show(self, views, selected):
        """Bring the rows up to date with `views`; mark `selected`."""
        self.selected = selected
        for v in views:
            cells = self._cells(v, selected)
            key = str(v.system_id)
            if key not in self._rows:
                self._rows.add(key)
                self.add_row(*cells, key=key)
            else:
                for name, cell in zip(_COLUMNS, cells):
                    self.update_cell(key, name, cell)

    @staticmethod
    def _cells(v, selected):
        marker = ">" if v.system_id == selected else " "
        link = Text("STALE", style="bold red") if v.stale else Text("ok", style="green")
        age = "-" if v.age == float("inf") else f"{v.age:.1f}"
        return (f"{marker}{v.system_id}", _type_name(v), v.mode or "-",
                Text("ARMED", style="bold yellow") if v.armed else "no",
                f"{v.loss_percent:.1f}", f"{v.rate:.0f}", age, link)

    def on_data_table_row_selected(self, event):
        event.stop()
        self.post_message(self.Chosen(int(event.row_key.value)))
