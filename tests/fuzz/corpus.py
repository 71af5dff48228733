"""Valid MAVLink traffic to mutate, and the mutations, for the fuzz tests and the volume bench.

Packets cover every protocol both sides speak: parameters, missions, commands, logs,
FTP, signing, heartbeats and telemetry. Mutations are those a bad radio or a hostile
sender produces: flipped bits, overwritten, inserted or deleted bytes, truncation,
splices of two packets, and a lying length byte.
"""

from __future__ import annotations

import random

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["M", "to_vehicle", "to_gcs", "packets", "mutate", "signed_packets"]

M = mavlink


def to_vehicle(target=1):
    """Messages a ground station sends to vehicle ``target`` (one of each protocol step)."""
    t = target
    return [
        M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3),
        M.MAVLink_param_request_list_message(t, 1),
        M.MAVLink_param_request_read_message(t, 1, b"SYSID_THISMAV", -1),
        M.MAVLink_param_request_read_message(t, 1, b"", 3),
        M.MAVLink_param_set_message(t, 1, b"TST_GAIN", 0.25, M.MAV_PARAM_TYPE_REAL32),
        M.MAVLink_mission_count_message(t, 1, 3, 0),
        M.MAVLink_mission_item_int_message(t, 1, 0, 0, 16, 0, 1, 0, 0, 0, 0, 473977420, 85455940, 10, 0),
        M.MAVLink_mission_item_int_message(t, 1, 1, 3, 16, 0, 1, 0, 0, 0, 0, 473980000, 85460000, 20, 0),
        M.MAVLink_mission_request_list_message(t, 1, 0),
        M.MAVLink_mission_request_int_message(t, 1, 0, 0),
        M.MAVLink_mission_ack_message(t, 1, 0, 0),
        M.MAVLink_mission_clear_all_message(t, 1, 0),
        M.MAVLink_mission_set_current_message(t, 1, 1),
        M.MAVLink_command_long_message(t, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0),
        M.MAVLink_command_long_message(t, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0),
        M.MAVLink_command_long_message(t, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0),
        M.MAVLink_command_long_message(t, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 30, 1e5, 0, 0, 0, 0, 0),
        M.MAVLink_command_int_message(t, 1, 6, M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 0, 0, 0,
                                      473977420, 85455940, 20),
        M.MAVLink_set_mode_message(t, 1, 4),
        M.MAVLink_request_data_stream_message(t, 1, 0, 4, 1),
        M.MAVLink_log_request_list_message(t, 1, 0, 0xFFFF),
        M.MAVLink_log_request_data_message(t, 1, 1, 0, 900),
        M.MAVLink_log_request_end_message(t, 1),
        M.MAVLink_file_transfer_protocol_message(0, t, 1, bytes([0, 0, 0, 4] + [0] * 247)),
        M.MAVLink_set_position_target_local_ned_message(0, t, 1, 1, 0b110111111000, 5, 0, -10,
                                                         0, 0, 0, 0, 0, 0, 0, 0),
        M.MAVLink_setup_signing_message(t, 1, bytes(32), 0),
        M.MAVLink_radio_status_message(200, 190, 90, 50, 40, 10, 3),
    ]


def to_gcs():
    """Messages a vehicle sends to a ground station (sysid 1)."""
    return [
        M.MAVLink_heartbeat_message(M.MAV_TYPE_HELICOPTER, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 81, 5, 4, 3),
        M.MAVLink_param_value_message(b"TST_GAIN", 0.5, M.MAV_PARAM_TYPE_REAL32, 3, 1),
        M.MAVLink_mission_count_message(255, 190, 2, 0),
        M.MAVLink_mission_request_int_message(255, 190, 0, 0),
        M.MAVLink_mission_item_int_message(255, 190, 0, 0, 16, 0, 1, 0, 0, 0, 0, 473977420, 85455940, 0, 0),
        M.MAVLink_mission_ack_message(255, 190, 0, 0),
        M.MAVLink_command_ack_message(400, 0),
        M.MAVLink_log_entry_message(1, 1, 1, 1700000000, 900),
        M.MAVLink_log_data_message(1, 0, 90, bytes(range(90))),
        M.MAVLink_statustext_message(4, b"Fence Breach: circle"),
        M.MAVLink_attitude_message(1000, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0),
        M.MAVLink_global_position_int_message(1000, 473977420, 85455940, 500000, 10000, 0, 0, 0, 0),
        M.MAVLink_sys_status_message(1, 1, 1, 100, 22000, 300, 80, 0, 0, 0, 0, 0, 0),
        M.MAVLink_home_position_message(473977420, 85455940, 488000, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0),
        M.MAVLink_autopilot_version_message(0xFFFF, 0x04050000, 0, 0, 0, [0] * 8, [0] * 8,
                                            [0] * 8, 0, 0, 0),
        M.MAVLink_file_transfer_protocol_message(0, 255, 190, bytes([0, 0, 129] + [0] * 248)),
    ]


def packets(messages, sysid, compid, key=None, unix=1.7e9):
    """Encode ``messages`` (MAVLink 2; signed with ``key`` if given)."""
    mav = M.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    if key is not None:
        mav.signing.secret_key, mav.signing.sign_outgoing = key, True
        mav.signing.timestamp = int((unix - 1420070400) * 1e5)
    out = []
    for msg in messages:
        out.append(bytes(msg.pack(mav)))
        mav.seq = (mav.seq + 1) % 256
    return out


def signed_packets(messages, sysid, compid, key, unix=1.7e9):
    """Alias of `packets` with a key, for readability at call sites."""
    return packets(messages, sysid, compid, key, unix)


def mutate(data: bytes, rng: random.Random, other: bytes | None = None) -> bytes:
    """One random corruption of a packet."""
    b = bytearray(data)
    kind = rng.randrange(8)
    if kind == 0 and b:                                   # flip 1-3 bits
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(b))
            b[i] ^= 1 << rng.randrange(8)
    elif kind == 1 and b:                                 # overwrite a byte
        b[rng.randrange(len(b))] = rng.randrange(256)
    elif kind == 2:                                       # insert bytes
        i = rng.randrange(len(b) + 1)
        b[i:i] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 4)))
    elif kind == 3 and len(b) > 1:                        # delete bytes
        i = rng.randrange(len(b))
        del b[i:i + rng.randint(1, 4)]
    elif kind == 4:                                       # truncate
        b = b[:rng.randrange(len(b) + 1)]
    elif kind == 5 and other:                             # splice two packets
        b = b[:rng.randrange(len(b) + 1)] + other[rng.randrange(len(other) + 1):]
    elif kind == 6 and len(b) > 1:                        # lie about the payload length
        b[1] = rng.randrange(256)
    elif len(b) > 2:                                      # toggle the signed flag / v1-v2 marker
        if rng.random() < 0.5:
            b[2] ^= 1
        else:
            b[0] = 0xFE if b[0] == 0xFD else 0xFD
    return bytes(b)
