"""`ConfirmScreen`: a yes/no question before a destructive command (arm, land, RTL ...)."""

from textual import on
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, Label

__all__ = ["ConfirmScreen"]


class ConfirmScreen(ModalScreen[bool]):
    """Dismisses with True (confirm) or False (cancel, Escape).

    Parameters
    ----------
    question : str
    confirm_label : str
    """

    BINDINGS = [Binding("escape", "cancel", "cancel"), Binding("y", "confirm", "yes"),
                Binding("n", "cancel", "no")]

    def __init__(self, question, confirm_label="Confirm"):
        super().__init__()
        self.question = question
        self.confirm_label = confirm_label

    def compose(self):
        with Vertical(id="dialog", classes="dialog"):
            yield Label(self.question, id="question")
            with Horizontal(classes="buttons"):
                yield Button(self.confirm_label, variant="error", id="confirm")
                yield Button("Cancel", variant="primary", id="cancel")

    @on(Button.Pressed, "#confirm")
    def action_confirm(self):
        self.dismiss(True)

    @on(Button.Pressed, "#cancel")
    def action_cancel(self):
        self.dismiss(False)
