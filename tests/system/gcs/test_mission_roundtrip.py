"""A 100-item mission round-trips exactly through the real autopilot and both file formats.

For heli and plane, for each format (QGC ``.plan`` and ``QGC WPL 110``): the mission is
written by `gcs.files` and read back unchanged, uploaded, downloaded, written again and
read back, and compared field by field with what was planned. The vehicle's copy is also
read by an independent pymavlink monitor and must hold the same wire values. Item 0 is
the vehicle's home on download (ArduPilot convention), so it is checked against
HOME_POSITION instead; ``current`` is the vehicle's, so it must mark MISSION_CURRENT.
"""

import pytest

from gcs.files import read_mission_file
from gcs.files.plan import Plan, read_plan, write_plan
from gcs.files.wpl import read_wpl, write_wpl
from tests.system.gcs.support import make_mission, message_values, mission_differences, wire_values

pytestmark = pytest.mark.timeout(120)


def write_mission(path, items, mav_type):
    if path.suffix == ".plan":
        write_plan(path, Plan.from_mission_items(items, vehicle_type=mav_type))
    else:
        write_wpl(path, items)


@pytest.mark.timeout(90)
@pytest.mark.parametrize("frame", ["heli", "plane"])
def test_100_items_round_trip_in_both_formats(frame, autopilot, ground_station, gcs_port, tmp_path):
    ap = autopilot(frame, links=[f"udpout:127.0.0.1:{gcs_port}"])
    gs = ground_station(f"udpin:127.0.0.1:{gcs_port}")
    v = gs.vehicle(1, timeout=15)
    state = v.wait_for(lambda s: s.has_home, 15, "HOME_POSITION")
    home = (state.home_latitude_deg, state.home_longitude_deg, state.home_altitude_msl)
    planned = make_mission(home, 100)
    assert len(planned) == 100

    for suffix in (".plan", ".waypoints"):
        path = tmp_path / f"planned{suffix}"
        write_mission(path, planned, state.mav_type)
        from_file = read_mission_file(path)
        assert not mission_differences(planned, from_file, skip=()), suffix

        v.mission.clear()
        assert len(v.mission.download()) <= 1  # ArduPilot keeps home as item 0
        assert v.mission.upload(from_file) == 100
        downloaded = v.mission.download()

        problems = mission_differences(planned[1:], downloaded[1:])
        assert not problems, f"{suffix}: " + "; ".join(problems[:10])
        h = downloaded[0]
        assert (h.frame, h.command) == (planned[0].frame, planned[0].command)
        assert abs(h.x - v.state.home_latitude_deg) < 2e-7
        assert abs(h.y - v.state.home_longitude_deg) < 2e-7
        current = [it.seq for it in downloaded if it.current]
        assert current == [v.state.mission_current or 1]

        # and back to a file of the same format: read back exactly what was downloaded
        again = tmp_path / f"downloaded{suffix}"
        write_mission(again, downloaded, state.mav_type)
        reread = read_wpl(again) if suffix == ".waypoints" else read_plan(again).mission_items()
        skip = ("current",) if suffix == ".plan" else ()  # .plan has no current flag
        assert not mission_differences(downloaded, reread, skip=skip), suffix

        # the vehicle's copy, read without any gcs code: the same values on the wire
        raw = ap.monitor.download_mission(1)
        assert len(raw) == 100
        for msg, item in zip(raw[1:], planned[1:]):
            assert message_values(msg) == wire_values(item), f"item {item.seq}"
