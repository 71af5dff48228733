"""ArduPilot flight-mode names and numbers per vehicle type (pymavlink's tables)."""

from pymavlink import mavutil

from gcs.errors import UnknownModeError

__all__ = ["mode_names", "mode_name", "mode_number"]


def mode_names(mav_type):
    """Number → name for a MAV_TYPE, or an empty dict if pymavlink has no table."""
    return dict(mavutil.mode_mapping_bynumber(mav_type) or {})


def mode_name(mav_type, custom_mode):
    """Mode name from HEARTBEAT.type and custom_mode, ``Mode(N)`` if unknown."""
    return mode_names(mav_type).get(custom_mode, f"Mode({custom_mode})")


def mode_number(mav_type, name):
    """Custom-mode number of a mode name (case-insensitive).

    Raises
    ------
    UnknownModeError
        Lists the valid names for this vehicle type.
    """
    by_name = {v: k for k, v in mode_names(mav_type).items()}
    number = by_name.get(name.strip().upper())
    if number is None:
        raise UnknownModeError(name, by_name)
    return number
