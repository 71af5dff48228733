"""`MissionScreen`: load/save .plan and QGC WPL files, edit items, upload and download."""

from textual import on, work
from textual.containers import Horizontal, Vertical
from textual.widgets import Button, DataTable, Footer, Header, Input, Label, ProgressBar

from gcs.app.screens.base import SectionScreen
from gcs.app.validation import InputError, parse_mission_fields
from gcs.app.widgets.messages_panel import MessagesPanel
from gcs.app.widgets.mission_item_form import MissionItemForm
from gcs.app.widgets.mission_table import MissionTable
from gcs.mission_item import renumber

__all__ = ["MissionScreen"]


class MissionScreen(SectionScreen):
    """The mission of the selected vehicle and the file being edited."""

    def compose(self):
        yield Header()
        with Vertical(id="mission-body"):
            with Horizontal(classes="toolbar"):
                yield Input(placeholder="mission file (.plan or QGC WPL)", id="mission-path")
                yield Button("Load", id="mission-load")
                yield Button("Save", id="mission-save")
            yield Label("", id="mission-file-error", classes="error")
            with Horizontal(classes="toolbar"):
                yield Button("Upload", id="mission-upload", variant="primary")
                yield Button("Download", id="mission-download")
                yield ProgressBar(total=100, show_eta=False, id="mission-progress")
                yield Label("", id="mission-transfer")
            yield Label("no mission on the vehicle yet", id="mission-status")
            with Horizontal(id="mission-main"):
                yield MissionTable(id="mission-table")
                yield MissionItemForm(id="mission-form")
        yield MessagesPanel(id="mission-messages", classes="small")
        yield Footer()

    def on_screen_resume(self):
        super().on_screen_resume()
        self._refresh_table()

    def _refresh_table(self, view=None):
        view = view or self.app.selected_view()
        current = view.mission_current if view is not None else None
        reached = view.last_reached if view is not None else None
        self.query_one(MissionTable).show(self.app.session.mission_items, current, reached)

    def show_fleet(self, views, selected):
        if not self.every("mission", 0.25):
            return
        view = self.selected_view(views)
        self._refresh_table(view)
        if view is not None and view.mission_current is not None:
            total = view.mission_total if view.mission_total is not None else "?"
            dist = f", {view.wp_distance:.0f} m to waypoint" if view.wp_distance is not None else ""
            reached = f", reached {view.last_reached}" if view.last_reached is not None else ""
            self.query_one("#mission-status", Label).update(
                f"vehicle {view.system_id} {view.mode}: item {view.mission_current}/{total}"
                f"{reached}{dist}")

    # --- files -----------------------------------------------------------------------
    @on(Button.Pressed, "#mission-load")
    @on(Input.Submitted, "#mission-path")
    def load(self):
        path = self.query_one("#mission-path", Input).value.strip()
        error = self.query_one("#mission-file-error", Label)
        if not path:
            error.update("enter a file name")
            return
        report = self.app.session.load_mission(path)
        error.update("" if report.ok else report.text)
        self.query_one("#mission-path", Input).set_class(not report.ok, "-invalid")
        self._refresh_table()

    @on(Button.Pressed, "#mission-save")
    def save(self):
        path = self.query_one("#mission-path", Input).value.strip()
        error = self.query_one("#mission-file-error", Label)
        if not path:
            error.update("enter a file name")
            return
        view = self.app.selected_view()
        kwargs = {"mav_type": view.mav_type} if view is not None else {}
        report = self.app.session.save_mission(path, **kwargs)
        error.update("" if report.ok else report.text)
        self.query_one("#mission-path", Input).set_class(not report.ok, "-invalid")

    # --- editing ---------------------------------------------------------------------
    @on(DataTable.RowHighlighted, "#mission-table")
    def item_highlighted(self, event):
        items = self.app.session.mission_items
        if event.row_key is not None and event.row_key.value is not None:
            seq = int(event.row_key.value)
            form = self.query_one(MissionItemForm)
            if 0 <= seq < len(items) and not (form.seq == seq and form.item == items[seq]):
                form.load(items[seq])

    @on(MissionItemForm.Applied)
    def item_applied(self, event):
        form = self.query_one(MissionItemForm)
        items = self.app.session.mission_items
        if not 0 <= event.seq < len(items):
            form.show_error(None, f"item {event.seq} no longer exists")
            return
        try:
            item = parse_mission_fields(items[event.seq], event.texts)
        except InputError as exc:
            form.show_error(exc.field, str(exc))
            return
        items[event.seq] = item
        self.app.session.mission_items = renumber(items)
        form.item = self.app.session.mission_items[event.seq]
        form.show_error(None, f"item {event.seq} changed (upload to send it)")
        self._refresh_table()

    # --- transfers -------------------------------------------------------------------
    def _progress(self, what):
        bar = self.query_one("#mission-progress", ProgressBar)
        label = self.query_one("#mission-transfer", Label)

        def progress(done, total):
            bar.update(total=max(total, 1), progress=done)
            label.update(f"{what} {done}/{total}")

        bar.update(total=100, progress=0)
        label.update(f"{what}...")
        return progress

    @on(Button.Pressed, "#mission-upload")
    @work(exclusive=True, group="mission")
    async def upload(self):
        sysid = self.app.selected
        if not self.app.session.mission_items:
            self.query_one("#mission-file-error", Label).update("load a mission file first")
            return
        report = await self.app.session.upload_mission(sysid, self._progress("upload"))
        self.query_one("#mission-transfer", Label).update(report.text)
        self.app.show_report(report)

    @on(Button.Pressed, "#mission-download")
    @work(exclusive=True, group="mission")
    async def download(self):
        sysid = self.app.selected
        report = await self.app.session.download_mission(sysid, self._progress("download"))
        if report.ok and not report.value:
            self.query_one("#mission-progress", ProgressBar).update(total=1, progress=1)
        self.query_one("#mission-transfer", Label).update(report.text)
        self.app.show_report(report)
        self._refresh_table()
