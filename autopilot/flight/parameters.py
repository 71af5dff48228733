"""Every parameter group of the flight code, collected per vehicle type.

Groups are declared next to their owners; this module only lists them, so
the runner can build one :class:`~autopilot.params.ParamStore` per vehicle.
"""

from __future__ import annotations

from autopilot.params import ParamSpec

__all__ = ["flight_param_groups"]


def _flatten(*parts) -> list[tuple[ParamSpec, ...]]:
    groups: list[tuple[ParamSpec, ...]] = []
    for part in parts:
        if part and isinstance(part[0], ParamSpec):
            groups.append(tuple(part))
        else:
            groups.extend(tuple(g) for g in part)
    return groups


def flight_param_groups(vehicle_type: str) -> list[tuple[ParamSpec, ...]]:
    """The parameter groups of ``"heli"`` or ``"plane"`` flight code."""
    from autopilot.flight.arming import ARMING_PARAMS
    from autopilot.flight.avoidance import AVOID_PARAMS
    from autopilot.flight.battery import BATTERY_PARAMS
    from autopilot.flight.estimator import ESTIMATOR_PARAMS

    from autopilot.flight.excitation import sid_params

    from autopilot.flight.failsafe import failsafe_params

    common = (ESTIMATOR_PARAMS, BATTERY_PARAMS, ARMING_PARAMS, sid_params(vehicle_type),
              failsafe_params(vehicle_type), AVOID_PARAMS)
    if vehicle_type == "heli":
        from autopilot.flight.control.heli_attitude import HELI_ATTITUDE_PARAMS
        from autopilot.flight.control.heli_pilot import HELI_SSC_PARAMS
        from autopilot.flight.control.heli_position import HELI_POSITION_PARAMS
        from autopilot.flight.control.wpnav import WPNAV_PARAMS
        from autopilot.flight.follow import FOLLOW_PARAMS
        from autopilot.flight.modes.heli.behaviours import HELI_BEHAVIOUR_PARAMS

        return _flatten(*common, HELI_ATTITUDE_PARAMS, HELI_POSITION_PARAMS, WPNAV_PARAMS,
                        HELI_BEHAVIOUR_PARAMS, HELI_SSC_PARAMS, FOLLOW_PARAMS)
    if vehicle_type == "plane":
        from autopilot.flight.control.plane_pilot import PLANE_PARAMS
        from autopilot.flight.terrain_data import TERRAIN_PARAMS

        return _flatten(*common, PLANE_PARAMS, TERRAIN_PARAMS)
    raise ValueError(f"unknown vehicle type {vehicle_type!r}; choose heli or plane")
