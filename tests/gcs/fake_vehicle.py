"""A scripted MAVLink vehicle for the gcs tests: pymavlink over real loopback UDP.

Implements the vehicle halves of the param, mission and command protocols plainly
(ArduPilot conventions: C-cast integers, item 0 home, mode numbers), sends heartbeats
and a little telemetry, and "flies" a mission by stepping through its items. It records
every message it receives so tests can check what reached which vehicle.
"""

import selectors
import socket
import struct
import threading
import time

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["FakeVehicle", "make_params"]

INT_TYPES = {mavlink.MAV_PARAM_TYPE_INT8, mavlink.MAV_PARAM_TYPE_INT16, mavlink.MAV_PARAM_TYPE_INT32}


def make_params(n):
    """`n` ArduPilot-style parameters: name → (value, MAV_PARAM_TYPE)."""
    out = {}
    types = [mavlink.MAV_PARAM_TYPE_REAL32, mavlink.MAV_PARAM_TYPE_INT8,
             mavlink.MAV_PARAM_TYPE_INT16, mavlink.MAV_PARAM_TYPE_INT32]
    for i in range(n):
        ptype = types[i % 4]
        name = f"P{i // 26:03d}_{chr(65 + i % 26)}X{i}"[:16]
        if ptype == mavlink.MAV_PARAM_TYPE_REAL32:
            value = struct.unpack("<f", struct.pack("<f", i * 0.37 - 20.0))[0]
        elif ptype == mavlink.MAV_PARAM_TYPE_INT8:
            value = (i % 200) - 100
        elif ptype == mavlink.MAV_PARAM_TYPE_INT16:
            value = i * 37 - 3000
        else:
            value = 100000 + i * 7919  # exactly representable in float32 (< 2**24)
        out[name] = (value, ptype)
    return out


class _Writer:
    def __init__(self, vehicle):
        self.vehicle = vehicle

    def write(self, buf):
        self.vehicle._sock.sendto(bytes(buf), self.vehicle.target)


