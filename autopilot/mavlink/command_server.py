"""Command protocol server: COMMAND_LONG / COMMAND_INT, SET_MODE, guided targets.

Every COMMAND_LONG and COMMAND_INT gets exactly one COMMAND_ACK, unknown commands
included (MAV_RESULT_UNSUPPORTED). A retry (same source and command with
``confirmation`` > 0 within ``retry_window`` seconds of an execution) is answered
with the cached result instead of running the side effect twice (MAVSDK retries
three times when an ACK is lost); pure queries are simply answered again.

PREFLIGHT_REBOOT_SHUTDOWN (246) with param1 = 1 is accepted when disarmed and
resets the MAVLink side only (telemetry rates, transfers, parameter stream) and
calls an optional hook: the emulator keeps its flight state. SET_POSITION_TARGET_*
carry no acknowledgement in MAVLink; a refusal is reported by STATUSTEXT at most
every ``target_text_interval`` seconds.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Callable, Protocol

from autopilot.interface import CommandOutcome, FlightInterface, Outcome, VehicleStatus
from autopilot.mavlink.wire import (GLOBAL_FRAMES, RELATIVE_ALT_FRAMES, Clock, Message, Sender,
                                    Severity, e7_to_deg, finite_or_none, global_to_local_ned,
                                    mavlink)

__all__ = ["FORCE_MAGIC", "Command", "Result", "TelemetryControl", "CommandServer"]

_log = logging.getLogger(__name__)

FORCE_MAGIC = 21196  # ARM_DISARM param2: arm/disarm bypassing checks (ArduPilot)
_C = mavlink
_QUERIES = frozenset({  # answering twice is harmless and what a lost reply needs
    _C.MAV_CMD_REQUEST_MESSAGE, _C.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
    _C.MAV_CMD_GET_MESSAGE_INTERVAL, _C.MAV_CMD_SET_MESSAGE_INTERVAL,
})
_AUTOPILOT_VERSION = 148
_INT32_MAX = 2 ** 31 - 1

StatusText = Callable[[int, str], None]
StatusProvider = Callable[[], VehicleStatus]


class TelemetryControl(Protocol):
    """What the command server needs from the telemetry server."""

    def set_interval(self, msg_id: int, interval_us: float) -> CommandOutcome: ...

    def interval_us(self, msg_id: int) -> int: ...

    def produce(self, msg_id: int) -> Message | None: ...


@dataclass(frozen=True)
class Command:
    """A COMMAND_LONG or COMMAND_INT in one shape (degrees; NaN position = not given)."""

    command: int
    params: tuple[float, float, float, float]
    lat_deg: float
    lon_deg: float
    alt: float
    frame: int | None          # COMMAND_INT only
    source: tuple[int, int]
    confirmation: int = 0


@dataclass(frozen=True)
class Result:
    """A COMMAND_ACK result; ``announce`` sends the reason as STATUSTEXT too."""

    outcome: Outcome
    reason: str = ""
    announce: bool = True


class _InvalidParam(ValueError):
    """A command parameter is unusable; answered with MAV_RESULT_DENIED."""


class CommandServer:
    """Maps MAVLink commands onto :class:`~autopilot.interface.FlightInterface`.

    Parameters
    ----------
    flight : FlightInterface
    telemetry : TelemetryControl
        For SET/GET_MESSAGE_INTERVAL and REQUEST_MESSAGE.
    send, clock
        Injected sender and clock.
    statustext : callable(severity, text)
    status : callable() -> VehicleStatus
        Current snapshot (home, position, armed).
    on_reboot : callable() or None
        Called when a reboot is accepted.
    retry_window : float, s
    """

    def __init__(self, flight: FlightInterface, telemetry: TelemetryControl, send: Sender,
                 clock: Clock, statustext: StatusText, status: StatusProvider,
                 on_reboot: Callable[[], None] | None = None, retry_window: float = 3.0,
                 target_text_interval: float = 2.0):
        self.flight = flight
        self.telemetry = telemetry
        self._send = send
        self._clock = clock
        self._statustext = statustext
        self._status = status
        self.on_reboot = on_reboot
        self.retry_window = retry_window
        self.target_text_interval = target_text_interval
        self._done: dict[tuple[int, int, int], tuple[float, Result]] = {}
        self._last_target_text = float("-inf")
        self._handlers: dict[int, Callable[[Command], Result]] = {
            _C.MAV_CMD_COMPONENT_ARM_DISARM: self._arm_disarm,
            _C.MAV_CMD_DO_SET_MODE: self._do_set_mode,
            _C.MAV_CMD_NAV_TAKEOFF: self._takeoff,
            _C.MAV_CMD_NAV_LAND: lambda c: self._outcome(self.flight.land()),
            _C.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda c: self._outcome(self.flight.return_to_launch()),
            _C.MAV_CMD_MISSION_START: self._mission_start,
            _C.MAV_CMD_DO_SET_MISSION_CURRENT: self._set_mission_current,
            _C.MAV_CMD_DO_CHANGE_SPEED: self._change_speed,
            _C.MAV_CMD_DO_SET_HOME: self._set_home,
            _C.MAV_CMD_SET_MESSAGE_INTERVAL: self._set_message_interval,
            _C.MAV_CMD_GET_MESSAGE_INTERVAL: self._get_message_interval,
            _C.MAV_CMD_REQUEST_MESSAGE: self._request_message,
            _C.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: lambda c: self._produce(_AUTOPILOT_VERSION),
            _C.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: self._reboot,
            _C.MAV_CMD_DO_REPOSITION: self._reposition,
            _C.MAV_CMD_DO_AUX_FUNCTION: self._aux_function,
        }

    @property
    def supported(self) -> frozenset[int]:
        """MAV_CMD numbers this server executes."""
        return frozenset(self._handlers)

    # -- messages -------------------------------------------------------------
    def handle_command_long(self, msg: Message) -> None:
        self.execute(Command(
            msg.command, (msg.param1, msg.param2, msg.param3, msg.param4),
            msg.param5, msg.param6, msg.param7, None,
            (msg.get_srcSystem(), msg.get_srcComponent()), msg.confirmation))

    def handle_command_int(self, msg: Message) -> None:
        if msg.frame in GLOBAL_FRAMES:
            # INT32_MAX marks "not given" for x/y in COMMAND_INT
            lat = math.nan if msg.x == _INT32_MAX else e7_to_deg(msg.x)
            lon = math.nan if msg.y == _INT32_MAX else e7_to_deg(msg.y)
        else:
            lat, lon = float(msg.x), float(msg.y)
        self.execute(Command(
            msg.command, (msg.param1, msg.param2, msg.param3, msg.param4), lat, lon, msg.z,
            msg.frame, (msg.get_srcSystem(), msg.get_srcComponent())))

    def handle_set_mode(self, msg: Message) -> None:
        """Legacy SET_MODE; acknowledged with COMMAND_ACK(command=11) as ArduPilot does."""
        source = (msg.get_srcSystem(), msg.get_srcComponent())
        if msg.base_mode & _C.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            result = self._guarded(lambda: self._outcome(self.flight.set_mode(int(msg.custom_mode))))
        else:
            result = Result(Outcome.UNSUPPORTED, "SET_MODE needs the custom mode flag", announce=False)
        self._ack(mavlink.MAVLINK_MSG_ID_SET_MODE, result, source)

    def handle_set_position_target_local_ned(self, msg: Message) -> None:
        status = self._status()
        mask = msg.type_mask
        pos = [None if mask & bit else v for bit, v in ((1, msg.x), (2, msg.y), (4, msg.z))]
        vel = [None if mask & bit else v for bit, v in ((8, msg.vx), (16, msg.vy), (32, msg.vz))]
        yaw = None if mask & _C.POSITION_TARGET_TYPEMASK_YAW_IGNORE else finite_or_none(msg.yaw)
        frame = msg.coordinate_frame
        if frame not in (_C.MAV_FRAME_LOCAL_NED, _C.MAV_FRAME_LOCAL_OFFSET_NED,
                         _C.MAV_FRAME_BODY_NED, _C.MAV_FRAME_BODY_OFFSET_NED):
            self._target_refused(f"position target frame {frame} not supported")
            return
        if frame in (_C.MAV_FRAME_BODY_NED, _C.MAV_FRAME_BODY_OFFSET_NED):
            pos[0], pos[1] = _rotate_yaw(pos[0], pos[1], status.yaw)
            vel[0], vel[1] = _rotate_yaw(vel[0], vel[1], status.yaw)
            if yaw is not None:
                yaw += status.yaw  # body frames give yaw relative to the current heading
        if frame != _C.MAV_FRAME_LOCAL_NED:  # offsets from the current position (ArduPilot)
            pos = [None if p is None else p + c for p, c in zip(pos, status.position_ned)]
        self._target(pos, vel, yaw)

    def handle_set_position_target_global_int(self, msg: Message) -> None:
        status = self._status()
        if not status.home_set:
            self._target_refused("global position target refused: home not set")
            return
        mask = msg.type_mask
        frame = msg.coordinate_frame
        north = east = down = None
        if not mask & 0x7:
            if frame not in (_C.MAV_FRAME_GLOBAL, _C.MAV_FRAME_GLOBAL_INT,
                             _C.MAV_FRAME_GLOBAL_RELATIVE_ALT, _C.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
                self._target_refused(f"position target frame {frame} not supported")
                return
            north, east = global_to_local_ned(e7_to_deg(msg.lat_int), e7_to_deg(msg.lon_int),
                                              status.home_lat_deg, status.home_lon_deg)
            height = msg.alt if frame in RELATIVE_ALT_FRAMES else msg.alt - status.home_alt_amsl
            down = -height
        pos = [None if mask & 1 else north, None if mask & 2 else east, None if mask & 4 else down]
        vel = [None if mask & bit else v for bit, v in ((8, msg.vx), (16, msg.vy), (32, msg.vz))]
        yaw = None if mask & _C.POSITION_TARGET_TYPEMASK_YAW_IGNORE else finite_or_none(msg.yaw)
        self._target(pos, vel, yaw)

    # -- execution ------------------------------------------------------------
    def execute(self, cmd: Command) -> Result:
        """Run (or, for a retry, recall) one command and send its COMMAND_ACK."""
        now = self._clock()
        key = (cmd.source[0], cmd.source[1], cmd.command)
        cached = self._done.get(key)
        if (cmd.confirmation > 0 and cached is not None and now - cached[0] <= self.retry_window
                and cmd.command not in _QUERIES):
            result = cached[1]
            self._ack(cmd.command, result, cmd.source)
            return result
        handler = self._handlers.get(cmd.command)
        if handler is None:
            result = Result(Outcome.UNSUPPORTED, f"command {cmd.command} not supported", announce=False)
        else:
            result = self._guarded(lambda: handler(cmd))
        self._done[key] = (now, result)
        if len(self._done) > 256:  # forget old entries; only recent retries matter
            self._done = {k: v for k, v in self._done.items() if now - v[0] <= self.retry_window}
        self._ack(cmd.command, result, cmd.source)
        if result.announce and result.outcome != Outcome.ACCEPTED and result.reason:
            self._statustext(Severity.WARNING, result.reason)
        return result

    def reset(self) -> None:
        self._done.clear()

    def _guarded(self, run: Callable[[], Result]) -> Result:
        try:
            return run()
        except _InvalidParam as exc:
            return Result(Outcome.DENIED, str(exc))
        except Exception as exc:  # noqa: BLE001 - the ground station still gets its ACK
            _log.error("command failed in flight code: %r", exc)
            return Result(Outcome.FAILED, f"command failed: {type(exc).__name__}: {exc}")

    def _ack(self, command: int, result: Result, source: tuple[int, int]) -> None:
        self._send(mavlink.MAVLink_command_ack_message(
            command, int(result.outcome), 0, 0, source[0], source[1]))

    @staticmethod
    def _outcome(outcome: CommandOutcome) -> Result:
        if not isinstance(outcome, CommandOutcome):
            raise TypeError(f"flight code returned {outcome!r}, expected a CommandOutcome")
        return Result(outcome.outcome, outcome.reason)

    # -- command handlers -------------------------------------------------------
    def _arm_disarm(self, cmd: Command) -> Result:
        arm = _int_param(cmd.params[0], "ARM_DISARM param1")
        force = _finite(cmd.params[1]) and int(cmd.params[1]) == FORCE_MAGIC
        if arm == 1:
            return self._outcome(self.flight.arm(force=force))
        if arm == 0:
            return self._outcome(self.flight.disarm(force=force))
        raise _InvalidParam(f"ARM_DISARM param1 must be 0 or 1, got {cmd.params[0]:g}")

    def _do_set_mode(self, cmd: Command) -> Result:
        base_mode = _int_param(cmd.params[0], "DO_SET_MODE base mode")
        if not base_mode & _C.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return Result(Outcome.UNSUPPORTED, "DO_SET_MODE: set the custom mode flag (bit 0)")
        return self._outcome(self.flight.set_mode(_int_param(cmd.params[1], "DO_SET_MODE custom mode")))

    def _takeoff(self, cmd: Command) -> Result:
        if not _finite(cmd.alt) or cmd.alt < 0:
            raise _InvalidParam(f"takeoff altitude must be a number ≥ 0, got {cmd.alt}")
        altitude = cmd.alt
        if cmd.frame is not None and cmd.frame in GLOBAL_FRAMES and cmd.frame not in RELATIVE_ALT_FRAMES:
            altitude = cmd.alt - self._status().home_alt_amsl  # AMSL given: the flight code wants height
        return self._outcome(self.flight.takeoff(altitude))

    def _mission_start(self, cmd: Command) -> Result:
        first = _int_param(cmd.params[0], "MISSION_START first item") if _finite(cmd.params[0]) else 0
        last = int(cmd.params[1]) if _finite(cmd.params[1]) and cmd.params[1] > 0 else -1
        return self._outcome(self.flight.mission_start(first, last))

    def _set_mission_current(self, cmd: Command) -> Result:
        return self._outcome(self.flight.set_mission_current(_int_param(cmd.params[0], "mission item")))

    def _change_speed(self, cmd: Command) -> Result:
        kind, speed = cmd.params[0], cmd.params[1]
        if _finite(kind) and int(kind) in (2, 3):
            return Result(Outcome.UNSUPPORTED, "DO_CHANGE_SPEED: climb/descent speed not supported")
        if not _finite(speed):
            raise _InvalidParam("DO_CHANGE_SPEED: speed must be a number")
        if speed == -1:
            return Result(Outcome.ACCEPTED)  # −1 means "no change"
        if speed < 0:
            raise _InvalidParam(f"DO_CHANGE_SPEED: speed {speed:g} m/s is negative")
        return self._outcome(self.flight.change_speed(speed))

    def _set_home(self, cmd: Command) -> Result:
        if _finite(cmd.params[0]) and int(cmd.params[0]) == 1:
            return self._outcome(self.flight.set_home(None, None, None))
        lat, lon = _lat_lon(cmd)
        if lat is None or lon is None:
            raise _InvalidParam("DO_SET_HOME: latitude and longitude required (or param1 = 1)")
        alt = finite_or_none(cmd.alt)
        if alt is not None and cmd.frame in RELATIVE_ALT_FRAMES:
            alt += self._status().home_alt_amsl
        return self._outcome(self.flight.set_home(lat, lon, alt))

    def _set_message_interval(self, cmd: Command) -> Result:
        msg_id = _int_param(cmd.params[0], "message id")
        if not _finite(cmd.params[1]):
            raise _InvalidParam("SET_MESSAGE_INTERVAL: interval must be a number")
        return self._outcome(self.telemetry.set_interval(msg_id, cmd.params[1]))

    def _get_message_interval(self, cmd: Command) -> Result:
        msg_id = _int_param(cmd.params[0], "message id")
        self._send(mavlink.MAVLink_message_interval_message(msg_id, self.telemetry.interval_us(msg_id)))
        return Result(Outcome.ACCEPTED)

    def _request_message(self, cmd: Command) -> Result:
        return self._produce(_int_param(cmd.params[0], "message id"))

    def _produce(self, msg_id: int) -> Result:
        msg = self.telemetry.produce(msg_id)
        if msg is None:
            # e.g. HOME_POSITION before home is set: MAVSDK asks every 2 s, so no STATUSTEXT
            return Result(Outcome.FAILED, f"message {msg_id} not available", announce=False)
        self._send(msg)  # the message first, then its ACK
        return Result(Outcome.ACCEPTED)

    def _reboot(self, cmd: Command) -> Result:
        what = int(cmd.params[0]) if _finite(cmd.params[0]) else 0
        if what == 0:
            return Result(Outcome.ACCEPTED)  # "do nothing" for the autopilot
        if what != 1:
            return Result(Outcome.UNSUPPORTED, "only autopilot reboot (param1 = 1) is supported")
        if self._status().armed:
            return Result(Outcome.DENIED, "reboot refused: vehicle is armed")
        self._statustext(Severity.NOTICE, "reboot: MAVLink state reset (emulator keeps flying state)")
        if self.on_reboot is not None:
            self.on_reboot()
        return Result(Outcome.ACCEPTED)

    def _reposition(self, cmd: Command) -> Result:
        status = self._status()
        lat, lon = _lat_lon(cmd)
        lat = status.lat_deg if lat is None else lat
        lon = status.lon_deg if lon is None else lon
        alt = finite_or_none(cmd.alt)
        frame = cmd.frame if cmd.frame is not None else _C.MAV_FRAME_GLOBAL_RELATIVE_ALT
        if alt is not None:
            if frame in RELATIVE_ALT_FRAMES:
                alt += status.home_alt_amsl
            elif frame not in (_C.MAV_FRAME_GLOBAL, _C.MAV_FRAME_GLOBAL_INT):
                return Result(Outcome.UNSUPPORTED, f"DO_REPOSITION: frame {frame} not supported")
        speed = finite_or_none(cmd.params[0])
        if speed is not None and speed < 0:
            speed = None  # −1: keep the default speed
        return self._outcome(self.flight.reposition(lat, lon, alt, speed))

    def _aux_function(self, cmd: Command) -> Result:
        hook = getattr(self.flight, "aux_function", None)
        if hook is None:
            return Result(Outcome.UNSUPPORTED, "aux functions not supported by this vehicle")
        function = _int_param(cmd.params[0], "aux function")
        position = _int_param(cmd.params[1], "aux switch position")
        if position not in (0, 1, 2):
            raise _InvalidParam(f"aux switch position must be 0, 1 or 2, got {position}")
        return self._outcome(hook(function, position))

    # -- guided targets ---------------------------------------------------------
    def _target(self, pos: list, vel: list, yaw: float | None) -> None:
        pos = [finite_or_none(p) if p is not None else None for p in pos]
        vel = [finite_or_none(v) if v is not None else None for v in vel]
        try:
            outcome = self.flight.set_position_target(*pos, *vel, yaw)
        except Exception as exc:  # noqa: BLE001
            _log.error("set_position_target failed in flight code: %r", exc)
            self._target_refused(f"position target failed: {exc}")
            return
        if not outcome.ok:
            self._target_refused(f"position target refused: {outcome.reason or outcome.outcome.name}")

    def _target_refused(self, text: str) -> None:
        now = self._clock()
        if now - self._last_target_text >= self.target_text_interval:  # targets come at 10+ Hz
            self._last_target_text = now
            self._statustext(Severity.WARNING, text)


def _finite(value: float) -> bool:
    return value is not None and math.isfinite(value)


def _int_param(value: float, what: str) -> int:
    if not _finite(value):
        raise _InvalidParam(f"{what} must be a number, got {value}")
    return int(value)


def _lat_lon(cmd: Command) -> tuple[float | None, float | None]:
    lat, lon = finite_or_none(cmd.lat_deg), finite_or_none(cmd.lon_deg)
    if lat is not None and not -90.0 <= lat <= 90.0:
        raise _InvalidParam(f"latitude {lat:g} outside −90..90")
    if lon is not None and not -180.0 <= lon <= 180.0:
        raise _InvalidParam(f"longitude {lon:g} outside −180..180")
    return lat, lon


def _rotate_yaw(x: float | None, y: float | None, yaw: float) -> tuple[float | None, float | None]:
    if x is None and y is None:
        return None, None
    fx, fy = x or 0.0, y or 0.0
    c, s = math.cos(yaw), math.sin(yaw)
    return fx * c - fy * s, fx * s + fy * c
