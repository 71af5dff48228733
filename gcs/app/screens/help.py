"""`HelpScreen`: every key binding and what it does."""

from rich.table import Table
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Static

__all__ = ["HelpScreen"]


class HelpScreen(ModalScreen):
    """Lists ``(key, description)`` pairs; any of Escape, q, ? closes it.

    Parameters
    ----------
    bindings : list of tuple of str
    """

    BINDINGS = [Binding("escape,q,question_mark", "app.pop_screen", "close")]

    def __init__(self, bindings):
        super().__init__()
        self.bindings = bindings

    def compose(self):
        table = Table(title="skyloop ground station — keys", expand=True)
        table.add_column("key", style="bold cyan")
        table.add_column("action")
        for key, text in self.bindings:
            table.add_row(key, text)
        with VerticalScroll(id="dialog", classes="dialog help"):
            yield Static(table)
            yield Static("Ctrl+P opens the command palette (all commands, and every mode by "
                         "name). Destructive commands ask for confirmation; every result "
                         "appears in the messages panel.", classes="hint")
