"""The ground station against the scripted vehicle over real loopback UDP."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.api import connect
from gcs.errors import OperationTimeout, UnknownModeError, VehicleNotFoundError
from gcs.mission_item import MissionItem, renumber
from gcs.services.command import CommandDenied, CommandTimeout
from gcs.services.mission import MissionRejected, MissionResult
from gcs.services.param import ParamNotFound, ParamSetRejected
from tests.gcs.fake_vehicle import FakeVehicle, make_params

pytestmark = pytest.mark.timeout(120)


def items(n):
    return renumber([MissionItem(x=47.3977419 + i * 1e-4, y=8.5455938, z=10.0 + i) for i in range(n)])


def test_params_download_set_and_read_back(ground_station, vehicle_peer):
    v = ground_station.vehicle(1, timeout=5)
    params = v.params.download()
    assert {n: p.value for n, p in params.items()} == {n: val for n, (val, _) in vehicle_peer.params.items()}
    name = next(n for n, (_, t) in vehicle_peer.params.items() if t == mavlink.MAV_PARAM_TYPE_INT16)
    confirmed = v.params.set(name, 1234)
    assert confirmed.value == 1234 and vehicle_peer.params[name][0] == 1234
    assert v.params.read(name).value == 1234


def test_param_rejection_and_unknown_name(ground_station, vehicle_peer):
    v = ground_station.vehicle(1, timeout=5)
    name = vehicle_peer.param_names[0]
    vehicle_peer.readonly.add(name)
    with pytest.raises(ParamSetRejected):
        v.params.set(name, 99.5)
    with pytest.raises(ParamNotFound):
        v.params.set("NO_SUCH_PARAM", 1)


def test_mission_upload_download_clear(ground_station, vehicle_peer):
    v = ground_station.vehicle(1, timeout=5)
    sent = items(30)
    progress = []
    assert v.mission.upload(sent, progress=lambda a, b: progress.append((a, b))) == 30
    assert progress[-1] == (30, 30)
    assert v.mission.download() == sent
    v.mission.clear()
    assert v.mission.download() == []


def test_mission_rejection_names_the_result(ground_station, vehicle_peer):
    vehicle_peer.max_mission_items = 5
    v = ground_station.vehicle(1, timeout=5)
    with pytest.raises(MissionRejected) as info:
        v.mission.upload(items(10))
    assert info.value.result is MissionResult.MAV_MISSION_NO_SPACE


def test_mode_arm_takeoff_and_state(ground_station, vehicle_peer):
    v = ground_station.vehicle(1, timeout=5)
    v.set_mode("guided")
    v.arm()
    v.takeoff(12.0, wait=True, timeout=10)
    s = v.state
    assert (s.mode, s.armed) == ("GUIDED", True) and s.altitude_relative >= 10.8
    assert s.has_home or v.wait_for(lambda s: s.has_home, 5)
    status = v.link_status()
    assert status.packets > 0 and status.lost == 0 and status.age < 2


def test_unknown_mode_lists_valid_names(ground_station, vehicle_peer):
    v = ground_station.vehicle(1, timeout=5)
    with pytest.raises(UnknownModeError) as info:
        v.set_mode("HOVER")
    assert "GUIDED" in str(info.value) and "LOITER" in str(info.value)


def test_command_denied_and_timeout(ground_station, vehicle_peer):
    v = ground_station.vehicle(1, timeout=5)
    with pytest.raises(CommandDenied, match="MAV_RESULT_DENIED"):
        v.commands.takeoff(10)  # not armed, not GUIDED
    vehicle_peer.ignore_commands.add(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL)
    with pytest.raises(CommandTimeout):
        v.commands.send_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 33, 1e5, timeout=0.1, retries=2)
    sent = [m for m in vehicle_peer.received_of("COMMAND_LONG")
            if m.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL]
    assert [m.confirmation for m in sent] == [0, 1, 2]


def test_in_progress_command(ground_station, vehicle_peer):
    vehicle_peer.in_progress_commands.add(mavlink.MAV_CMD_NAV_LAND)
    v = ground_station.vehicle(1, timeout=5)
    seen = []
    ack = v.commands.send_long(mavlink.MAV_CMD_NAV_LAND, on_progress=seen.append)
    assert seen == [50] and ack.result == 0


def test_wait_for_times_out_clearly(ground_station, vehicle_peer):
    v = ground_station.vehicle(1, timeout=5)
    with pytest.raises(OperationTimeout, match="flying"):
        v.wait_for(lambda s: s.altitude_relative > 100, 0.3, "flying")


def test_missing_vehicle_is_reported(ground_station, vehicle_peer):
    with pytest.raises(VehicleNotFoundError, match=r"heard systems \[1\]"):
        ground_station.vehicle(9, timeout=0.5)


def test_two_vehicles_on_one_port_get_only_their_own_traffic(gcs_port):
    with connect(f"udpin:127.0.0.1:{gcs_port}") as gs, \
            FakeVehicle(("127.0.0.1", gcs_port), system_id=1) as one, \
            FakeVehicle(("127.0.0.1", gcs_port), system_id=2, params=make_params(7)) as two:
        v1, v2 = gs.vehicle(1, timeout=5), gs.vehicle(2, timeout=5)
        v2.mission.upload(items(12))
        v2.set_mode("GUIDED")
        v2.arm()
        v1.mission.upload(items(3))
        assert len(two.missions[0]) == 12 and len(one.missions[0]) == 3
        assert two.armed and not one.armed
        assert len(v2.params.download()) == 7 and len(v1.params.download()) == 20
        # nothing addressed to 2 was delivered to 1's socket, and the reverse
        for peer, other in ((one, 2), (two, 1)):
            for msg in peer.received:
                assert getattr(msg, "target_system", peer.system_id) in (0, peer.system_id)
        assert len(one.received_of("MISSION_COUNT")) == 1
        arm_cmds = [m for m in one.received_of("COMMAND_LONG")
                    if m.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM]
        assert arm_cmds == []


def test_async_core_serves_concurrent_vehicles(gcs_port):
    import asyncio

    from gcs.api import connect_async

    async def scenario():
        gs = await connect_async(f"udpin:127.0.0.1:{gcs_port}")
        try:
            v1, v2 = await asyncio.gather(gs.vehicle(1, 5), gs.vehicle(2, 5))
            p1, p2 = await asyncio.gather(v1.params.download(), v2.params.download())
            return len(p1), len(p2)
        finally:
            await gs.close()

    with FakeVehicle(("127.0.0.1", gcs_port), system_id=1, params=make_params(150)), \
            FakeVehicle(("127.0.0.1", gcs_port), system_id=2, params=make_params(90)):
        assert asyncio.run(scenario()) == (150, 90)
