"""`FlightPanel`: the selected vehicle's flight state; marked stale when the link is silent."""

from rich.text import Text
from textual.reactive import reactive
from textual.widget import Widget

__all__ = ["FlightPanel", "format_value"]

# column widths of the panel's two label/value pairs: fixed, because the panel repaints
# at the telemetry tick and a rich Table measuring its cells costs ~10x a plain Text
_LABEL, _VALUE = 9, 24


def format_value(value, fmt="{:.1f}", unit=""):
    """`value` formatted, ``-`` when unknown."""
    if value is None:
        return "-"
    return fmt.format(value) + (f" {unit}" if unit else "")


class FlightPanel(Widget):
    """Mode, arming, position, attitude, speeds, battery, GPS and mission progress.

    Attributes
    ----------
    view : VehicleView or None
        Set by the screen; the CSS class ``-stale`` follows ``view.stale``.
    """

    DEFAULT_CSS = """
    FlightPanel { height: 14; border: round $primary; padding: 0 1; }
    FlightPanel.-stale { border: round $error; color: $text-muted; }
    """

    view = reactive(None, always_update=True)

    def watch_view(self, view):
        stale = view is not None and view.stale
        self.set_class(stale, "-stale")
        if view is None:
            self.border_title = "no vehicle"
        else:
            self.border_title = (f"sys {view.system_id} " +
                                 (f"STALE {view.age:.1f} s" if stale else "live"))

    def render(self):
        return self.content(self.view)

    @staticmethod
    def content(v):
        """The panel's renderable for a view (None: waiting)."""
        if v is None:
            return Text("waiting for a vehicle...", style="dim")
        armed = Text("ARMED", style="bold yellow") if v.armed else Text("disarmed", style="green")
        mission = "-"
        if v.mission_current is not None:
            total = v.mission_total if v.mission_total is not None else "?"
            mission = f"{v.mission_current}/{total}"
        battery = format_value(v.battery_voltage, "{:.2f}", "V")
        if v.battery_remaining is not None:
            battery += f" {100 * v.battery_remaining:.0f}%"
        if v.battery_current is not None:
            battery += f" {v.battery_current:.1f}A"
        local = "-"
        if v.north is not None:
            local = f"N {v.north:.1f} E {v.east:.1f} D {v.down:.1f}"
        rows = [
            ("mode", Text(v.mode or "-", style="bold"), "armed", armed),
            ("status", v.system_status, "gps", f"{v.gps_fix} ({v.gps_satellites or 0} sats)"),
            ("lat", format_value(v.latitude_deg, "{:.7f}"), "lon",
             format_value(v.longitude_deg, "{:.7f}")),
            ("alt rel", format_value(v.altitude_relative, "{:.1f}", "m"), "alt msl",
             format_value(v.altitude_msl, "{:.1f}", "m")),
            ("local", local, "", ""),
            ("roll", format_value(v.roll_deg, "{:.1f}", "°"), "pitch",
             format_value(v.pitch_deg, "{:.1f}", "°")),
            ("yaw", format_value(v.yaw_deg, "{:.1f}", "°"), "heading",
             format_value(v.heading_deg, "{:.0f}", "°")),
            ("airspd", format_value(v.airspeed, "{:.1f}", "m/s"), "gndspd",
             format_value(v.groundspeed, "{:.1f}", "m/s")),
            ("climb", format_value(v.climb_rate, "{:.1f}", "m/s"), "throttle",
             format_value(None if v.throttle is None else 100 * v.throttle, "{:.0f}", "%")),
            ("battery", battery, "", ""),
            ("mission", mission, "to wp", format_value(v.wp_distance, "{:.0f}", "m")),
            ("link", f"{v.loss_percent:.1f}% loss {v.rate:.0f}/s", "heard",
             "-" if v.age == float("inf") else f"{v.age:.1f} s ago"),
        ]
        text = Text(no_wrap=True, overflow="ellipsis")
        for k, (a, b, c, d) in enumerate(rows):
            if k:
                text.append("\n")
            text.append(a.ljust(_LABEL), style="dim")
            b = b if isinstance(b, Text) else Text(str(b))
            if c or d:
                b.pad_right(max(0, _VALUE - b.cell_len))
            text.append_text(b)
            if c or d:
                text.append(c.ljust(_LABEL), style="dim")
                text.append_text(d if isinstance(d, Text) else Text(str(d)))
        return text
