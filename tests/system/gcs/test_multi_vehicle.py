"""Two autopilot processes (sysid 1 heli, sysid 2 plane) on one UDP port of the GCS.

Each vehicle's own monitor link (no gcs code) shows that what the ground station
addressed to one vehicle reached only that one: a mode change, parameter sets and two
missions uploaded at the same time each change the addressed vehicle and leave the
other exactly as it was.
"""

import asyncio

import pytest

from tests.system.gcs.support import f32, make_mission, mission_differences, wait_until

pytestmark = pytest.mark.timeout(120)


def custom_mode_now(ap):
    """custom_mode of a heartbeat sent after this call."""
    return ap.monitor.heartbeat(ap.sysid, timeout=5).custom_mode


@pytest.mark.slow
@pytest.mark.timeout(90)
def test_commands_and_missions_reach_only_the_addressed_vehicle(autopilot, ground_station, gcs_port):
    url = f"udpout:127.0.0.1:{gcs_port}"
    heli = autopilot("heli", sysid=1, links=[url])
    plane = autopilot("plane", sysid=2, links=[url])
    gs = ground_station(f"udpin:127.0.0.1:{gcs_port}")
    v1, v2 = gs.vehicle(1, timeout=15), gs.vehicle(2, timeout=15)
    wait_until(lambda: gs.vehicles() == [1, 2], 5, "both vehicles")
    assert v1.is_copter and not v2.is_copter
    before = {ap.sysid: {n: ap.monitor.read_param(ap.sysid, n).param_value
                         for n in ("BATT_CAPACITY", "DISARM_DELAY")} for ap in (heli, plane)}
    modes = {ap.sysid: custom_mode_now(ap) for ap in (heli, plane)}
    assert modes == {1: 0, 2: 0}  # STABILIZE, MANUAL

    # mode change to 1 only; then to 2 only (a mode number that means something else on 1)
    v1.set_mode("GUIDED")
    assert custom_mode_now(heli) == 4
    assert custom_mode_now(plane) == 0
    v2.set_mode("FBWA")
    assert custom_mode_now(plane) == 5
    assert custom_mode_now(heli) == 4

    # parameter sets: each to one vehicle
    v2.params.set("BATT_CAPACITY", 12345.0)
    v1.params.set("DISARM_DELAY", 21)
    assert f32(plane.monitor.read_param(2, "BATT_CAPACITY").param_value) == 12345.0
    assert heli.monitor.read_param(1, "BATT_CAPACITY").param_value == before[1]["BATT_CAPACITY"]
    assert heli.monitor.read_param(1, "DISARM_DELAY").param_value == 21
    assert plane.monitor.read_param(2, "DISARM_DELAY").param_value == before[2]["DISARM_DELAY"]

    # two different missions uploaded concurrently over the one port
    home1 = (v1.state.home_latitude_deg, v1.state.home_longitude_deg, v1.state.home_altitude_msl)
    home2 = (v2.state.home_latitude_deg, v2.state.home_longitude_deg, v2.state.home_altitude_msl)
    m1, m2 = make_mission(home1, 30), make_mission(home2, 12)
    core = gs.core.vehicles

    async def both():
        return await asyncio.gather(core[1].mission.upload(m1), core[2].mission.upload(m2))

    assert gs.call(both()) == [30, 12]
    got1, got2 = heli.monitor.download_mission(1), plane.monitor.download_mission(2)
    assert (len(got1), len(got2)) == (30, 12)
    assert [m.z for m in got1[1:]] == [it.z for it in m1[1:]]
    assert [m.z for m in got2[1:]] == [it.z for it in m2[1:]]
    assert not mission_differences(m1[1:], v1.mission.download()[1:])
    assert not mission_differences(m2[1:], v2.mission.download()[1:])

    # and the ground station's own view agrees with the vehicles'
    assert (v1.state.mode, v2.state.mode) == ("GUIDED", "FBWA")
    assert v1.params.read("DISARM_DELAY").value == 21 and v2.params.read("DISARM_DELAY").value != 21
