"""The flight code: estimator, controllers, modes and missions behind ``FlightController``.

It sees the plant only through :mod:`autopilot.hal` and never imports ``sim``.
"""

from autopilot.flight.controller import FlightController
from autopilot.flight.parameters import flight_param_groups

__all__ = ["FlightController", "flight_param_groups"]
