"""`MapView`: a top-down character map of vehicles, home, waypoints and the track."""

from rich.text import Text
from textual.widget import Widget

from gcs.app.session import ned_offset
from gcs.mission_item import is_global_frame

__all__ = ["MapView", "heading_glyph"]

_ARROWS = "↑↗→↘↓↙←↖"


def heading_glyph(heading_deg):
    """An arrow for a heading (0 = north, clockwise)."""
    if heading_deg is None:
        return "●"
    return _ARROWS[int(((heading_deg % 360) + 22.5) // 45) % 8]


class MapView(Widget):
    """North up, east right; scaled to fit everything shown.

    Set `data` with ``(views, selected, waypoints, track)``: vehicle views, the selected
    system id, mission items and the selected vehicle's track (north, east) from home.
    """

    DEFAULT_CSS = """
    MapView { height: 1fr; min-height: 8; border: round $primary; }
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.data = ((), None, [], [])
        self.scale = 1.0

    def on_mount(self):
        self.border_title = "map (N up)"

    def show(self, views, selected, waypoints, track):
        """New content; redraws."""
        self.data = (views, selected, list(waypoints), list(track))
        self.refresh()

    def render(self):
        views, selected, waypoints, track = self.data
        width, height = max(self.size.width, 4), max(self.size.height, 2)
        ref = None
        for v in views:
            if v.system_id == selected and v.home is not None:
                ref = v.home
        if ref is None:
            ref = next((v.home for v in views if v.home is not None), None)
        if ref is None:
            return Text("no home position yet", style="dim")
        points = []  # (north, east, glyph, style, priority)
        for n, e in track:
            points.append((n, e, "·", "blue", 0))
        for index, item in enumerate(waypoints[1:], start=1):
            if is_global_frame(item.frame) and (item.x or item.y):
                n, e = ned_offset(item.x, item.y, ref[0], ref[1])
                label = str(index % 10)
                points.append((n, e, label, "bold magenta", 2))
        points.append((0.0, 0.0, "H", "bold green", 3))
        for v in views:
            if v.latitude_deg is None:
                continue
            n, e = ned_offset(v.latitude_deg, v.longitude_deg, ref[0], ref[1])
            style = "bold yellow" if v.system_id == selected else "white"
            if v.stale:
                style = "bold red"
            points.append((n, e, heading_glyph(v.heading_deg), style, 4))
        span_n = max(abs(p[0]) for p in points) or 1.0
        span_e = max(abs(p[1]) for p in points) or 1.0
        # a character is about twice as tall as wide: two columns per row of equal metres
        scale = max(span_e / max(1, (width - 2) / 2), span_n / max(1, height - 2),
                    20.0 / max(1, (width - 2) / 2))
        self.scale = scale * 1.1
        grid = [[(" ", "")] * width for _ in range(height)]
        prio = [[-1] * width for _ in range(height)]
        cx, cy = width // 2, height // 2
        for n, e, glyph, style, p in points:
            col = cx + int(round(e / self.scale))
            row = cy - int(round(n / self.scale / 2))
            if 0 <= row < height and 0 <= col < width and p >= prio[row][col]:
                grid[row][col] = (glyph, style)
                prio[row][col] = p
        text = Text()
        for r, row in enumerate(grid):
            for glyph, style in row:
                text.append(glyph, style=style or None)
            if r < height - 1:
                text.append("\n")
        self.border_subtitle = f"1 col = {self.scale:.1f} m"
        return text

    def text_rows(self):
        """The map as plain text lines (for tests and captures)."""
        return self.render().plain.split("\n")
