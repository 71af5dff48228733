"""`TuneScreen`: excitation (system identification) and gain tuning.

The excitation form offers what the selected vehicle flies (helicopter roll, pitch,
yaw at angle, rate or mixer level and collective; plane aileron and elevator at angle,
rate or mixer level, rudder at rate or mixer level, and altitude; the input levels come
from `gcs.excitation.input_levels`, starting at `default_level`: the helicopter's rate
loop, the plane's mixer), with the magnitude's unit for the chosen axis. It is checked by the
same `ExcitationSpec` rules as ``gcs excite``; Start asks for confirmation (the
aircraft moves), then `gcs.excitation.run_excitation` runs in a worker, the progress
bar follows the vehicle's clock and the outcome (finished, or aborted with the
vehicle's reason) is shown here and in the messages log. Abort sends aux 184 low.
Afterwards the on-board log can be downloaded (the destination is checked first).

An identified-model file (``gcs ident --out``) loads into a summary (order, poles and
zeros, DC gain, bandwidth, fit, W2hat). Gains load from a .param file and are shown as
a diff with the vehicle's values. A state-space controller file (``gcs synth``'s export,
a ``<P>_CRC`` set) goes through ``gcs tune upload``'s flow (`gcs.tune_command`): after
confirmation its values are staged with echo verification, the CRC is committed and
``<P>_ACTIVE`` read back, or the vehicle's refusal shown; other gains are set after
confirmation.
"""

from textual import on, work
from textual.containers import Horizontal, Vertical
from textual.widgets import (Button, DataTable, Footer, Header, Input, Label, ProgressBar,
                             Select, Static)

from gcs.app.model_summary import model_summary
from gcs.app.screens.base import SectionScreen
from gcs.app.screens.confirm_arm import ConfirmScreen
from gcs.app.session import Report, in_flight
from gcs.app.validation import InputError, parse_excitation, parse_output_path
from gcs.app.widgets.messages_panel import MessagesPanel
from gcs.app.widgets.param_table import format_param
from gcs.excitation import (HELI_AXES, PLANE_AXES, SIGNAL_TYPES, ExcitationSpecError,
                            default_level, input_levels, magnitude_unit, resolve_axis)

__all__ = ["TuneScreen", "EXCITATION_FIELDS", "NOT_AVAILABLE", "NOT_FLYING", "NO_MODEL"]

# numeric fields of the excitation form, (name, label, default) in form rows; a blank
# fade takes the default of gcs.excitation.ExcitationSpec
EXCITATION_FIELDS = (("magnitude", "magnitude", "10"), ("f_start", "f_start Hz", "0.5"),
                     ("f_stop", "f_stop Hz", "5"), ("duration", "duration s", "30"),
                     ("fade_in", "fade_in s", ""), ("fade_out", "fade_out s", ""))
_ROWS = (("magnitude",), ("f_start", "f_stop"), ("duration", "fade_in", "fade_out"))
# a magnitude that suits each unit, offered while the user has not typed one
_DEFAULT_MAGNITUDE = {"deg": "5", "deg/s": "10", "-1..1": "0.05", "m": "5", "": "10"}
NOT_AVAILABLE = "excitation is not available on this vehicle yet (it has no SID_* parameters)"
NOT_FLYING = "excitation needs a flying vehicle (armed, in the air, holding position)"
NO_MODEL = "no model loaded (an identified model: gcs ident --out FILE)"


def _show(value):
    return "-" if value is None else format_param(value)