class FakeVehicle:
    """A vehicle peer on its own thread.

    Parameters
    ----------
    target : tuple
        (host, port) the vehicle sends to (the GCS, or a relay), like ``udpout``.
    system_id : int
    mav_type : int
    params : dict, optional
        name → (value, MAV_PARAM_TYPE).
    """

    def __init__(self, target, system_id=1, mav_type=mavlink.MAV_TYPE_HELICOPTER, params=None,
                 heartbeat_period=0.5, telemetry_period=0.1, item_period=0.05,
                 rerequest_timeout=0.05):
        self.target = target
        self.system_id = system_id
        self.mav_type = mav_type
        self.params = dict(params if params is not None else make_params(20))
        self.param_names = list(self.params)
        self.readonly = set()
        self.heartbeat_period = heartbeat_period
        self.telemetry_period = telemetry_period
        self.item_period = item_period
        self.rerequest_timeout = rerequest_timeout
        self.ignore_commands = set()
        self.deny_commands = {}  # command -> MAV_RESULT
        self.in_progress_commands = set()
        self.max_mission_items = 1000
        self.silent = False
        self.missions = {0: [], 1: [], 2: []}
        self.received = []
        self.custom_mode = 0
        self.armed = False
        self.altitude = 0.0
        self.target_altitude = None
        self.landed = True
        self.mission_running = False
        self.mission_seq = 0
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self.mav = mavlink.MAVLink(_Writer(self), srcSystem=system_id, srcComponent=1)
        self.mav.robust_parsing = True
        self._rx = mavlink.MAVLink(None)
        self._rx.robust_parsing = True
        self._gcs_addr = None
        self._upload = None
        self._last_upload = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"fake-vehicle-{system_id}", daemon=True)
        self._pending = []  # (due, fn)

    # --- control ---------------------------------------------------------------------
    def start(self):
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=2)
        self._sock.close()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def received_of(self, kind):
        with self._lock:
            return [m for m in self.received if m.get_type() == kind]

    def mode_name(self):
        return mavutil.mode_mapping_bynumber(self.mav_type)[self.custom_mode]

    # --- loop ------------------------------------------------------------------------
    def _run(self):
        sel = selectors.DefaultSelector()
        sel.register(self._sock, selectors.EVENT_READ)
        next_hb = next_tel = next_item = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                self._heartbeat()
                next_hb = now + self.heartbeat_period
            if now >= next_tel:
                self._telemetry()
                next_tel = now + self.telemetry_period
            if now >= next_item:
                self._fly_step()
                next_item = now + self.item_period
            self._upload_timeout(now)
            for ev in sel.select(0.005):
                try:
                    data, addr = self._sock.recvfrom(65535)
                except OSError:
                    continue
                msgs = self._rx.parse_buffer(data) or []
                for msg in msgs:
                    if msg.get_type() == "BAD_DATA":
                        continue
                    with self._lock:
                        self.received.append(msg)
                    if not self.silent:
                        self._handle(msg)
        sel.close()

    def _send(self, msg):
        if not self.silent:
            self.mav.send(msg)

    def _heartbeat(self):
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
        if self.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        self._send(mavlink.MAVLink_heartbeat_message(
            self.mav_type, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, base, self.custom_mode,
            mavlink.MAV_STATE_ACTIVE if self.armed else mavlink.MAV_STATE_STANDBY, 3))

    def _telemetry(self):
        self._send(mavlink.MAVLink_global_position_int_message(
            0, int(-35.36 * 1e7), int(149.16 * 1e7), int((584 + self.altitude) * 1000),
            int(self.altitude * 1000), 0, 0, 0, 0))
        self._send(mavlink.MAVLink_extended_sys_state_message(
            0, mavlink.MAV_LANDED_STATE_ON_GROUND if self.landed else mavlink.MAV_LANDED_STATE_IN_AIR))

    def _fly_step(self):
        if self.target_altitude is not None:
            step = 2.0
            self.altitude = min(self.target_altitude, self.altitude + step)
            self.landed = False
            if self.altitude >= self.target_altitude:
                self.target_altitude = None
        if not self.mission_running:
            return
        items = self.missions[0]
        if self.mission_seq >= len(items):
            self.mission_running = False
            last = items[-1] if items else None
            if last is not None and last.command in (mavlink.MAV_CMD_NAV_LAND, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH):
                self.altitude, self.landed, self.armed = 0.0, True, False
            return
        self._send(mavlink.MAVLink_mission_current_message(self.mission_seq, len(items)))
        self._send(mavlink.MAVLink_mission_item_reached_message(self.mission_seq))
        self.mission_seq += 1

    # --- dispatch --------------------------------------------------------------------
    def _handle(self, msg):
        kind = msg.get_type()
        target = getattr(msg, "target_system", None)
        if target not in (None, 0, self.system_id):
            return
        handler = getattr(self, "_on_" + kind.lower(), None)
        if handler is not None:
            handler(msg)

    # params
    def _param_msg(self, name):
        value, ptype = self.params[name]
        return mavlink.MAVLink_param_value_message(
            name.encode(), float(value), ptype, len(self.param_names), self.param_names.index(name))

    def _on_param_request_list(self, msg):
        for name in self.param_names:
            self._send(self._param_msg(name))

    def _on_param_request_read(self, msg):
        if msg.param_index >= 0:
            if msg.param_index < len(self.param_names):
                self._send(self._param_msg(self.param_names[msg.param_index]))
        elif msg.param_id in self.params:
            self._send(self._param_msg(msg.param_id))

    def _on_param_set(self, msg):
        name = msg.param_id
        if name not in self.params:
            return
        value, ptype = self.params[name]
        if name not in self.readonly:
            new = int(round(msg.param_value)) if ptype in INT_TYPES else msg.param_value
            self.params[name] = (new, ptype)
        self._send(self._param_msg(name))

    # missions
    def _on_mission_count(self, msg):
        if msg.count > self.max_mission_items:
            self._send(mavlink.MAVLink_mission_ack_message(
                msg.get_srcSystem(), msg.get_srcComponent(), mavlink.MAV_MISSION_NO_SPACE,
                msg.mission_type))
            return
        if msg.count == 0:
            self.missions[msg.mission_type] = []
            self._ack(msg, mavlink.MAV_MISSION_ACCEPTED, msg.mission_type)
            return
        self._upload = {"type": msg.mission_type, "count": msg.count, "items": [],
                        "src": (msg.get_srcSystem(), msg.get_srcComponent()), "asked": time.monotonic()}
        self._request_next()

    def _request_next(self):
        up = self._upload
        up["asked"] = time.monotonic()
        self._send(mavlink.MAVLink_mission_request_int_message(
            *up["src"], len(up["items"]), up["type"]))

    def _upload_timeout(self, now):
        if self._upload is not None and now - self._upload["asked"] > self.rerequest_timeout:
            self._request_next()

    def _on_mission_item_int(self, msg):
        up = self._upload
        if up is None:
            last = self._last_upload
            if last is not None and msg.seq == last["count"] - 1 and msg.mission_type == last["type"]:
                self._ack(msg, mavlink.MAV_MISSION_ACCEPTED, msg.mission_type)  # our ACK was lost
            return
        if msg.mission_type != up["type"] or msg.seq != len(up["items"]):
            return
        up["items"].append(msg)
        if len(up["items"]) == up["count"]:
            self.missions[up["type"]] = up["items"]
            self._last_upload, self._upload = up, None
            self._ack(msg, mavlink.MAV_MISSION_ACCEPTED, up["type"])
        else:
            self._request_next()

    def _on_mission_request_list(self, msg):
        self._send(mavlink.MAVLink_mission_count_message(
            msg.get_srcSystem(), msg.get_srcComponent(), len(self.missions[msg.mission_type]),
            msg.mission_type))

    def _on_mission_request_int(self, msg):
        items = self.missions[msg.mission_type]
        if msg.seq < len(items):
            it = items[msg.seq]
            self._send(mavlink.MAVLink_mission_item_int_message(
                msg.get_srcSystem(), msg.get_srcComponent(), it.seq, it.frame, it.command,
                it.current, it.autocontinue, it.param1, it.param2, it.param3, it.param4,
                it.x, it.y, it.z, it.mission_type))

    def _on_mission_clear_all(self, msg):
        self.missions[msg.mission_type] = []
        self._ack(msg, mavlink.MAV_MISSION_ACCEPTED, msg.mission_type)

    def _ack(self, msg, result, mission_type):
        self._send(mavlink.MAVLink_mission_ack_message(
            msg.get_srcSystem(), msg.get_srcComponent(), result, mission_type))

    # commands
    def _on_command_long(self, msg):
        cmd = msg.command
        if cmd in self.ignore_commands:
            return
        result = self.deny_commands.get(cmd)
        if result is None:
            result = self._execute(cmd, [msg.param1, msg.param2, msg.param3, msg.param4,
                                         msg.param5, msg.param6, msg.param7])
        if cmd in self.in_progress_commands:
            self._cmd_ack(msg, mavlink.MAV_RESULT_IN_PROGRESS, 50)
        self._cmd_ack(msg, result)

    def _on_command_int(self, msg):
        self._on_command_long(_IntAsLong(msg))

    def _cmd_ack(self, msg, result, progress=0):
        self._send(mavlink.MAVLink_command_ack_message(
            msg.command, result, progress, 0, msg.get_srcSystem(), msg.get_srcComponent()))

    def _execute(self, cmd, p):
        ok, denied = mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_DENIED
        if cmd == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            self.armed = p[0] == 1
            if not self.armed:
                self.mission_running = False
            return ok
        if cmd == mavlink.MAV_CMD_DO_SET_MODE:
            if int(p[1]) not in mavutil.mode_mapping_bynumber(self.mav_type):
                return denied
            self.custom_mode = int(p[1])
            if self.mode_name() == "AUTO" and self.armed and self.missions[0]:
                self._start_mission()
            return ok
        if cmd == mavlink.MAV_CMD_NAV_TAKEOFF:
            if not self.armed or self.mode_name() != "GUIDED":
                return denied
            self.target_altitude = p[6]
            return ok
        if cmd == mavlink.MAV_CMD_MISSION_START:
            if not self.armed or not self.missions[0]:
                return denied
            self._start_mission()
            return ok
        if cmd == mavlink.MAV_CMD_REQUEST_MESSAGE:
            if int(p[0]) == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
                self._send(mavlink.MAVLink_autopilot_version_message(
                    mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST,
                    (4 << 24) | (5 << 16), 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0))
            elif int(p[0]) == mavlink.MAVLINK_MSG_ID_HOME_POSITION:
                self._send(mavlink.MAVLink_home_position_message(
                    int(-35.36 * 1e7), int(149.16 * 1e7), 584000, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0))
            return ok
        if cmd in (mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAV_CMD_NAV_LAND,
                   mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, mavlink.MAV_CMD_DO_REPOSITION):
            return ok
        return mavlink.MAV_RESULT_UNSUPPORTED

    def _start_mission(self):
        modes = mavutil.mode_mapping_byname(self.mav_type)
        self.custom_mode = modes["AUTO"]
        self.mission_running = True
        self.mission_seq = 1  # item 0 is home


class _IntAsLong:
    """COMMAND_INT seen through COMMAND_LONG's field names."""

    def __init__(self, msg):
        self._msg = msg
        self.command = msg.command
        self.param1, self.param2, self.param3, self.param4 = msg.param1, msg.param2, msg.param3, msg.param4
        self.param5, self.param6, self.param7 = msg.x * 1e-7, msg.y * 1e-7, msg.z

    def get_srcSystem(self):
        return self._msg.get_srcSystem()

    def get_srcComponent(self):
        return self._msg.get_srcComponent()
