"""`ParamTable`: the vehicle's parameters, filtered by a search text."""

from textual.widgets import DataTable

__all__ = ["ParamTable", "format_param"]


def format_param(value):
    """A parameter value as shown (integers plain, floats to 7 significant digits)."""
    if isinstance(value, int):
        return str(value)
    return f"{value:.7g}"


class ParamTable(DataTable):
    """Rows keyed by name; `show(params, search)` keeps only names containing `search`."""

    DEFAULT_CSS = """
    ParamTable { height: 1fr; }
    """

    def __init__(self, **kwargs):
        super().__init__(cursor_type="row", zebra_stripes=True, **kwargs)
        self.shown = {}
        self.search = ""

    def on_mount(self):
        for name in ("name", "value", "type"):
            self.add_column(name, key=name)

    def show(self, params, search=""):
        """Rows for `params` (name → Param) matching `search` (case-insensitive)."""
        search = search.strip().upper()
        wanted = {n: p for n, p in sorted(params.items()) if search in n.upper()}
        if search != self.search or set(wanted) != set(self.shown):
            self.clear()
            for name, p in wanted.items():
                self.add_row(name, format_param(p.value), p.type_name, key=name)
        else:
            for name, p in wanted.items():
                if self.shown[name].value != p.value:
                    self.update_cell(name, "value", format_param(p.value))
        self.search = search
        self.shown = wanted
