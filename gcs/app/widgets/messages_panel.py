"""`MessagesPanel`: STATUSTEXT and command results, coloured by severity."""

import time

from rich.text import Text
from textual.widgets import RichLog

__all__ = ["MessagesPanel", "SEVERITY_STYLES"]

# MAV_SEVERITY → style (0 emergency ... 7 debug)
SEVERITY_STYLES = {0: "bold white on red", 1: "bold red", 2: "bold red", 3: "red",
                   4: "yellow", 5: "cyan", 6: "default", 7: "dim"}
_NAMES = {0: "EMERG", 1: "ALERT", 2: "CRIT", 3: "ERROR", 4: "WARN", 5: "NOTICE", 6: "INFO",
          7: "DEBUG"}


class MessagesPanel(RichLog):
    """Appends the entries of the session's log it has not shown yet (see `show`)."""

    DEFAULT_CSS = """
    MessagesPanel { border: round $secondary; height: 1fr; min-height: 4; }
    """

    def __init__(self, **kwargs):
        super().__init__(wrap=True, markup=False, max_lines=500, **kwargs)
        self.shown = 0
        self.lines_text = []

    def on_mount(self):
        self.border_title = "messages"

    def show(self, entries):
        """Write the entries past those already shown (`entries` only grows)."""
        for entry in entries[self.shown:]:
            stamp = time.strftime("%H:%M:%S", time.localtime(entry.time))
            line = Text(f"{stamp} {entry.source:<6} {_NAMES.get(entry.severity, '?'):<6} ",
                        style="dim")
            line.append(entry.text, style=SEVERITY_STYLES.get(entry.severity, "default"))
            self.lines_text.append(entry.text)
            self.write(line)
        self.shown = len(entries)
