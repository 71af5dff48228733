"""`TelemetryPlot`: one live plot (textual-plotext) of a vehicle's recent history."""

import math

from textual_plotext import PlotextPlot

__all__ = ["TelemetryPlot", "PLOTS", "WINDOWS"]

# plot kind → (title, y label, [(series, legend)])
PLOTS = {
    "altitude": ("altitude and target", "m", [("altitude", "alt"),
                                              ("altitude_target", "target")]),
    "attitude": ("attitude", "deg", [("roll", "roll"), ("pitch", "pitch")]),
    "tracking": ("tracking error", "m", [("xtrack_error", "cross-track"),
                                         ("alt_error", "altitude")]),
    "outputs": ("control outputs (SERVO_OUTPUT_RAW)", "us", [
        ("servo1", "ch1"), ("servo2", "ch2"), ("servo3", "ch3"), ("servo4", "ch4")]),
}
# selectable time windows, s
WINDOWS = (10, 30, 60, 120, 300)


class TelemetryPlot(PlotextPlot):
    """A plot of one `PLOTS` kind; call `show` with a `History` and a window (s)."""

    DEFAULT_CSS = """
    TelemetryPlot { height: 1fr; min-height: 8; }
    """

    def __init__(self, kind, **kwargs):
        super().__init__(**kwargs)
        self.kind = kind
        self.points = 0

    def show(self, history, window):
        """Redraw from `history` over the last `window` seconds."""
        title, unit, series = PLOTS[self.kind]
        times, values = history.window([name for name, _ in series], window)
        plt = self.plt
        plt.clear_data()
        plt.clear_figure()
        plt.title(f"{title} (last {window:g} s)")
        plt.xlabel("s")
        plt.ylabel(unit)
        plt.xlim(-window, 0)
        self.points = 0
        for name, legend in series:
            pairs = [(t, y) for t, y in zip(times, values[name]) if not math.isnan(y)]
            if pairs:
                xs, ys = zip(*pairs)
                plt.plot(list(xs), list(ys), label=legend, marker="braille")
                self.points += len(pairs)
        self.refresh()
