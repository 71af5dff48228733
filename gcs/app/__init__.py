"""The terminal ground station (Textual): ``gcs`` or ``gcs app --connect URL``."""

from gcs.app.app import GroundStationApp, run_app
from gcs.app.session import Session

__all__ = ["GroundStationApp", "Session", "run_app"]
