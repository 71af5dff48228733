"""Textual messages that carry ground-station data from the link worker to the screens."""

from textual.message import Message

__all__ = ["FleetUpdated", "LinkOpened"]


class FleetUpdated(Message):
    """A new snapshot of every vehicle heard.

    Parameters
    ----------
    views : tuple of VehicleView
        By system id.
    """

    def __init__(self, views):
        super().__init__()
        self.views = views


class LinkOpened(Message):
    """The session's links opened (or failed to).

    Parameters
    ----------
    report : Report
    """

    def __init__(self, report):
        super().__init__()
        self.report = report
