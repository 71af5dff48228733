"""The Textual app with a swarm: a hundred vehicles listed and live, commands to all.

* 100 system ids streaming 10 Hz telemetry (the light pymavlink generator of
  ``bench.app_responsiveness``, in a subprocess: 100 autopilots would saturate the
  machine by themselves): every one gets a row in the vehicle list, none shows stale,
  and keys still act: ``n`` moves the selection and the flight panel follows it.
* four scripted vehicles that answer commands: ``A`` (arm all, confirmed) and ``M``
  (mode all) reach every one of them, and the report counts each vehicle's ACK.
"""

import asyncio
import subprocess
import sys

import pytest

from gcs.app import GroundStationApp
from gcs.app.screens.confirm_arm import ConfirmScreen
from gcs.app.screens.mode_select import ModeSelectScreen
from gcs.app.session import Session
from gcs.app.widgets.flight_panel import FlightPanel
from gcs.app.widgets.vehicle_list import VehicleList
from tests.gcs.app.conftest import APP_SIZE, REPO, click, wait_for
from tests.gcs.conftest import free_udp_port
from tests.gcs.fake_vehicle import FakeVehicle

pytestmark = pytest.mark.timeout(120)

SWARM = 100


@pytest.fixture
def swarm_traffic():
    port = free_udp_port()
    gen = subprocess.Popen([sys.executable, "-m", "bench.app_responsiveness", "--generate",
                            str(port), "--vehicles", str(SWARM), "--rate", "10",
                            "--seconds", "120"], cwd=REPO, stdout=subprocess.DEVNULL)
    try:
        yield port
    finally:
        gen.terminate()
        gen.wait(timeout=10)


@pytest.mark.timeout(90)
def test_a_hundred_vehicles_are_listed_live_and_keys_still_act(swarm_traffic):
    async def scenario():
        app = GroundStationApp(Session([f"udpin:127.0.0.1:{swarm_traffic}"], stream_rate=None))
        async with app.run_test(size=APP_SIZE) as pilot:
            table = app.screen.query_one(VehicleList)
            await wait_for(pilot, lambda: table.row_count == SWARM, 30, f"{SWARM} rows")
            await wait_for(pilot, lambda: len(app.fleet) == SWARM and not any(v.stale for v in app.fleet),
                           10, "every vehicle live")
            panel = app.screen.query_one(FlightPanel)
            for _ in range(5):
                before = app.selected
                await pilot.press("n")
                after = before % SWARM + 1
                await wait_for(pilot, lambda: app.selected == after, 5, "the next vehicle selected")
                await wait_for(pilot, lambda: panel.view is not None and panel.view.system_id == after,
                               5, f"the flight panel showing vehicle {after}")
            assert sorted(v.system_id for v in app.fleet) == list(range(1, SWARM + 1))
            assert not any(v.stale for v in app.fleet)
            await app.session.close()

    asyncio.run(scenario())


@pytest.mark.timeout(60)
def test_arm_all_and_mode_all_from_the_app():
    port = free_udp_port()
    vehicles = [FakeVehicle(("127.0.0.1", port), system_id=s).start() for s in (3, 4, 5, 6)]

    async def scenario():
        app = GroundStationApp(Session([f"udpin:127.0.0.1:{port}"], stream_rate=None))
        async with app.run_test(size=APP_SIZE) as pilot:
            await wait_for(pilot, lambda: len(app.fleet) == 4, 10, "four vehicles")
            await pilot.press("A")
            await wait_for(pilot, lambda: isinstance(app.screen, ConfirmScreen), 5, "the question")
            await click(pilot, "#confirm")
            report = await wait_for(pilot, lambda: app.last_report, 15, "the arm-all report")
            assert report.ok and report.text == "arm all: 4/4 ok"
            assert sorted(report.value.succeeded) == [3, 4, 5, 6]
            assert all(v.armed for v in vehicles)

            await pilot.press("M")
            await wait_for(pilot, lambda: isinstance(app.screen, ModeSelectScreen), 5, "modes")
            screen = app.screen
            assert "LOITER" in screen.names and "FBWA" not in screen.names  # all copters
            screen.dismiss("LOITER")
            await wait_for(pilot, lambda: app.last_report is not report and app.last_report, 15,
                           "the mode-all report")
            assert app.last_report.text == "mode LOITER all: 4/4 ok"
            assert all(v.mode_name() == "LOITER" for v in vehicles)
            await app.session.close()

    try:
        asyncio.run(scenario())
    finally:
        for v in vehicles:
            v.stop()
