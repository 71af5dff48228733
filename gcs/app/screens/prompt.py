"""`PromptScreen`: ask for one value, checked before the dialog closes (inline error)."""

from textual import on
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, Input, Label

from gcs.app.validation import InputError

__all__ = ["PromptScreen"]


class PromptScreen(ModalScreen):
    """Dismisses with the parsed value, or None when cancelled.

    Parameters
    ----------
    question : str
    parse : callable
        ``parse(text)`` → value, raising `InputError` for bad input (shown inline;
        the dialog stays open and nothing is sent).
    default : str
    placeholder : str
    """

    BINDINGS = [Binding("escape", "cancel", "cancel")]

    def __init__(self, question, parse, default="", placeholder=""):
        super().__init__()
        self.question = question
        self.parse = parse
        self.default = default
        self.placeholder = placeholder

    def compose(self):
        with Vertical(id="dialog", classes="dialog"):
            yield Label(self.question)
            yield Input(self.default, placeholder=self.placeholder, id="value")
            yield Label("", id="error", classes="error")
            with Horizontal(classes="buttons"):
                yield Button("OK", variant="primary", id="ok")
                yield Button("Cancel", id="cancel")

    def on_mount(self):
        self.query_one(Input).focus()

    @on(Input.Changed)
    def changed(self):
        self.query_one(Input).remove_class("-invalid")
        self.query_one("#error", Label).update("")

    @on(Input.Submitted)
    @on(Button.Pressed, "#ok")
    def submit(self):
        error = self.query_one("#error", Label)
        try:
            value = self.parse(self.query_one(Input).value)
        except InputError as exc:
            error.update(str(exc))
            self.query_one(Input).add_class("-invalid")
            return
        self.dismiss(value)

    @on(Button.Pressed, "#cancel")
    def action_cancel(self):
        self.dismiss(None)
