"""`TuneScreen`: excitation and gain tuning (plug-in points filled by later issues).

The forms are complete and checked; Start asks the vehicle for its SID_* parameters and
says clearly when it has none. Gains load from a .param file, are shown as a diff with
the vehicle's values and are uploaded after confirmation.
"""

from textual import on, work
from textual.containers import Horizontal, Vertical
from textual.widgets import (Button, DataTable, Footer, Header, Input, Label, ProgressBar,
                             Select, Static)

from gcs.app.screens.base import SectionScreen
from gcs.app.screens.confirm_arm import ConfirmScreen
from gcs.app.validation import (EXCITATION_AXES, EXCITATION_SIGNALS, InputError,
                                parse_excitation)
from gcs.app.widgets.messages_panel import MessagesPanel
from gcs.app.widgets.param_table import format_param

__all__ = ["TuneScreen", "EXCITATION_FIELDS", "NOT_AVAILABLE", "NOT_WIRED"]

# numeric fields of the excitation form with their defaults
EXCITATION_FIELDS = (("magnitude", "0.1"), ("f_start", "0.5"), ("f_stop", "10"),
                     ("duration", "30"), ("fade", "2"))
NOT_AVAILABLE = "excitation is not available on this vehicle yet (it has no SID_* parameters)"
NOT_WIRED = "the vehicle has SID_* parameters, but the app's excitation service is not wired yet"


def _show(value):
    return "-" if value is None else format_param(value)


class TuneScreen(SectionScreen):
    """Excitation, identified model and gains."""

    def compose(self):
        yield Header()
        with Horizontal(id="tune-main"):
            with Vertical(id="excitation", classes="panel"):
                yield Label("excitation", classes="title")
                yield Select([(a, a) for a in EXCITATION_AXES], value="roll", allow_blank=False,
                             id="exc-axis")
                yield Select([(s, s) for s in EXCITATION_SIGNALS], value="chirp",
                             allow_blank=False, id="exc-signal")
                for name, default in EXCITATION_FIELDS:
                    with Horizontal(classes="field"):
                        yield Label(name)
                        yield Input(default, id=f"exc-{name}")
                yield Label("", id="exc-error", classes="error")
                with Horizontal(classes="buttons"):
                    yield Button("Start", id="exc-start", variant="warning")
                    yield Button("Abort", id="exc-abort", variant="error")
                yield ProgressBar(total=100, show_eta=False, id="exc-progress")
            with Vertical(id="tuning", classes="panel"):
                yield Label("identified model", classes="title")
                yield Static("no model identified yet", id="model-summary")
                yield Label("gains", classes="title")
                yield Input(placeholder="gains .param file", id="gains-file")
                with Horizontal(classes="buttons"):
                    yield Button("Load gains", id="gains-load")
                    yield Button("Upload gains", id="gains-upload", disabled=True)
                yield Label("", id="gains-error", classes="error")
                yield DataTable(id="gains-table", cursor_type="row")
        yield MessagesPanel(id="tune-messages", classes="small")
        yield Footer()

    def on_mount(self):
        super().on_mount()
        self.gains = {}
        table = self.query_one("#gains-table", DataTable)
        for name in ("gain", "vehicle", "new"):
            table.add_column(name, key=name)

    def form_texts(self):
        """Field name → text of the excitation form."""
        texts = {"axis": self.query_one("#exc-axis", Select).value,
                 "signal": self.query_one("#exc-signal", Select).value}
        for name, _ in EXCITATION_FIELDS:
            texts[name] = self.query_one(f"#exc-{name}", Input).value
        return texts

    @on(Input.Changed, ".field Input")
    def field_changed(self, event):
        event.input.remove_class("-invalid")
        self.query_one("#exc-error", Label).update("")

    @on(Button.Pressed, "#exc-start")
    @work(exclusive=True, group="excitation")
    async def start(self):
        error = self.query_one("#exc-error", Label)
        for name, _ in EXCITATION_FIELDS:
            self.query_one(f"#exc-{name}", Input).remove_class("-invalid")
        try:
            request = parse_excitation(self.form_texts())
        except InputError as exc:
            error.update(str(exc))
            if exc.field in dict(EXCITATION_FIELDS):
                self.query_one(f"#exc-{exc.field}", Input).add_class("-invalid")
            return
        sysid = self.app.selected
        if sysid is None or not await self.app.session.excitation_available(sysid):
            error.update(NOT_AVAILABLE)
            self.app.show_report_text(NOT_AVAILABLE, ok=False)
            return
        text = f"{request.signal} on {request.axis}: {NOT_WIRED}"
        error.update(text)
        self.app.show_report_text(text, ok=False)

    @on(Button.Pressed, "#exc-abort")
    def abort(self):
        self.query_one("#exc-progress", ProgressBar).update(total=100, progress=0)
        self.query_one("#exc-error", Label).update("no excitation running")

    @on(Button.Pressed, "#gains-load")
    def load_gains(self):
        error = self.query_one("#gains-error", Label)
        path = self.query_one("#gains-file", Input).value.strip()
        if not path:
            error.update("enter a file name")
            return
        report = self.app.session.read_param_file(path)
        self.query_one("#gains-file", Input).set_class(not report.ok, "-invalid")
        if not report.ok:
            error.update(report.text)
            return
        params = self.app.session.params(self.app.selected)
        if not params:
            error.update("download the parameters first (params section)")
            return
        diffs = self.app.session.diff_params(self.app.selected, report.value)
        table = self.query_one("#gains-table", DataTable)
        table.clear()
        for d in diffs:
            table.add_row(d.name, _show(d.right), _show(d.left), key=d.name)
        unknown = sorted(set(report.value) - set(params))
        self.gains = {d.name: d.left for d in diffs if d.right is not None}
        text = f"{len(self.gains)} gains differ"
        if unknown:
            text += f"; unknown on the vehicle: {', '.join(unknown)}"
        error.update(text)
        self.query_one("#gains-upload", Button).disabled = not self.gains

    @on(Button.Pressed, "#gains-upload")
    @work(exclusive=True, group="gains")
    async def upload_gains(self):
        if not self.gains:
            return
        lines = ", ".join(f"{k}={format_param(v)}" for k, v in list(self.gains.items())[:6])
        if not await self.app.push_screen_wait(ConfirmScreen(
                f"Upload {len(self.gains)} gains to vehicle {self.app.selected}? {lines}",
                "Upload")):
            return
        report = await self.app.session.set_params(self.app.selected, dict(self.gains))
        self.query_one("#gains-error", Label).update(report.text)
        self.app.show_report(report)
        if report.ok:
            self.gains = {}
            self.query_one("#gains-upload", Button).disabled = True
