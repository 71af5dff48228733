"""`ParamsScreen`: search, edit (checked), download, and load/save/diff .param files."""

from textual import on, work
from textual.containers import Horizontal, Vertical
from textual.widgets import (Button, DataTable, Footer, Header, Input, Label, ProgressBar)

from gcs.app.screens.base import SectionScreen
from gcs.app.screens.confirm_arm import ConfirmScreen
from gcs.app.validation import InputError, parse_param_value
from gcs.app.widgets.messages_panel import MessagesPanel
from gcs.app.widgets.param_table import ParamTable, format_param

__all__ = ["ParamsScreen"]


def _show(value):
    return "-" if value is None else format_param(value)


class ParamsScreen(SectionScreen):
    """The selected vehicle's parameters."""

    def compose(self):
        yield Header()
        with Horizontal(classes="toolbar"):
            yield Input(placeholder="search", id="param-search")
            yield Button("Download", id="param-download", variant="primary")
            yield ProgressBar(total=100, show_eta=False, id="param-progress")
            yield Label("", id="param-transfer")
        with Horizontal(id="param-main"):
            yield ParamTable(id="param-table")
            with Vertical(id="param-side"):
                yield Label("select a parameter", id="param-name")
                yield Input(placeholder="new value", id="param-value")
                yield Label("", id="param-error", classes="error")
                yield Button("Set", id="param-set", variant="primary")
                yield Input(placeholder=".param file", id="param-file")
                with Horizontal(classes="buttons"):
                    yield Button("Load", id="param-load")
                    yield Button("Save", id="param-save")
                    yield Button("Diff", id="param-diff")
                yield Label("", id="param-file-error", classes="error")
                yield DataTable(id="param-diff-table", cursor_type="row")
                yield Button("Apply file values", id="param-apply", disabled=True)
        yield MessagesPanel(id="param-messages", classes="small")
        yield Footer()

    def on_mount(self):
        super().on_mount()
        self.editing = None
        self.pending = {}
        diff = self.query_one("#param-diff-table", DataTable)
        for name in ("name", "file", "vehicle"):
            diff.add_column(name, key=name)

    def show_fleet(self, views, selected):
        if self.every("params", 0.5):
            self._refresh()

    def _refresh(self):
        params = self.app.session.params(self.app.selected)
        self.query_one(ParamTable).show(params, self.query_one("#param-search", Input).value)

    @on(Input.Changed, "#param-search")
    def search_changed(self):
        self._refresh()

    @on(DataTable.RowHighlighted, "#param-table")
    def param_highlighted(self, event):
        if event.row_key is None or event.row_key.value is None:
            return
        param = self.app.session.params(self.app.selected).get(event.row_key.value)
        if param is None:
            return
        self.editing = param.name
        self.query_one("#param-name", Label).update(
            f"{param.name} = {format_param(param.value)} ({param.type_name})")
        field = self.query_one("#param-value", Input)
        field.value = format_param(param.value)
        field.remove_class("-invalid")
        self.query_one("#param-error", Label).update("")

    @on(Input.Changed, "#param-value")
    def value_changed(self):
        self.query_one("#param-value", Input).remove_class("-invalid")
        self.query_one("#param-error", Label).update("")

    @on(Button.Pressed, "#param-set")
    @on(Input.Submitted, "#param-value")
    def set_pressed(self):
        self.set_value()

    @work(exclusive=True, group="param-set")
    async def set_value(self):
        """Check the typed value; only a good one is sent."""
        error = self.query_one("#param-error", Label)
        field = self.query_one("#param-value", Input)
        param = self.app.session.params(self.app.selected).get(self.editing or "")
        if param is None:
            error.update("select a parameter first")
            return
        try:
            value = parse_param_value(field.value, param)
        except InputError as exc:
            error.update(str(exc))
            field.add_class("-invalid")
            return
        field.remove_class("-invalid")
        error.update(f"setting {param.name}...")
        report = await self.app.session.set_param(self.app.selected, param.name, value)
        error.update("" if report.ok else report.text)
        self.app.show_report(report)
        self._refresh()

    @on(Button.Pressed, "#param-download")
    @work(exclusive=True, group="param-download")
    async def download(self):
        bar = self.query_one("#param-progress", ProgressBar)
        label = self.query_one("#param-transfer", Label)
        bar.update(total=100, progress=0)

        def progress(done, total):
            bar.update(total=max(total, 1), progress=done)
            label.update(f"download {done}/{total}")

        report = await self.app.session.download_params(self.app.selected, progress)
        if report.ok:
            bar.update(total=max(len(report.value), 1), progress=max(len(report.value), 1))
            label.update(f"{len(report.value)} parameters")
        else:
            label.update(report.text)
        self.app.show_report(report)
        self._refresh()

    # --- files -----------------------------------------------------------------------
    def _file_path(self):
        path = self.query_one("#param-file", Input).value.strip()
        if not path:
            self.query_one("#param-file-error", Label).update("enter a file name")
        return path

    def _show_diff(self, wanted):
        error = self.query_one("#param-file-error", Label)
        params = self.app.session.params(self.app.selected)
        if not params:
            error.update("download the parameters first")
            return None
        diffs = self.app.session.diff_params(self.app.selected, wanted)
        table = self.query_one("#param-diff-table", DataTable)
        table.clear()
        for d in diffs:
            table.add_row(d.name, _show(d.left), _show(d.right), key=d.name)
        unknown = sorted(set(wanted) - set(params))
        text = f"{len(diffs)} differences"
        if unknown:
            text += f"; the vehicle has no {', '.join(unknown[:5])}" + ("..." if len(unknown) > 5 else "")
        error.update(text)
        return diffs, unknown

    def _read_file(self):
        path = self._file_path()
        if not path:
            return None
        report = self.app.session.read_param_file(path)
        field = self.query_one("#param-file", Input)
        field.set_class(not report.ok, "-invalid")
        if not report.ok:
            self.query_one("#param-file-error", Label).update(report.text)
            return None
        return report.value

    @on(Button.Pressed, "#param-diff")
    def diff(self):
        wanted = self._read_file()
        if wanted is not None:
            self._show_diff(wanted)
            self.query_one("#param-apply", Button).disabled = True

    @on(Button.Pressed, "#param-load")
    def load(self):
        wanted = self._read_file()
        if wanted is None:
            return
        shown = self._show_diff(wanted)
        if shown is None:
            return
        diffs, unknown = shown
        self.pending = {d.name: d.left for d in diffs if d.left is not None and d.right is not None}
        apply = self.query_one("#param-apply", Button)
        apply.disabled = not self.pending
        apply.label = f"Apply {len(self.pending)} values"

    @on(Button.Pressed, "#param-save")
    def save(self):
        path = self._file_path()
        if path:
            report = self.app.session.save_params(self.app.selected, path)
            self.query_one("#param-file-error", Label).update(report.text)

    @on(Button.Pressed, "#param-apply")
    @work(exclusive=True, group="param-apply")
    async def apply(self):
        if not self.pending:
            return
        if not await self.app.push_screen_wait(ConfirmScreen(
                f"Set {len(self.pending)} parameters on vehicle {self.app.selected}?", "Set")):
            return
        bar = self.query_one("#param-progress", ProgressBar)
        bar.update(total=len(self.pending), progress=0)
        report = await self.app.session.set_params(
            self.app.selected, dict(self.pending),
            lambda done, total: bar.update(total=total, progress=done))
        self.app.show_report(report)
        self.pending = {}
        self.query_one("#param-apply", Button).disabled = True
        self._refresh()
