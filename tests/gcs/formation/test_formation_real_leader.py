"""`Formation` with a real leader over loopback UDP: forwarding, FOLL_*, FOLLOW, plane targets.

Scripted vehicles (tests.gcs.fake_vehicle), each on its own socket as separate
processes would be: leader 1 (helicopter), follower 2 (helicopter with the FOLL_*
parameters), follower 3 (plane: no FOLLOW mode, guided position targets from the
ground station). Each records what reached it.
"""

import math

import pytest

from gcs.api import connect
from gcs.formation.formation import Formation
from gcs.formation.geometry import ned_offset
from gcs.formation.spec import FormationInputError, FormationSpec
from gcs.link.codec import mavlink
from tests.gcs.conftest import free_udp_port
from tests.gcs.fake_vehicle import FakeVehicle
from tests.system.gcs.support import wait_until

pytestmark = pytest.mark.timeout(60)
I8, I16, F = mavlink.MAV_PARAM_TYPE_INT8, mavlink.MAV_PARAM_TYPE_INT16, mavlink.MAV_PARAM_TYPE_REAL32
FOLL_PARAMS = {"FOLL_ENABLE": (0, I8), "FOLL_SYSID": (0, I16), "FOLL_DIST_MAX": (100.0, F),
               "FOLL_OFS_TYPE": (0, I8), "FOLL_OFS_X": (0.0, F), "FOLL_OFS_Y": (0.0, F),
               "FOLL_OFS_Z": (0.0, F), "FOLL_ALT_TYPE": (1, I8), "FOLL_YAW_BEHAVE": (1, I8),
               "FOLL_POS_P": (0.1, F)}


@pytest.fixture
def fleet():
    port = free_udp_port()
    gs = connect(f"udpin:127.0.0.1:{port}", stream_rate=None)
    leader = FakeVehicle(("127.0.0.1", port), system_id=1).start()
    heli = FakeVehicle(("127.0.0.1", port), system_id=2, params=dict(FOLL_PARAMS)).start()
    plane = FakeVehicle(("127.0.0.1", port), system_id=3,
                        mav_type=mavlink.MAV_TYPE_FIXED_WING).start()
    try:
        wait_until(lambda: gs.vehicles() == [1, 2, 3], 10, "three vehicles")
        yield gs, leader, heli, plane
    finally:
        for v in (leader, heli, plane):
            v.stop()
        gs.close()


def from_system(vehicle, kind, sysid):
    return [m for m in vehicle.received_of(kind) if m.get_srcSystem() == sysid]


