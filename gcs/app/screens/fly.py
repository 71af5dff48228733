"""`FlyScreen`: vehicle list, flight panel, map, live plots and messages."""

from textual import on
from textual.containers import Horizontal, Vertical
from textual.widgets import Footer, Header, Select, TabbedContent, TabPane

from gcs.app.screens.base import SectionScreen
from gcs.app.widgets.flight_panel import FlightPanel
from gcs.app.widgets.map_view import MapView
from gcs.app.widgets.messages_panel import MessagesPanel
from gcs.app.widgets.plots import PLOTS, WINDOWS, TelemetryPlot
from gcs.app.widgets.vehicle_list import VehicleList

__all__ = ["FlyScreen"]


class FlyScreen(SectionScreen):
    """The flying view of the selected vehicle."""

    BINDINGS = [("w", "next_window", "plot window")]

    def compose(self):
        yield Header()
        with Horizontal(id="fly-body"):
            with Vertical(id="fly-left"):
                yield VehicleList(id="vehicles")
                yield FlightPanel(id="flight")
            with Vertical(id="fly-right"):
                yield MapView(id="map")
                with Horizontal(id="plot-bar"):
                    yield Select([(f"{w} s", w) for w in WINDOWS], value=WINDOWS[1],
                                 allow_blank=False, id="window")
                with TabbedContent(id="plots"):
                    for kind, (title, _, _) in PLOTS.items():
                        with TabPane(kind, id=f"tab-{kind}"):
                            yield TelemetryPlot(kind, id=f"plot-{kind}")
        yield MessagesPanel(id="messages")
        yield Footer()

    @property
    def window(self):
        """The plot time window, s."""
        return self.query_one("#window", Select).value

    def action_next_window(self):
        select = self.query_one("#window", Select)
        select.value = WINDOWS[(WINDOWS.index(select.value) + 1) % len(WINDOWS)]

    @on(Select.Changed, "#window")
    def window_changed(self):
        self._last.pop("plot", None)

    @on(TabbedContent.TabActivated)
    def tab_changed(self):
        self._last.pop("plot", None)

    @on(VehicleList.Chosen)
    def vehicle_chosen(self, event):
        self.app.select_vehicle(event.system_id)

    def show_selected(self, view):
        # the flight panel at once; list marker, map track and plots at the next tick
        self.query_one(FlightPanel).view = view

    def show_fleet(self, views, selected):
        view = self.selected_view(views)
        self.query_one(FlightPanel).view = view
        if self.every("list", 0.25):
            self.query_one(VehicleList).show(views, selected)
        session = self.app.session
        if self.every("map", 0.5):
            track = session.history(selected).track if selected is not None else []
            self.query_one(MapView).show(views, selected, session.mission_items, track)
        if selected is not None and self.every("plot", 0.5):
            active = self.query_one(TabbedContent).active
            kind = active.removeprefix("tab-")
            self.query_one(f"#plot-{kind}", TelemetryPlot).show(session.history(selected),
                                                                self.window)
