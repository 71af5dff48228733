"""`SectionScreen`: what every mode's screen shares (fleet updates, messages panel)."""

import time

from textual.screen import Screen

from gcs.app.widgets.messages_panel import MessagesPanel

__all__ = ["SectionScreen"]


class SectionScreen(Screen):
    """A mode's screen: gets the app's fleet snapshots while it is the current screen.

    Subclasses implement `show_fleet(views, selected)`; `every(name, period)` throttles
    the costlier redraws. A newly selected vehicle is shown at once by
    `show_selected(view)` (the cheap panels); everything else follows at the next
    snapshot tick, so a key press never waits for maps, plots and tables to redraw.
    """

    def on_mount(self):
        self._last = {}
        self.watch(self.app, "fleet", self._fleet_changed, init=False)
        self.watch(self.app, "selected", self._selected_changed, init=False)

    def _selected_changed(self, selected):
        self._last = {}  # every panel shows the newly selected vehicle at the next tick
        if self.is_current:
            self.show_selected(self.selected_view(self.app.fleet))

    def on_screen_resume(self):
        self._last = {}
        self._fleet_changed(self.app.fleet)

    def _fleet_changed(self, views):
        if not self.is_current:
            return
        self.show_fleet(views, self.app.selected)
        if self.every("messages", 0.25):
            for panel in self.query(MessagesPanel):
                panel.show(self.app.session.log)

    def every(self, name, period):
        """True at most once per `period` seconds for `name`."""
        now = time.monotonic()
        if now - self._last.get(name, -1e9) >= period:
            self._last[name] = now
            return True
        return False

    def selected_view(self, views):
        """The view of the app's selected vehicle, or None."""
        selected = self.app.selected
        return next((v for v in views if v.system_id == selected), None)

    def show_fleet(self, views, selected):
        """Update the widgets from a new snapshot (override)."""

    def show_selected(self, view):
        """Show a newly selected vehicle's `view` (or None) where that is cheap (override)."""
