"""MAVSDK's own server plugins as an independent vehicle: what we send arrives intact."""

import struct
import threading

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.api import connect
from gcs.mission_item import MissionItem, renumber
from gcs.services.param import ParamEncoding

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.plugins.mission_raw_server import MissionRawServer, MissionRawServerResult  # noqa: E402
from mavsdk.plugins.param_server import ParamServer  # noqa: E402

pytestmark = pytest.mark.timeout(30)

M = mavlink
# MISSION_ITEM_INT's x/y integers (the MAVLink spec, independent of gcs.services.mission):
# degrees x 1e7 in global frames, metres x 1e4 in local ones, param5/6 as is otherwise
WIRE_SCALE = {M.MAV_FRAME_GLOBAL: 1e7, M.MAV_FRAME_GLOBAL_INT: 1e7,
              M.MAV_FRAME_GLOBAL_RELATIVE_ALT: 1e7, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: 1e7,
              M.MAV_FRAME_GLOBAL_TERRAIN_ALT: 1e7, M.MAV_FRAME_LOCAL_NED: 1e4,
              M.MAV_FRAME_LOCAL_ENU: 1e4, M.MAV_FRAME_MISSION: 1.0}
MISSION_ITEM_FIELDS = ("seq", "frame", "command", "current", "autocontinue", "param1", "param2",
                       "param3", "param4", "x", "y", "z", "mission_type")


def f32(value):
    """`value` as float32, so it crosses MAVLink unchanged."""
    return struct.unpack("<f", struct.pack("<f", value))[0]


def varied_mission(n=40):
    """Every field in use: several commands in the frames each travels in, distinct
    float32 parameters, both autocontinue values, the first item current."""
    kinds = [(M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT),
             (M.MAV_FRAME_GLOBAL_INT, M.MAV_CMD_NAV_LOITER_TIME),
             (M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED),
             (M.MAV_FRAME_GLOBAL, M.MAV_CMD_NAV_LOITER_UNLIM),
             (M.MAV_FRAME_LOCAL_NED, M.MAV_CMD_NAV_WAYPOINT),
             (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_TAKEOFF),
             (M.MAV_FRAME_MISSION, M.MAV_CMD_DO_JUMP),
             (M.MAV_FRAME_GLOBAL_TERRAIN_ALT, M.MAV_CMD_NAV_LAND),
             (M.MAV_FRAME_LOCAL_ENU, M.MAV_CMD_NAV_SPLINE_WAYPOINT),
             (M.MAV_FRAME_MISSION, M.MAV_CMD_NAV_RETURN_TO_LAUNCH)]
    items = []
    for i in range(n):
        frame, command = kinds[i % len(kinds)]
        if WIRE_SCALE[frame] == 1e7:
            x, y = round(473977419 + 137 * i) / 1e7, round(85455938 - 71 * i) / 1e7
        elif WIRE_SCALE[frame] == 1e4:
            x, y = (12345 - 678 * i) / 1e4, (-2500 + 333 * i) / 1e4  # metres, 0.1 mm steps
        else:
            x, y = float(i - 7), float(3 * i)
        items.append(MissionItem(frame=frame, command=command, current=int(i == 0),
                                 autocontinue=int(i % 4 != 3), param1=f32(0.5 + i),
                                 param2=f32(-1.25 * i), param3=f32(0.1 * i), param4=f32(359.0 - i),
                                 x=x, y=y, z=f32(10.0 + 0.37 * i)))
    return renumber(items)


@pytest.fixture
def mavsdk_vehicle(gcs_port):
    cfg = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.AUTOPILOT)
    sdk = mavsdk.Mavsdk(cfg)
    assert sdk.add_any_connection(f"udpout://127.0.0.1:{gcs_port}") == mavsdk.ConnectionResult.SUCCESS
    component = sdk.server_component()
    yield sdk, component
    sdk.destroy()
    cfg.destroy()


def test_uploaded_mission_arrives_intact_in_mavsdk(ground_station, mavsdk_vehicle):
    sdk, component = mavsdk_vehicle
    server = MissionRawServer(component)
    received = []
    done = threading.Event()

    def on_mission(result, plan, _):
        received.append((result, plan))
        done.set()

    server.subscribe_incoming_mission(on_mission)
    mission = varied_mission(40)
    v = ground_station.vehicle(1, timeout=10)
    assert v.mission.upload(mission) == 40
    assert done.wait(10)
    result, plan = received[0]
    assert result == MissionRawServerResult.SUCCESS
    got = [tuple(getattr(m, f) for f in MISSION_ITEM_FIELDS) for m in plan.mission_items]
    want = [(it.seq, it.frame, it.command, it.current, it.autocontinue, it.param1, it.param2,
             it.param3, it.param4, round(it.x * WIRE_SCALE[it.frame]),
             round(it.y * WIRE_SCALE[it.frame]), it.z, 0) for it in mission]
    assert len(got) == len(want)
    for g, w in zip(got, want):
        assert g == w, dict((f, (a, b)) for f, a, b in zip(MISSION_ITEM_FIELDS, g, w) if a != b)
    assert {it.frame for it in mission} == set(WIRE_SCALE) and len({it.command for it in mission}) == 9
    assert {it.autocontinue for it in mission} == {0, 1} and {it.current for it in mission} == {0, 1}


def test_params_download_and_set_against_mavsdk(ground_station, mavsdk_vehicle):
    sdk, component = mavsdk_vehicle
    server = ParamServer(component)
    server.provide_param_int("MY_INT", 12345678)
    server.provide_param_int("NEG_INT", -42)
    server.provide_param_float("MY_FLOAT", 1.5)
    v = ground_station.vehicle(1, timeout=10)
    # MAVSDK is not ArduPilot: integers travel bytewise, which the client detected
    assert v.params.encoding is ParamEncoding.BYTEWISE
    params = v.params.download()
    assert {n: p.value for n, p in params.items()} == {"MY_INT": 12345678, "NEG_INT": -42,
                                                      "MY_FLOAT": 1.5}
    assert v.params.set("MY_INT", 87654321).value == 87654321
    assert v.params.set("MY_FLOAT", -0.25).value == -0.25
    assert server.retrieve_param_int("MY_INT") == 87654321
    assert server.retrieve_param_float("MY_FLOAT") == -0.25
