"""The app flies a real autopilot: connect, mode, arm (confirmed), take off, upload a
mission from a file with a progress bar reaching 100 %, fly it, land; then link loss
and recovery show within 2 s. Assertions read what the widgets show.
"""

import asyncio
import math
import time

import pytest
from textual.widgets import Input, Label, OptionList, ProgressBar

from gcs.app import GroundStationApp
from gcs.app.capture import screen_text
from gcs.app.screens.confirm_arm import ConfirmScreen
from gcs.app.screens.mode_select import ModeSelectScreen
from gcs.app.screens.prompt import PromptScreen
from gcs.app.widgets.flight_panel import FlightPanel
from gcs.app.widgets.map_view import MapView
from gcs.app.widgets.mission_table import MissionTable
from gcs.app.widgets.vehicle_list import VehicleList
from gcs.files.wpl import write_wpl
from gcs.link.codec import mavlink
from gcs.mission_item import MissionItem
from tests.gcs.app.conftest import APP_SIZE, click, wait_for

pytestmark = pytest.mark.timeout(120)

REL = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT


def offset(home, north, east):
    """(lat, lon) `north`/`east` metres from `home`."""
    return (home[0] + north / 111318.8,
            home[1] + east / (111318.8 * math.cos(math.radians(home[0]))))


def small_mission(home):
    """Home, two waypoints, land at the second."""
    a, b = offset(home, 20, 0), offset(home, 20, 20)
    return [MissionItem(frame=mavlink.MAV_FRAME_GLOBAL, x=home[0], y=home[1], z=home[2]),
            MissionItem(frame=REL, x=a[0], y=a[1], z=10.0),
            MissionItem(frame=REL, x=b[0], y=b[1], z=10.0),
            MissionItem(frame=REL, command=mavlink.MAV_CMD_NAV_LAND, x=b[0], y=b[1], z=0.0)]


def row_text(table, key):
    """The cells of one DataTable row joined, as plain text."""
    return " ".join(str(getattr(c, "plain", c)) for c in table.get_row(key))


async def confirm(pilot, app):
    await wait_for(pilot, lambda: isinstance(app.screen, ConfirmScreen), 5, "the confirmation")
    await click(pilot, "#confirm")


async def until_report(pilot, app, previous, timeout, what):
    """The next report after `previous`."""
    return await wait_for(pilot, lambda: app.last_report is not previous and app.last_report,
                          timeout, what)


def run(coro):
    return asyncio.run(coro)


