"""`LogsScreen`: .tlog recording (file name and size) and replay of a .tlog."""

from textual import on, work
from textual.containers import Horizontal, Vertical
from textual.widgets import Button, Footer, Header, Input, Label

from gcs.app.screens.base import SectionScreen
from gcs.app.validation import InputError, parse_number
from gcs.app.widgets.messages_panel import MessagesPanel

__all__ = ["LogsScreen"]


class LogsScreen(SectionScreen):
    """Telemetry logs and the full message history."""

    def compose(self):
        yield Header()
        with Vertical(id="logs-main"):
            with Horizontal(classes="toolbar"):
                yield Input(".", placeholder=".tlog file or directory", id="tlog-path")
                yield Button("Start recording", id="tlog-record", variant="primary")
            yield Label("", id="tlog-error", classes="error")
            yield Label("not recording", id="tlog-status")
            with Horizontal(classes="toolbar"):
                yield Input(placeholder=".tlog to replay", id="replay-path")
                yield Input("1", placeholder="speed", id="replay-speed", classes="short")
                yield Button("Replay", id="replay-start")
            yield Label("", id="replay-error", classes="error")
        yield MessagesPanel(id="logs-messages")
        yield Footer()

    def show_fleet(self, views, selected):
        if self.every("tlog", 0.5):
            self._show_recording()

    def _show_recording(self):
        session = self.app.session
        button = self.query_one("#tlog-record", Button)
        path = session.recording
        if path is None:
            self.query_one("#tlog-status", Label).update("not recording")
            button.label = "Start recording"
        else:
            size = session.recording_size()
            self.query_one("#tlog-status", Label).update(
                f"recording {path} ({size / 1024:.1f} KiB)")
            button.label = "Stop recording"

    @on(Button.Pressed, "#tlog-record")
    def toggle_recording(self):
        session = self.app.session
        field = self.query_one("#tlog-path", Input)
        if session.recording is None:
            report = session.start_recording(field.value.strip() or ".")
            # a path that cannot be opened is marked where it was typed
            field.set_class(not report.ok, "-invalid")
        else:
            report = session.stop_recording()
        self.query_one("#tlog-error", Label).update("" if report.ok else report.text)
        self.app.show_report(report)
        self._show_recording()

    @on(Input.Changed, "#tlog-path, #replay-path, #replay-speed")
    def field_changed(self, event):
        event.input.remove_class("-invalid")
        label = "#tlog-error" if event.input.id == "tlog-path" else "#replay-error"
        self.query_one(label, Label).update("")

    @on(Button.Pressed, "#replay-start")
    @work(exclusive=True, group="replay")
    async def replay(self):
        error = self.query_one("#replay-error", Label)
        path = self.query_one("#replay-path", Input).value.strip()
        path_field = self.query_one("#replay-path", Input)
        speed_field = self.query_one("#replay-speed", Input)
        if not path:
            path_field.add_class("-invalid")
            error.update("enter a .tlog file")
            return
        try:
            speed = parse_number(speed_field.value, "speed", 0.0, 100.0)
        except InputError as exc:
            speed_field.add_class("-invalid")
            error.update(str(exc))
            return
        report = await self.app.session.replay(path, speed)
        path_field.set_class(not report.ok, "-invalid")
        error.update("" if report.ok else report.text)
        self.app.show_report(report)
