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
        if session.recording is None:
            path = self.query_one("#tlog-path", Input).value.strip() or "."
            report = session.start_recording(path)
        else:
            report = session.stop_recording()
        self.app.show_report(report)
        self._show_recording()

    @on(Button.Pressed, "#replay-start")
    @work(exclusive=True, group="replay")
    async def replay(self):
        error = self.query_one("#replay-error", Label)
        path = self.query_one("#replay-path", Input).value.strip()
        if not path:
            error.update("enter a .tlog file")
            return
        try:
            speed = parse_number(self.query_one("#replay-speed", Input).value, "speed", 0.0, 100.0)
        except InputError as exc:
            error.update(str(exc))
            return
        report = await self.app.session.replay(path, speed)
        error.update("" if report.ok else report.text)
        self.app.show_report(report)