class TuneScreen(SectionScreen):
    """Excitation, identified model and gains.

    Attributes
    ----------
    heli : bool
        The form offers helicopter axes (else plane axes): the selected vehicle's type.
    running : bool
        An excitation started here is running.
    outcome : ExcitationOutcome or None
        How the last one ended.
    """

    heli = True
    running = False
    outcome = None
    _unit = "deg/s"
    _abort_text = ""

    def compose(self):
        fields = {name: (label, default) for name, label, default in EXCITATION_FIELDS}
        yield Header()
        with Horizontal(id="tune-main"):
            with Vertical(id="excitation", classes="panel"):
                yield Label("excitation", classes="title")
                with Horizontal(classes="field"):
                    yield Label("axis")
                    yield Select([(a, a) for a in HELI_AXES], value="roll", allow_blank=False,
                                 id="exc-axis")
                    yield Label("input")
                    yield Select([(x, x) for x in input_levels("roll", True)], value="rate",
                                 allow_blank=False, id="exc-level")
                with Horizontal(classes="field"):
                    yield Label("signal")
                    yield Select([(s, s) for s in SIGNAL_TYPES], value="chirp",
                                 allow_blank=False, id="exc-signal")
                for row in _ROWS:
                    with Horizontal(classes="field"):
                        for name in row:
                            label, default = fields[name]
                            yield Label(label)
                            yield Input(default, placeholder="auto" if name.startswith("fade") else "",
                                        id=f"exc-{name}")
                        if name == "magnitude":
                            yield Label("deg/s", id="exc-unit")
                yield Label("", id="exc-error", classes="error")
                with Horizontal(classes="buttons"):
                    yield Button("Start", id="exc-start", variant="warning")
                    yield Button("Abort", id="exc-abort", variant="error")
                yield ProgressBar(total=100, show_eta=False, id="exc-progress")
                yield Label("no excitation run yet", id="exc-status")
                with Horizontal(classes="buttons"):
                    yield Button("Download log", id="exc-download", disabled=True)
                    yield Input(placeholder="save log to (default: current directory)",
                                id="exc-log-out")
                yield Label("", id="exc-log-error", classes="error")
            with Vertical(id="tuning", classes="panel"):
                yield Label("identified model", classes="title")
                with Horizontal(classes="buttons"):
                    yield Input(placeholder="model .json (gcs ident --out)", id="model-file")
                    yield Button("Load model", id="model-load")
                yield Label("", id="model-error", classes="error")
                yield Static(NO_MODEL, id="model-summary")
                yield Label("gains", classes="title")
                yield Input(placeholder="gains or controller .param file", id="gains-file")
                with Horizontal(classes="buttons"):
                    yield Button("Load gains", id="gains-load")
                    yield Button("Upload gains", id="gains-upload", disabled=True)
                    yield ProgressBar(total=100, show_eta=False, id="gains-progress")
                yield Label("", id="gains-error", classes="error")
                yield Label("", id="gains-status")
                yield DataTable(id="gains-table", cursor_type="row")
        yield MessagesPanel(id="tune-messages", classes="small")
        yield Footer()

    def on_mount(self):
        super().on_mount()
        self.gains = {}
        self.plan = None    # a state-space controller to commit (gcs.tune_command.UploadPlan)
        self.target = None  # the vehicle the loaded gains were compared with
        self.model = None   # the loaded gcs.ident.model_file.ModelFile
        table = self.query_one("#gains-table", DataTable)
        for name in ("gain", "vehicle", "new"):
            table.add_column(name, key=name)

    # --- excitation form ---------------------------------------------------------------
    def show_fleet(self, views, selected):
        view = self.selected_view(views)
        if view is not None and view.is_copter != self.heli:
            self.heli = view.is_copter
            axes = HELI_AXES if self.heli else PLANE_AXES
            self.query_one("#exc-axis", Select).set_options([(a, a) for a in axes])
            # the new type's first axis at its default level (axis_changed keeps it)
            level = self.query_one("#exc-level", Select)
            level.set_options([(x, x) for x in input_levels(axes[0], self.heli)])
            level.value = default_level(axes[0], self.heli)

    def form_texts(self):
        """Field name → text of the excitation form."""
        texts = {name: self.query_one(f"#exc-{name}", Select).value
                 for name in ("axis", "level", "signal")}
        for name, _, _ in EXCITATION_FIELDS:
            texts[name] = self.query_one(f"#exc-{name}", Input).value
        return texts

    @on(Select.Changed, "#exc-axis")
    def axis_changed(self, event):
        if event.value not in (HELI_AXES if self.heli else PLANE_AXES):
            return  # posted before the vehicle type changed: its options are gone
        level = self.query_one("#exc-level", Select)
        levels = input_levels(event.value, self.heli) or ("rate",)
        keep = level.value if level.value in levels else (default_level(event.value, self.heli) or levels[0])
        level.set_options([(x, x) for x in levels])
        level.value = keep
        level.disabled = len(levels) < 2
        self._show_unit()

    @on(Select.Changed, "#exc-level")
    def level_changed(self):
        self._show_unit()

    def _show_unit(self):
        texts = self.form_texts()
        try:
            unit = magnitude_unit(resolve_axis(texts["axis"], texts["level"], self.heli))
        except ExcitationSpecError:
            unit = ""
        magnitude = self.query_one("#exc-magnitude", Input)
        if magnitude.value.strip() == _DEFAULT_MAGNITUDE[self._unit]:
            magnitude.value = _DEFAULT_MAGNITUDE[unit]
        self._unit = unit
        self.query_one("#exc-unit", Label).update(unit or "-")

    @on(Input.Changed, ".field Input")
    def field_changed(self, event):
        event.input.remove_class("-invalid")
        self.query_one("#exc-error", Label).update("")

    def _status(self, text):
        self.query_one("#exc-status", Label).update(text)

    def _progress(self, elapsed, total):
        if not self.every("excitation-progress", 0.1):
            return  # telemetry arrives faster than a terminal is worth repainting
        self.query_one("#exc-progress", ProgressBar).update(total=total, progress=min(elapsed, total))
        self._status(f"running: {min(elapsed, total):.1f} / {total:g} s (vehicle clock)"
                     + (f"; {self._abort_text}" if self._abort_text else ""))

    @on(Button.Pressed, "#exc-start")
    @work(exclusive=True, group="excitation")
    async def start(self):
        # Start is disabled while a run is followed (a new worker would cancel it)
        error = self.query_one("#exc-error", Label)
        for name, _, _ in EXCITATION_FIELDS:
            self.query_one(f"#exc-{name}", Input).remove_class("-invalid")
        try:
            spec = parse_excitation(self.form_texts(), self.heli)
        except InputError as exc:
            error.update(str(exc))
            if exc.field in {name for name, _, _ in EXCITATION_FIELDS}:
                self.query_one(f"#exc-{exc.field}", Input).add_class("-invalid")
            return
        sysid = self.app.selected
        if sysid is None or not await self.app.session.excitation_available(sysid):
            error.update(NOT_AVAILABLE)
            self.app.show_report_text(NOT_AVAILABLE, ok=False)
            return
        view = self.app.selected_view()
        if view is None or not in_flight(view):
            error.update(NOT_FLYING)
            self.app.show_report_text(NOT_FLYING, ok=False)
            return
        summary = spec.summary(self.heli)
        if not await self.app.push_screen_wait(ConfirmScreen(
                f"Start {summary} on vehicle {sysid}? The aircraft will move.", "Start")):
            self.app.show_report_text("excitation cancelled")
            return
        self.running = True
        self._abort_text = ""
        self.query_one("#exc-start", Button).disabled = True
        self.query_one("#exc-download", Button).disabled = True
        self.query_one("#exc-progress", ProgressBar).update(total=spec.record_s, progress=0)
        self._status(f"starting {summary}")
        try:
            report = await self.app.session.run_excitation(sysid, spec, progress=self._progress)
        finally:
            self.running = False
            self.query_one("#exc-start", Button).disabled = False
        self.outcome = report.value
        if report.value is not None and report.value.finished:
            self.query_one("#exc-progress", ProgressBar).update(progress=spec.record_s)
        self._status(report.text)
        self.app.show_report(report)
        self.query_one("#exc-download", Button).disabled = report.value is None

    @on(Button.Pressed, "#exc-abort")
    @work(exclusive=True, group="excitation-abort")
    async def abort(self):
        # sent even when this screen started nothing: the input may come from `gcs excite`
        sysid = self.app.selected
        if sysid is None:
            self._status("no vehicle selected")
            return
        report = await self.app.session.abort_excitation(sysid)
        self._abort_text = report.text if self.running else ""
        self._status(report.text)
        self.app.show_report(report)

    @on(Button.Pressed, "#exc-download")
    @work(exclusive=True, group="excitation-log")
    async def download_log(self):
        out = self.check_log_out()
        if out is False:
            return  # a destination the log could not be saved to: nothing is downloaded
        bar = self.query_one("#exc-progress", ProgressBar)

        def progress(done, total):
            if done >= total or self.every("log-progress", 0.2):  # one call per LOG_DATA
                bar.update(total=max(total, 1), progress=done)

        self._status("downloading the on-board log")
        report = await self.app.session.download_log(self.app.selected, out, progress=progress)
        self._status(report.text)
        self.app.show_report(report)

    @on(Input.Submitted, "#exc-log-out")
    def check_log_out(self):
        """The log destination (None: the current directory), or False with an inline error."""
        field = self.query_one("#exc-log-out", Input)
        error = self.query_one("#exc-log-error", Label)
        try:
            out = parse_output_path(field.value, "save log to")
        except InputError as exc:
            field.add_class("-invalid")
            error.update(str(exc))
            return False
        field.remove_class("-invalid")
        error.update("")
        return None if out is None else str(out)

    @on(Input.Changed, "#exc-log-out, #model-file, #gains-file")
    def file_field_changed(self, event):
        event.input.remove_class("-invalid")
        errors = {"exc-log-out": "#exc-log-error", "model-file": "#model-error",
                  "gains-file": "#gains-error"}
        self.query_one(errors[event.input.id], Label).update("")

    # --- identified model ------------------------------------------------------------
    @on(Button.Pressed, "#model-load")
    @on(Input.Submitted, "#model-file")
    def load_model(self):
        """Read the model file and show its summary (a bad file: inline error, the last
        good model stays shown)."""
        field = self.query_one("#model-file", Input)
        error = self.query_one("#model-error", Label)
        path = field.value.strip()
        report = (self.app.session.read_model_file(path) if path
                  else Report(False, "enter a model file name (gcs ident --out FILE)"))
        field.set_class(not report.ok, "-invalid")
        error.update("" if report.ok else report.text)
        if report.ok:
            self.model = report.value
            self.query_one("#model-summary", Static).update(model_summary(report.value, path))

    # --- gains and controllers -------------------------------------------------------
    def _gains_progress(self, done, total):
        if done >= total or self.every("gains-progress", 0.1):
            self.query_one("#gains-progress", ProgressBar).update(total=max(total, 1),
                                                                  progress=done)

    def _show_diffs(self, diffs):
        table = self.query_one("#gains-table", DataTable)
        table.clear()
        for d in diffs:
            table.add_row(d.name, _show(d.right), _show(d.left), key=d.name)

    @on(Button.Pressed, "#gains-load")
    @on(Input.Submitted, "#gains-file")
    @work(exclusive=True, group="gains")
    async def load_gains(self):
        """Read the file and diff it with the vehicle; a controller file is checked as
        ``gcs tune upload`` checks it and diffed against a fresh parameter download."""
        error = self.query_one("#gains-error", Label)
        status = self.query_one("#gains-status", Label)
        field = self.query_one("#gains-file", Input)
        upload = self.query_one("#gains-upload", Button)
        self.gains, self.plan = {}, None
        upload.disabled = True
        self._show_diffs([])
        status.update("")
        path = field.value.strip()
        session = self.app.session
        report = session.read_param_file(path) if path else Report(False, "enter a file name")
        # a checksummed set (<P>_CRC) is a state-space controller: gcs tune upload's checks
        if report.ok and any(name.endswith("_CRC") for name in report.value):
            report = session.read_controller_file(path)
            controller = report.value
        else:
            controller = None
        field.set_class(not report.ok, "-invalid")
        error.update("" if report.ok else report.text)
        if not report.ok:
            return
        self.target = sysid = self.app.selected
        if sysid is None:
            error.update("no vehicle selected")
            return
        if controller is not None:
            status.update(f"{report.text}: reading vehicle {sysid}'s parameters")
            planned = await session.plan_controller(sysid, controller,
                                                    progress=self._gains_progress)
            if not planned.ok:
                status.update("")
                error.update(planned.text)
                return
            plan = planned.value
            self._show_diffs(plan.diffs)
            self.plan = plan
            active = controller.active_name
            default = " (the default loop)" if plan.active == 0 else ""
            status.update(f"{report.text}: {planned.text}; flying now {active} = "
                          f"{_show(plan.active)}{default}")
            upload.disabled = False  # even with nothing to write: the commit may still be due
            return
        params = session.params(sysid)
        if not params:
            error.update("download the parameters first (params section)")
            return
        diffs = session.diff_params(sysid, report.value)
        self._show_diffs(diffs)
        unknown = sorted(set(report.value) - set(params))
        self.gains = {d.name: d.left for d in diffs if d.right is not None}
        text = f"{len(self.gains)} gains differ"
        if unknown:
            text += f"; unknown on the vehicle: {', '.join(unknown)}"
        status.update(text)
        upload.disabled = not self.gains

    @on(Button.Pressed, "#gains-upload")
    @work(exclusive=True, group="gains")
    async def upload_gains(self):
        """After confirmation: commit the controller (``gcs tune upload``'s steps) or set
        the gains; the vehicle's answer is shown either way."""
        sysid = self.target
        error = self.query_one("#gains-error", Label)
        status = self.query_one("#gains-status", Label)
        upload = self.query_one("#gains-upload", Button)
        if self.plan is not None:
            plan, cf = self.plan, self.plan.file
            names = ", ".join(list(plan.changes)[:6]) + (" ..." if len(plan.changes) > 6 else "")
            if not await self.app.push_screen_wait(ConfirmScreen(
                    f"Write {len(plan.changes)} values to vehicle {sysid} ({names or 'none'}) and "
                    f"commit the {cf.prefix[:-1]} controller, CRC {cf.crc}? The controller it "
                    "flies changes.", "Commit")):
                self.app.show_report_text("controller upload cancelled")
                return
            upload.disabled = True
            self.plan = None  # what the vehicle holds changes now: load again to diff again
            status.update(f"writing {len(plan.changes)} values, then {cf.commit_name} = {cf.crc}")
            report = await self.app.session.commit_controller(sysid, plan,
                                                              progress=self._gains_progress)
            status.update(report.text if report.ok else "not committed")
            error.update("" if report.ok else report.text)
            self.app.show_report(report)
            return
        if not self.gains:
            return
        lines = ", ".join(f"{k}={format_param(v)}" for k, v in list(self.gains.items())[:6])
        if not await self.app.push_screen_wait(ConfirmScreen(
                f"Upload {len(self.gains)} gains to vehicle {sysid}? {lines}", "Upload")):
            return
        report = await self.app.session.set_params(sysid, dict(self.gains),
                                                   progress=self._gains_progress)
        status.update(report.text if report.ok else "")
        error.update("" if report.ok else report.text)
        self.app.show_report(report)
        if report.ok:
            self.gains = {}
            upload.disabled = True
