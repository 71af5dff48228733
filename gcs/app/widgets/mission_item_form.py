"""`MissionItemForm`: edit one mission item's fields; posts the texts to be checked."""

from textual import on
from textual.containers import Grid, Horizontal, Vertical
from textual.message import Message
from textual.widgets import Button, Input, Label

from gcs.app.validation import MISSION_FIELDS

__all__ = ["MissionItemForm"]


class MissionItemForm(Vertical):
    """The fields of the item being edited; Apply posts `MissionItemForm.Applied`.

    `load(item)` fills the fields; `show_error(field, text)` marks one inline.
    """

    DEFAULT_CSS = """
    MissionItemForm { width: 44; height: auto; border: round $secondary; }
    MissionItemForm Grid { grid-size: 2; grid-columns: 8 1fr; height: auto; }
    MissionItemForm Input { height: 1; margin-bottom: 1; }
    """

    class Applied(Message):
        """The user wants the item changed.

        Parameters
        ----------
        seq : int
        texts : dict of str to str
        """

        def __init__(self, seq, texts):
            super().__init__()
            self.seq = seq
            self.texts = texts

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.seq = None
        self.item = None

    def compose(self):
        yield Label("no item selected", id="item-title")
        with Grid():
            for name in MISSION_FIELDS:
                yield Label(name)
                yield Input(id=f"item-{name}", compact=True)
        yield Label("", id="item-error", classes="error")
        with Horizontal(classes="buttons"):
            yield Button("Apply", id="item-apply", variant="primary")

    def on_mount(self):
        self.border_title = "edit item"

    def load(self, item):
        """Fill the fields from `item`."""
        self.seq = item.seq
        self.item = item
        self.query_one("#item-title", Label).update(f"item {item.seq}: {item.command_name}")
        values = {"command": item.command_name, "frame": str(item.frame)}
        for name in MISSION_FIELDS[2:]:
            values[name] = repr(getattr(item, name))
        for name, text in values.items():
            field = self.query_one(f"#item-{name}", Input)
            field.value = text
            field.remove_class("-invalid")
        self.show_error(None, "")

    def texts(self):
        """Field name → text as typed."""
        return {name: self.query_one(f"#item-{name}", Input).value for name in MISSION_FIELDS}

    def show_error(self, field, text):
        """Show `text` under the form and mark `field` (None clears the marks)."""
        for name in MISSION_FIELDS:
            self.query_one(f"#item-{name}", Input).set_class(name == field, "-invalid")
        self.query_one("#item-error", Label).update(text)

    @on(Input.Changed)
    def field_changed(self, event):
        event.input.remove_class("-invalid")
        self.query_one("#item-error", Label).update("")

    @on(Button.Pressed, "#item-apply")
    @on(Input.Submitted)
    def apply(self, event):
        event.stop()
        if self.seq is None:
            self.show_error(None, "select an item in the table first")
            return
        self.post_message(self.Applied(self.seq, self.texts()))