@pytest.mark.timeout(150)
def test_fly_a_mission_from_the_app(app_session, autopilot, tmp_path):
    async def scenario():
        app = GroundStationApp(app_session)
        async with app.run_test(size=APP_SIZE) as pilot:
            # connects and shows the vehicle
            table = app.screen.query_one(VehicleList)
            await wait_for(pilot, lambda: table.row_count == 1, 20, "the vehicle in the list")
            await wait_for(pilot, lambda: app.selected_view() and app.selected_view().home, 20,
                           "home position")
            assert "copter" in row_text(table, "1") and "ok" in row_text(table, "1")
            panel = app.screen.query_one(FlightPanel)
            await wait_for(pilot, lambda: "STABILIZE" in screen_text(app), 5, "mode shown")
            assert not panel.has_class("-stale")
            home = app.selected_view().home

            # mode by name through the mode dialog
            await pilot.press("m")
            await wait_for(pilot, lambda: isinstance(app.screen, ModeSelectScreen), 5, "modes")
            options = app.screen.query_one(OptionList)
            options.highlighted = app.screen.names.index("GUIDED")
            await pilot.press("enter")
            await wait_for(pilot, lambda: app.selected_view().mode == "GUIDED", 10, "GUIDED")
            await wait_for(pilot, lambda: "GUIDED" in row_text(table, "1"), 3, "GUIDED listed")

            # arm, confirming the modal (the vehicle may still be running pre-arm checks)
            deadline = time.monotonic() + 40
            while not app.selected_view().armed:
                before = app.last_report
                await pilot.press("a")
                await confirm(pilot, app)
                report = await until_report(pilot, app, before, 15, "the arm result")
                if not report.ok:
                    assert time.monotonic() < deadline, report.text
                    await pilot.pause(1.0)
            await wait_for(pilot, lambda: "ARMED" in row_text(table, "1"), 3, "ARMED listed")
            messages = app.screen.query_one("#messages")
            await wait_for(pilot, lambda: any("arm: accepted" in t for t in messages.lines_text),
                           3, "the arm ACK in the messages panel")

            # take off with the altitude prompt
            await pilot.press("t")
            await wait_for(pilot, lambda: isinstance(app.screen, PromptScreen), 5, "prompt")
            app.screen.query_one(Input).value = "8"
            await pilot.press("enter")
            await wait_for(pilot, lambda: (app.selected_view().altitude_relative or 0) > 6.5,
                           40, "climb to 8 m")

            # upload a mission from a file: table, progress bar to 100 %
            path = tmp_path / "small.waypoints"
            items = small_mission(home)
            write_wpl(path, items)
            await pilot.press("f3")
            await wait_for(pilot, lambda: app.current_mode == "mission", 5, "mission section")
            screen = app.screen
            screen.query_one("#mission-path", Input).value = str(path)
            await click(pilot, "#mission-load")
            mission_table = screen.query_one(MissionTable)
            await wait_for(pilot, lambda: mission_table.row_count == len(items), 5, "items")
            bar = screen.query_one("#mission-progress", ProgressBar)
            await click(pilot, "#mission-upload")
            await wait_for(pilot, lambda: bar.percentage == 1.0, 20, "upload progress 100 %")
            transfer = screen.query_one("#mission-transfer", Label)
            await wait_for(pilot, lambda: "uploaded 4 items" in str(transfer.render()), 10,
                           "upload result")

            # fly it: progress shows in the mission section and on the map
            await pilot.press("s")
            await wait_for(pilot, lambda: app.selected_view().mode == "AUTO", 10, "AUTO")
            status = screen.query_one("#mission-status", Label)
            await wait_for(pilot, lambda: "item 2/" in str(status.render())
                           or "item 3/" in str(status.render()), 60, "mission progress")
            await wait_for(pilot, lambda: "▶" in row_text(mission_table, "2")
                           or "▶" in row_text(mission_table, "3"), 5, "current item marked")
            # and it lands at the end (LAND item): disarmed on the ground, not in the air
            landed = await wait_for(pilot, lambda: not app.selected_view().armed
                                    and app.selected_view(), 90, "landed, disarmed")
            assert landed.altitude_relative is not None, landed
            assert abs(landed.altitude_relative) < 0.5, landed.altitude_relative
            on_ground = mavlink.MAV_LANDED_STATE_ON_GROUND
            # EXTENDED_SYS_STATE and HEARTBEAT are separate messages: allow one period
            await wait_for(pilot, lambda: app.selected_view().landed_state == on_ground, 2,
                           f"landed state ON_GROUND (was {landed.landed_state})")
            assert abs(app.selected_view().altitude_relative) < 0.5
            await pilot.press("f1")
            await wait_for(pilot, lambda: app.current_mode == "fly", 5, "fly section")
            # the map repaints every 0.5 s: home and the flown track on it
            map_view = app.screen.query_one(MapView)

            def home_and_track():
                rows = map_view.text_rows()
                return any("H" in r for r in rows) and any("·" in r for r in rows)

            assert await wait_for(pilot, home_and_track, 5, "home and track on the map")
            text = screen_text(app)
            assert "disarmed" in text and "sys 1 live" in text
            (tmp_path / "after_flight.svg").write_text(app.export_screenshot())
        await app_session.close()

    run(scenario())


@pytest.mark.timeout(60)
def test_link_loss_and_recovery_show_within_two_seconds(app_session, autopilot):
    async def scenario():
        app = GroundStationApp(app_session)
        async with app.run_test(size=APP_SIZE) as pilot:
            panel = app.screen.query_one(FlightPanel)
            table = app.screen.query_one(VehicleList)
            await wait_for(pilot, lambda: panel.view is not None and not panel.view.stale, 20,
                           "a live vehicle")
            autopilot.pause()
            try:
                t0 = time.monotonic()
                await wait_for(pilot, lambda: panel.has_class("-stale"), 5, "stale marking")
                assert time.monotonic() - t0 < 2.0
                await wait_for(pilot, lambda: "STALE" in row_text(table, "1"), 1, "STALE listed")
                assert "STALE" in panel.border_title
            finally:
                autopilot.resume()
            t1 = time.monotonic()
            await wait_for(pilot, lambda: not panel.has_class("-stale"), 5, "recovery")
            assert time.monotonic() - t1 < 2.0
            await wait_for(pilot, lambda: "ok" in row_text(table, "1"), 1, "ok listed")
        await app_session.close()

    run(scenario())
