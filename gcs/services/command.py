"""Command client: COMMAND_LONG / COMMAND_INT until COMMAND_ACK, results as exceptions.

A command is resent (COMMAND_LONG with ``confirmation`` incremented) until an ACK
arrives or the retries run out. IN_PROGRESS stops the resending and waits, with a
longer timeout renewed by each progress report, for the final result. Any result but
ACCEPTED raises the matching `CommandError` subclass, which names the MAV_RESULT.
"""

import asyncio
import enum
import math
from dataclasses import dataclass

from gcs.errors import GcsError, OperationTimeout
from gcs.link.codec import mavlink
from gcs.services.channel import Operation, RetryTimer, run_operation

__all__ = [
    "CommandResult", "CommandAck", "CommandError", "CommandTemporarilyRejected",
    "CommandDenied", "CommandUnsupported", "CommandFailed", "CommandCancelled",
    "CommandTimeout", "CommandSend", "CommandClient", "command_name", "FORCE_ARM_MAGIC",
]

FORCE_ARM_MAGIC = 21196  # ArduPilot's param2 to arm/disarm bypassing checks


class CommandResult(enum.IntEnum):
    """MAV_RESULT."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5
    CANCELLED = 6
    COMMAND_LONG_ONLY = 7
    COMMAND_INT_ONLY = 8
    COMMAND_UNSUPPORTED_MAV_FRAME = 9


@dataclass(frozen=True)
class CommandAck:
    """A final COMMAND_ACK.

    Attributes
    ----------
    command : int
    result : CommandResult
    progress : int
    result_param2 : int
    """

    command: int
    result: CommandResult
    progress: int = 0
    result_param2: int = 0


def command_name(command):
    """MAV_CMD name of a command number, e.g. ``MAV_CMD_COMPONENT_ARM_DISARM``."""
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else f"MAV_CMD {command}"


class CommandError(GcsError):
    """A command did not succeed.

    Attributes
    ----------
    command : int
    result : CommandResult or None
        None for a timeout.
    """

    def __init__(self, command, result, detail=""):
        self.command = command
        self.result = result
        text = f"{command_name(command)}: "
        text += f"MAV_RESULT_{result.name}" if result is not None else "no COMMAND_ACK"
        super().__init__(text + (f" ({detail})" if detail else ""))


class CommandTemporarilyRejected(CommandError):
    """MAV_RESULT_TEMPORARILY_REJECTED: try again later."""


class CommandDenied(CommandError):
    """MAV_RESULT_DENIED."""


class CommandUnsupported(CommandError):
    """MAV_RESULT_UNSUPPORTED (or a LONG/INT-only or frame refusal)."""


class CommandFailed(CommandError):
    """MAV_RESULT_FAILED."""


class CommandCancelled(CommandError):
    """MAV_RESULT_CANCELLED."""


class CommandTimeout(CommandError, OperationTimeout):
    """No (final) COMMAND_ACK within the retries."""


_ERRORS = {
    CommandResult.TEMPORARILY_REJECTED: CommandTemporarilyRejected,
    CommandResult.DENIED: CommandDenied,
    CommandResult.UNSUPPORTED: CommandUnsupported,
    CommandResult.FAILED: CommandFailed,
    CommandResult.CANCELLED: CommandCancelled,
    CommandResult.COMMAND_LONG_ONLY: CommandUnsupported,
    CommandResult.COMMAND_INT_ONLY: CommandUnsupported,
    CommandResult.COMMAND_UNSUPPORTED_MAV_FRAME: CommandUnsupported,
}


class CommandSend(Operation):
    """Send one command and wait for its final ACK.

    Parameters
    ----------
    send : callable
    target : tuple of int
        (system, component).
    rtt : RttEstimator
    command : int
        MAV_CMD.
    params : sequence of float
        Up to seven parameters (missing ones are 0). For COMMAND_INT, params 5 and 6
        are latitude/longitude in degrees (or local metres) and are scaled here.
    frame : int or None
        None sends COMMAND_LONG; a MAV_FRAME sends COMMAND_INT.
    timeout : float
        Wait for an ACK per attempt, s.
    retries : int
        Resends after the first.
    progress_timeout : float
        Wait for the next report after IN_PROGRESS, s.
    on_progress : callable, optional
        ``on_progress(percent)`` per IN_PROGRESS ACK.
    """

    def __init__(self, send, target, rtt, command, params=(), frame=None, timeout=1.0,
                 retries=3, progress_timeout=5.0, on_progress=None):
        super().__init__()
        self._send, self._target = send, target
        self.command = command
        self.params = (list(params) + [0.0] * 7)[:7]
        self.frame = frame
        # fixed, not adaptive: the vehicle may need time to act before it answers
        self._timer = RetryTimer(rtt, timeout, retries, adaptive=False)
        self._progress_timeout = progress_timeout
        self._on_progress = on_progress
        self.confirmation = 0
        self.in_progress = False

    def start(self, now):
        self._transmit(now, first=True)

    def handle_message(self, msg, now):
        if msg.get_type() != "COMMAND_ACK" or msg.command != self.command:
            return
        try:
            result = CommandResult(msg.result)
        except ValueError:
            result = CommandResult.FAILED
        if result is CommandResult.IN_PROGRESS:
            if not self.in_progress:
                self._timer.answered(now)
            self.in_progress = True
            if self._on_progress is not None:
                self._on_progress(getattr(msg, "progress", 0))
            self.deadline = now + self._progress_timeout
            return
        if not self.in_progress:
            self._timer.answered(now)
        ack = CommandAck(self.command, result, getattr(msg, "progress", 0),
                         getattr(msg, "result_param2", 0))
        if result is CommandResult.ACCEPTED:
            self.finish(ack)
        else:
            self.fail(_ERRORS[result](self.command, result))

    def handle_timeout(self, now):
        if self.in_progress:
            self.fail(CommandTimeout(self.command, None, "no final result after IN_PROGRESS"))
        elif self._timer.exhausted:
            self.fail(CommandTimeout(self.command, None, f"{self._timer.attempts + 1} attempts"))
        else:
            self._transmit(now, first=False)

    def _transmit(self, now, first):
        p = self.params
        if self.frame is None:
            msg = mavlink.MAVLink_command_long_message(
                *self._target, self.command, self.confirmation, *p)
            self.confirmation = min(self.confirmation + 1, 255)
        else:
            scale = 1e7 if self.frame in _GLOBAL_INT_FRAMES else 1e4
            msg = mavlink.MAVLink_command_int_message(
                *self._target, self.frame, self.command, 0, 0, p[0], p[1], p[2], p[3],
                _scaled(p[4], scale), _scaled(p[5], scale), p[6])
        self._send(msg)
        self.deadline = self._timer.sent(now, first)


_GLOBAL_INT_FRAMES = {
    mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
}


class CommandClient:
    """The command service of one vehicle.

    Parameters
    ----------
    channel : Channel
    """

    def __init__(self, channel):
        self.channel = channel
        self._locks = {}

    async def send_long(self, command, *params, timeout=1.0, retries=3, progress_timeout=5.0,
                        on_progress=None):
        """Send COMMAND_LONG and wait for ACCEPTED.

        Returns
        -------
        CommandAck

        Raises
        ------
        CommandError
            The subclass for the vehicle's MAV_RESULT, or `CommandTimeout`.
        """
        return await self._run(command, params, None, timeout, retries, progress_timeout,
                               on_progress)

    async def send_int(self, command, *params, frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                       timeout=1.0, retries=3, progress_timeout=5.0, on_progress=None):
        """Send COMMAND_INT (params 5/6 in degrees) and wait for ACCEPTED."""
        return await self._run(command, params, frame, timeout, retries, progress_timeout,
                               on_progress)

    # --- helpers ---------------------------------------------------------------------
    async def arm(self, force=False):
        """MAV_CMD_COMPONENT_ARM_DISARM(1); `force` bypasses the pre-arm checks."""
        return await self.send_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1,
                                    FORCE_ARM_MAGIC if force else 0)

    async def disarm(self, force=False):
        """MAV_CMD_COMPONENT_ARM_DISARM(0); `force` disarms even in flight."""
        return await self.send_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                    FORCE_ARM_MAGIC if force else 0)

    async def set_mode_number(self, custom_mode):
        """MAV_CMD_DO_SET_MODE with the custom-mode flag and ArduPilot mode number."""
        return await self.send_long(mavlink.MAV_CMD_DO_SET_MODE,
                                    mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode)

    async def takeoff(self, altitude):
        """MAV_CMD_NAV_TAKEOFF to `altitude` m above home (param7)."""
        return await self.send_long(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0,
                                    altitude)

    async def land(self):
        """MAV_CMD_NAV_LAND here."""
        return await self.send_long(mavlink.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, 0, 0, 0)

    async def return_to_launch(self):
        """MAV_CMD_NAV_RETURN_TO_LAUNCH."""
        return await self.send_long(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)

    async def mission_start(self, first_item=0, last_item=0):
        """MAV_CMD_MISSION_START."""
        return await self.send_long(mavlink.MAV_CMD_MISSION_START, first_item, last_item)

    async def set_mission_current(self, seq):
        """MAV_CMD_DO_SET_MISSION_CURRENT."""
        return await self.send_long(mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, seq)

    async def set_message_interval(self, message_id, rate_hz):
        """MAV_CMD_SET_MESSAGE_INTERVAL; `rate_hz` 0 stops the message, < 0 restores default."""
        if rate_hz > 0:
            interval_us = 1e6 / rate_hz
        else:
            interval_us = -1 if rate_hz == 0 else 0
        return await self.send_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, message_id, interval_us)

    async def request_message(self, message_id, *params):
        """MAV_CMD_REQUEST_MESSAGE (the message itself arrives separately)."""
        return await self.send_long(mavlink.MAV_CMD_REQUEST_MESSAGE, message_id, *params)

    async def reposition(self, latitude_deg, longitude_deg, altitude, ground_speed=-1.0):
        """MAV_CMD_DO_REPOSITION (COMMAND_INT, altitude relative to home, m)."""
        return await self.send_int(
            mavlink.MAV_CMD_DO_REPOSITION, ground_speed,
            mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, math.nan, latitude_deg,
            longitude_deg, altitude)

    async def _run(self, command, params, frame, timeout, retries, progress_timeout, on_progress):
        # two concurrent sends of one command id could not tell their ACKs apart
        lock = self._locks.setdefault(command, asyncio.Lock())
        async with lock:
            op = CommandSend(self.channel.send, (self.channel.system_id, self.channel.component_id),
                             self.channel.rtt, command, params, frame, timeout, retries,
                             progress_timeout, on_progress)
            return await run_operation(op, self.channel)


def _scaled(value, scale):
    if value is None or not math.isfinite(value):
        return 0
    return int(round(value * scale))
