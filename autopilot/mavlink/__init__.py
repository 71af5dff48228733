"""The vehicle's MAVLink endpoint, behaving as an ArduPilot vehicle.

:class:`MavlinkEndpoint` composes the links (:mod:`.link`) with one server per
MAVLink service: :mod:`.heartbeat`, :mod:`.param_server`, :mod:`.mission_server`,
:mod:`.command_server`, :mod:`.telemetry_server` (messages built in
:mod:`.messages`), :mod:`.statustext` and :mod:`.ftp_server`.
"""

from autopilot.mavlink.endpoint import CAPABILITIES, MavlinkEndpoint
from autopilot.mavlink.errors import LinkConfigError, LinkOpenError
from autopilot.mavlink.link import DEFAULT_CONNECTION, Link, LinkStats, open_link
from autopilot.mavlink.wire import Severity

__all__ = [
    "MavlinkEndpoint",
    "CAPABILITIES",
    "DEFAULT_CONNECTION",
    "Link",
    "LinkStats",
    "open_link",
    "LinkConfigError",
    "LinkOpenError",
    "Severity",
]
