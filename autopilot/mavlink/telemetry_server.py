"""Telemetry: per-message intervals, ArduPilot stream groups, and the due messages.

Rates come from three sources, later ones overriding earlier ones per message:
the defaults below (so MAVSDK and QGC work without asking), REQUEST_DATA_STREAM
(ArduPilot stream groups, rate in Hz, as MAVProxy sends), and
SET_MESSAGE_INTERVAL (µs; −1 disables, 0 restores the default). Messages are
built from the endpoint's :class:`~autopilot.interface.VehicleStatus` snapshot
only when due. All times come from the injected clock.
"""

from __future__ import annotations

from typing import Callable, Mapping

from autopilot.interface import CommandOutcome, Outcome, VehicleStatus
from autopilot.mavlink import messages as m
from autopilot.mavlink.heartbeat import build_heartbeat
from autopilot.mavlink.wire import Clock, Message, Sender, mavlink

__all__ = ["DEFAULT_RATES", "STREAM_GROUPS", "MAX_RATE", "TelemetryServer"]

_M = mavlink
SYS_STATUS = _M.MAVLINK_MSG_ID_SYS_STATUS
SYSTEM_TIME = _M.MAVLINK_MSG_ID_SYSTEM_TIME
GPS_RAW_INT = _M.MAVLINK_MSG_ID_GPS_RAW_INT
ATTITUDE = _M.MAVLINK_MSG_ID_ATTITUDE
LOCAL_POSITION_NED = _M.MAVLINK_MSG_ID_LOCAL_POSITION_NED
GLOBAL_POSITION_INT = _M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
SERVO_OUTPUT_RAW = _M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW
MISSION_CURRENT = _M.MAVLINK_MSG_ID_MISSION_CURRENT
NAV_CONTROLLER_OUTPUT = _M.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT
RC_CHANNELS = _M.MAVLINK_MSG_ID_RC_CHANNELS
VFR_HUD = _M.MAVLINK_MSG_ID_VFR_HUD
BATTERY_STATUS = _M.MAVLINK_MSG_ID_BATTERY_STATUS
AUTOPILOT_VERSION = _M.MAVLINK_MSG_ID_AUTOPILOT_VERSION
HOME_POSITION = _M.MAVLINK_MSG_ID_HOME_POSITION
EXTENDED_SYS_STATE = _M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE
HEARTBEAT = _M.MAVLINK_MSG_ID_HEARTBEAT
EKF_STATUS_REPORT = _M.MAVLINK_MSG_ID_EKF_STATUS_REPORT

MAX_RATE = 50.0  # Hz: faster requests are clamped (ArduPilot caps stream rates too)

# Hz when nobody asked.
DEFAULT_RATES: Mapping[int, float] = {
    SYS_STATUS: 2.0, ATTITUDE: 10.0, GLOBAL_POSITION_INT: 5.0, GPS_RAW_INT: 2.0, VFR_HUD: 4.0,
    HOME_POSITION: 0.5, EXTENDED_SYS_STATE: 1.0, BATTERY_STATUS: 1.0, SYSTEM_TIME: 1.0,
    MISSION_CURRENT: 2.0,
}

# ArduPilot's stream groups (REQUEST_DATA_STREAM req_stream_id → message ids).
STREAM_GROUPS: Mapping[int, tuple[int, ...]] = {
    _M.MAV_DATA_STREAM_RAW_SENSORS: (),
    _M.MAV_DATA_STREAM_EXTENDED_STATUS: (SYS_STATUS, MISSION_CURRENT, GPS_RAW_INT, NAV_CONTROLLER_OUTPUT),
    _M.MAV_DATA_STREAM_RC_CHANNELS: (RC_CHANNELS, SERVO_OUTPUT_RAW),
    _M.MAV_DATA_STREAM_RAW_CONTROLLER: (),
    _M.MAV_DATA_STREAM_POSITION: (GLOBAL_POSITION_INT, LOCAL_POSITION_NED),
    _M.MAV_DATA_STREAM_EXTRA1: (ATTITUDE,),
    _M.MAV_DATA_STREAM_EXTRA2: (VFR_HUD,),
    _M.MAV_DATA_STREAM_EXTRA3: (SYSTEM_TIME, BATTERY_STATUS, EKF_STATUS_REPORT),
}

StatusProvider = Callable[[], VehicleStatus]


