"""MAVSDK's own server plugins as an independent vehicle: what we send arrives intact."""

import threading

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.api import connect
from gcs.mission_item import MissionItem, renumber
from gcs.services.param import ParamEncoding

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.plugins.mission_raw_server import MissionRawServer  # noqa: E402
from mavsdk.plugins.param_server import ParamServer  # noqa: E402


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
    mission = renumber([MissionItem(frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                    command=mavlink.MAV_CMD_NAV_WAYPOINT, param1=float(i % 3),
                                    x=47.3977419 + i * 1e-5, y=8.5455938 - i * 1e-5, z=10.0 + i)
                        for i in range(40)])
    v = ground_station.vehicle(1, timeout=10)
    assert v.mission.upload(mission) == 40
    assert done.wait(10)
    result, plan = received[0]
    got = [(m.seq, m.frame, m.command, m.param1, m.x, m.y, m.z) for m in plan.mission_items]
    want = [(it.seq, it.frame, it.command, it.param1, round(it.x * 1e7), round(it.y * 1e7), it.z)
            for it in mission]
    assert got == want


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
