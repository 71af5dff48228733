"""Group commands over real loopback UDP: one result per system id, never mixed.

Six scripted vehicles (tests.gcs.fake_vehicle) share the ground station's one port;
each records what reached it, so a command or mission meant for one vehicle and
delivered to another would show.
"""

import asyncio

import pytest

from gcs.api import connect
from gcs.errors import VehicleNotFoundError
from gcs.group import GroupResult, VehicleResult, run_each
from gcs.link.codec import mavlink
from gcs.mission_item import MissionItem, renumber
from gcs.services.command import CommandDenied, CommandResult
from tests.gcs.conftest import free_udp_port
from tests.system.gcs.support import wait_until
from tests.gcs.fake_vehicle import FakeVehicle, make_params

pytestmark = pytest.mark.timeout(60)
IDS = (1, 2, 3, 4, 5, 6)



@pytest.fixture
def fleet():
    port = free_udp_port()
    gs = connect(f"udpin:127.0.0.1:{port}", stream_rate=None)
    # a different parameter count per vehicle: a mixed-up download would show
    vehicles = {s: FakeVehicle(("127.0.0.1", port), system_id=s, params=make_params(40 + s)).start()
                for s in IDS}
    try:
        wait_until(lambda: gs.vehicles() == list(IDS), 10, "six vehicles")
        yield gs, vehicles
    finally:
        for v in vehicles.values():
            v.stop()
        gs.close()


def mission(sysid):
    items = [MissionItem(frame=mavlink.MAV_FRAME_GLOBAL, x=47.0, y=8.0, z=500.0)]
    items += [MissionItem(x=47.0 + 1e-4 * k, y=8.0 + 1e-4 * sysid, z=float(10 * sysid + k))
              for k in range(1, sysid + 2)]
    return renumber(items)


def test_arm_and_mode_all_return_each_vehicles_ack(fleet):
    gs, vehicles = fleet
    vehicles[4].deny_commands[mavlink.MAV_CMD_COMPONENT_ARM_DISARM] = mavlink.MAV_RESULT_DENIED
    group = gs.group()
    assert group.system_ids == list(IDS)

    armed = group.arm()
    assert list(armed) == list(IDS)
    assert isinstance(armed.failed[4], CommandDenied) and set(armed.failed) == {4}
    assert all(ack.result is CommandResult.ACCEPTED for ack in armed.succeeded.values())
    assert armed.summary("arm").startswith("arm: 5/6 ok; failed: sys 4 (")
    assert [s for s, v in vehicles.items() if v.armed] == [1, 2, 3, 5, 6]

    modes = group.set_mode("GUIDED")
    assert modes.ok and all(v.mode_name() == "GUIDED" for v in vehicles.values())
    for sysid, v in vehicles.items():
        targets = {m.target_system for m in v.received_of("COMMAND_LONG")}
        assert targets == {sysid}, f"vehicle {sysid} got commands for {targets}"


def test_a_mission_to_each_vehicle_at_once(fleet):
    gs, vehicles = fleet
    missions = {s: mission(s) for s in IDS}
    counts = gs.group().upload_missions(missions)
    assert counts.ok and counts.succeeded == {s: len(missions[s]) for s in IDS}
    for s, v in vehicles.items():
        assert [it.z for it in v.missions[0][1:]] == [it.z for it in missions[s][1:]]
    with pytest.raises(VehicleNotFoundError, match="outside the group"):
        gs.group([1, 2]).upload_missions({3: missions[3]})


def test_parameters_from_every_vehicle(fleet):
    gs, vehicles = fleet
    done = []
    params = gs.group().download_params(concurrency=2, progress=lambda r: done.append(r.system_id))
    assert params.ok and sorted(done) == list(IDS)
    for s in IDS:
        got = params.succeeded[s]
        assert len(got) == 40 + s
        assert {n: p.value for n, p in got.items()} == pytest.approx(
            {n: v for n, (v, _) in vehicles[s].params.items()})


def test_a_silent_vehicle_fails_alone(fleet):
    gs, vehicles = fleet
    vehicles[2].silent = True
    name = next(iter(vehicles[1].params))
    result = gs.group([1, 2, 3, 9]).each(lambda v: v.params.read(name, timeout=0.2, retries=1))
    assert set(result.succeeded) == {1, 3}
    assert result.succeeded[3].value == vehicles[3].params[name][0]
    assert set(result.failed) == {2, 9}
    assert "not heard" in str(result.failed[9])
    with pytest.raises(VehicleNotFoundError, match="system.s. 9"):
        gs.group([1, 9]).wait(timeout=0.5)


@pytest.mark.timeout(10)
def test_concurrency_is_bounded_and_results_keep_their_system_id():
    flight = {"now": 0, "max": 0}

    class V:
        def __init__(self, s):
            self.system_id = s

    async def op(v):
        flight["now"] += 1
        flight["max"] = max(flight["max"], flight["now"])
        await asyncio.sleep(0.001 * (v.system_id % 3))  # finish out of order
        flight["now"] -= 1
        return v.system_id * 10

    result = asyncio.run(run_each([V(s) for s in range(30, 0, -1)], op, concurrency=4))
    assert flight["max"] == 4
    assert isinstance(result, GroupResult) and list(result) == list(range(1, 31))
    assert all(r == VehicleResult(s, s * 10) for s, r in result.items())


@pytest.mark.timeout(10)
def test_a_bug_in_the_operation_is_raised_not_hidden():
    class V:
        system_id = 1

    async def op(v):
        raise ZeroDivisionError("bug")

    with pytest.raises(ZeroDivisionError):
        asyncio.run(run_each([V()], op))