class TelemetryServer:
    """Decides which telemetry is due and sends it.

    Parameters
    ----------
    send, clock
        Injected sender and clock (seconds).
    status : callable() -> VehicleStatus
        The current snapshot; called only when something is due.
    sysid : int
    capabilities : int
        MAV_PROTOCOL_CAPABILITY bits for AUTOPILOT_VERSION.
    unix_clock : callable() -> float
        Unix time for SYSTEM_TIME (injected so tests are deterministic).
    errors_comm : callable() -> int
        Receive error count reported in SYS_STATUS.
    default_rates : mapping msg id → Hz, optional
        Overrides of :data:`DEFAULT_RATES` (a swarm streams positions at 10 Hz).
    """

    def __init__(self, send: Sender, clock: Clock, status: StatusProvider, sysid: int,
                 capabilities: int, unix_clock: Callable[[], float],
                 errors_comm: Callable[[], int] = lambda: 0,
                 default_rates: Mapping[int, float] | None = None):
        self._defaults = dict(DEFAULT_RATES) if default_rates is None else {**DEFAULT_RATES, **default_rates}
        self._send = send
        self._clock = clock
        self._status = status
        self.sysid = sysid
        self.capabilities = capabilities
        self._unix_clock = unix_clock
        self._errors_comm = errors_comm
        self._builders: dict[int, Callable[[VehicleStatus], Message | None]] = {
            SYS_STATUS: lambda s: m.build_sys_status(s, self._errors_comm()),
            SYSTEM_TIME: lambda s: m.build_system_time(s, self._unix_clock()),
            GPS_RAW_INT: m.build_gps_raw_int,
            ATTITUDE: m.build_attitude,
            LOCAL_POSITION_NED: m.build_local_position_ned,
            GLOBAL_POSITION_INT: m.build_global_position_int,
            SERVO_OUTPUT_RAW: m.build_servo_output_raw,
            MISSION_CURRENT: m.build_mission_current,
            NAV_CONTROLLER_OUTPUT: m.build_nav_controller_output,
            RC_CHANNELS: m.build_rc_channels,
            VFR_HUD: m.build_vfr_hud,
            BATTERY_STATUS: m.build_battery_status,
            HOME_POSITION: m.build_home_position,
            EXTENDED_SYS_STATE: m.build_extended_sys_state,
            EKF_STATUS_REPORT: m.build_ekf_status_report,
        }
        self._requested: dict[int, float | None] = {}  # msg id → interval s (None = disabled)
        self._next_due: dict[int, float] = {}

    # -- rates ------------------------------------------------------------------
    @property
    def streamable(self) -> frozenset[int]:
        """Message ids that can be streamed at an interval."""
        return frozenset(self._builders)

    def interval(self, msg_id: int) -> float | None:
        """Current interval in seconds, or None when the message is not streamed."""
        if msg_id in self._requested:
            return self._requested[msg_id]
        rate = self._defaults.get(msg_id)
        return 1.0 / rate if rate else None

    def interval_us(self, msg_id: int) -> int:
        """For MESSAGE_INTERVAL: µs, −1 when disabled, 0 when the message is unavailable."""
        if msg_id == HEARTBEAT:
            return 1_000_000
        if msg_id not in self._builders:
            return 0
        interval = self.interval(msg_id)
        return -1 if interval is None else int(round(interval * 1e6))

    def set_interval(self, msg_id: int, interval_us: float) -> CommandOutcome:
        """SET_MESSAGE_INTERVAL semantics: −1 disable, 0 default, > 0 interval in µs."""
        if msg_id == HEARTBEAT:
            if interval_us in (0, 1_000_000):
                return CommandOutcome(Outcome.ACCEPTED)
            return CommandOutcome(Outcome.DENIED, "HEARTBEAT is fixed at 1 Hz")
        if msg_id not in self._builders:
            return CommandOutcome(Outcome.UNSUPPORTED, f"message {msg_id} cannot be streamed")
        if interval_us == 0:
            self._requested.pop(msg_id, None)
        elif interval_us < 0:
            if interval_us != -1:
                return CommandOutcome(Outcome.DENIED, f"interval {interval_us:g} µs is not valid")
            self._requested[msg_id] = None
        else:
            self._set(msg_id, 1e6 / interval_us)
        self._next_due.pop(msg_id, None)  # start on the new schedule right away
        return CommandOutcome(Outcome.ACCEPTED)

    def handle_request_data_stream(self, msg: Message) -> None:
        """REQUEST_DATA_STREAM: a whole group at ``req_message_rate`` Hz (0 or stop = off)."""
        if msg.req_stream_id == _M.MAV_DATA_STREAM_ALL:
            groups = list(STREAM_GROUPS.values())
        elif msg.req_stream_id in STREAM_GROUPS:
            groups = [STREAM_GROUPS[msg.req_stream_id]]
        else:
            return  # unknown group: nothing to stream, and the message has no reply
        rate = float(msg.req_message_rate) if msg.start_stop else 0.0
        for group in groups:
            for msg_id in group:
                self._set(msg_id, rate)
                self._next_due.pop(msg_id, None)

    def _set(self, msg_id: int, rate_hz: float) -> None:
        self._requested[msg_id] = 1.0 / min(rate_hz, MAX_RATE) if rate_hz > 0 else None

    def reset(self) -> None:
        """Back to the default rates (after a reboot request)."""
        self._requested.clear()
        self._next_due.clear()

    # -- output -------------------------------------------------------------------
    def produce(self, msg_id: int) -> Message | None:
        """Build one message now (REQUEST_MESSAGE); None when it cannot be produced."""
        if msg_id == AUTOPILOT_VERSION:
            return m.build_autopilot_version(self.capabilities, self.sysid)
        if msg_id == HEARTBEAT:
            return build_heartbeat(self._status())
        builder = self._builders.get(msg_id)
        return None if builder is None else builder(self._status())

    def update(self) -> None:
        """Send every message whose interval has elapsed."""
        now = self._clock()
        for msg_id, builder in self._builders.items():
            interval = self.interval(msg_id)
            if interval is None:
                continue
            due = self._next_due.get(msg_id)
            if due is not None and now < due:
                continue
            msg = builder(self._status())
            if msg is not None:
                self._send(msg)
            # no drift, and no catch-up burst after a stall
            self._next_due[msg_id] = due + interval if due is not None and now - due < interval \
                else now + interval