def test_a_real_leader_is_forwarded_and_followed(fleet):
    gs, leader, heli, plane = fleet
    spec = FormationSpec(leader=1, leader_sysid=1, followers=(2, 3),
                         offsets=((-5.0, 5.0, 0.0), (-10.0, 0.0, -3.0)), frame="relative")

    async def engage():
        f = Formation(gs.core, spec, rate=10.0)
        await f.check(wait=5)
        await f.start()
        return f

    formation = gs.call(engage())
    assert (formation.copters, formation.planes) == ((2,), (3,))
    # the helicopter: FOLL_* as asked (echo-verified), then FOLLOW (23)
    assert {k: heli.params[k][0] for k in ("FOLL_ENABLE", "FOLL_SYSID", "FOLL_OFS_TYPE",
                                           "FOLL_OFS_X", "FOLL_OFS_Y", "FOLL_ALT_TYPE")} == {
        "FOLL_ENABLE": 1, "FOLL_SYSID": 1, "FOLL_OFS_TYPE": 1, "FOLL_OFS_X": -5.0,
        "FOLL_OFS_Y": 5.0, "FOLL_ALT_TYPE": 0}
    assert heli.mode_name() == "FOLLOW" and plane.mode_name() == "GUIDED"
    # the leader's position was asked for at the formation's rate
    intervals = [m for m in leader.received_of("COMMAND_LONG")
                 if m.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL]
    assert intervals and intervals[-1].param1 == mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
    assert intervals[-1].param2 == pytest.approx(1e5)
    # its GLOBAL_POSITION_INT reaches the followers unchanged (its own system id)
    wait_until(lambda: len(from_system(heli, "GLOBAL_POSITION_INT", 1)) >= 5, 10, "forwarded positions")
    assert from_system(plane, "GLOBAL_POSITION_INT", 1)
    assert not from_system(leader, "GLOBAL_POSITION_INT", 1)  # not echoed to the leader itself
    # the plane gets position targets: 10 m behind a leader heading north, 3 m above it (AMSL)
    wait_until(lambda: len(plane.received_of("SET_POSITION_TARGET_GLOBAL_INT")) >= 5, 10,
               "position targets")
    target = plane.received_of("SET_POSITION_TARGET_GLOBAL_INT")[-1]
    assert target.target_system == 3 and target.coordinate_frame == mavlink.MAV_FRAME_GLOBAL_INT
    assert target.type_mask == 0xDF8  # position only
    lead = from_system(plane, "GLOBAL_POSITION_INT", 1)[-1]
    north, east = ned_offset(target.lat_int * 1e-7, target.lon_int * 1e-7, lead.lat * 1e-7, lead.lon * 1e-7)
    assert (north, east) == pytest.approx((-10.0, 0.0), abs=0.02)
    assert target.alt == pytest.approx(lead.alt / 1000.0 + 3.0, abs=1e-3)
    assert not heli.received_of("SET_POSITION_TARGET_GLOBAL_INT")
    # the formation's own view: offset errors per follower
    errors = gs.call(_errors(formation))
    assert errors[3] is not None and math.isfinite(errors[3].distance)

    gs.call(formation.stop())
    count = len(from_system(heli, "GLOBAL_POSITION_INT", 1))
    beats = len(leader.received_of("HEARTBEAT"))
    wait_until(lambda: len(leader.received_of("HEARTBEAT")) >= beats + 2, 10, "GCS heartbeats")
    assert len(from_system(heli, "GLOBAL_POSITION_INT", 1)) == count  # forwarding ended


async def _errors(formation):
    return formation.errors()


def test_refusals_read_but_change_nothing(fleet):
    gs, leader, heli, plane = fleet
    cases = [
        (FormationSpec(leader=7, leader_sysid=7, followers=(2,), offsets=((1, 0, 0),)),
         "unknown leader id 7: no heartbeat within 0.5 s; heard systems 1, 2, 3"),
        (FormationSpec(leader=1, leader_sysid=1, followers=(2, 9), offsets=((1, 0, 0), (2, 0, 0))),
         "unknown follower id(s): no heartbeat within 0.5 s from system(s) 9"),
        (FormationSpec(leader=None, leader_sysid=3, followers=(2,), offsets=((1, 0, 0),)),
         "virtual leader id 3 is taken by a vehicle"),
        (FormationSpec(leader=1, leader_sysid=1, followers=(2,), offsets=((-80, -70, 0),)),
         "beyond FOLL_DIST_MAX 100 m"),
        (FormationSpec(leader=2, leader_sysid=2, followers=(1,), offsets=((1, 0, 0),)),
         "follower(s) 1: no FOLL_DIST_MAX parameter"),
    ]
    for spec, words in cases:
        async def check(spec=spec):
            from gcs.formation.path import parse_shape
            await Formation(gs.core, spec, path=parse_shape("hover")).check(wait=0.5)
        with pytest.raises(FormationInputError) as err:
            gs.call(check())
        assert words in str(err.value)
    for v in (leader, heli, plane):
        assert not v.received_of("PARAM_SET") and v.custom_mode == 0
        assert not [m for m in v.received_of("COMMAND_LONG")
                    if m.command != mavlink.MAV_CMD_REQUEST_MESSAGE]
