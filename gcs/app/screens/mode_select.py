"""`ModeSelectScreen`: pick a flight mode by name from the vehicle's mode table."""

from textual import on
from textual.binding import Binding
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Label, OptionList

__all__ = ["ModeSelectScreen"]


class ModeSelectScreen(ModalScreen):
    """Dismisses with a mode name, or None (Escape).

    Parameters
    ----------
    names : sequence of str
    current : str
    """

    BINDINGS = [Binding("escape", "cancel", "cancel")]

    def __init__(self, names, current=""):
        super().__init__()
        self.names = list(names)
        self.current = current

    def compose(self):
        with Vertical(id="dialog", classes="dialog"):
            yield Label(f"mode (now {self.current or '-'}):")
            yield OptionList(*self.names, id="modes")

    def on_mount(self):
        options = self.query_one(OptionList)
        options.focus()
        if self.current in self.names:
            options.highlighted = self.names.index(self.current)

    @on(OptionList.OptionSelected)
    def chosen(self, event):
        self.dismiss(self.names[event.option_index])

    def action_cancel(self):
        self.dismiss(None)
