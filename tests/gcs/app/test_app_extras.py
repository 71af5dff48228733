"""Help screen, command palette entries, text capture and the headless demo."""

import asyncio
import json

import pytest

from gcs.app import GroundStationApp
from gcs.app.capture import screen_text
from gcs.app.headless import run_demo
from gcs.app.screens.help import HelpScreen
from tests.gcs.app.conftest import APP_SIZE, wait_for

# every test, including those without their own marker (closer markers win)
pytestmark = pytest.mark.timeout(90)


@pytest.mark.timeout(60)
def test_help_palette_and_text_capture(app_session):
    async def scenario():
        app = GroundStationApp(app_session)
        async with app.run_test(size=APP_SIZE) as pilot:
            await wait_for(pilot, lambda: app.selected_view() is not None, 20, "the vehicle")
            await pilot.press("question_mark")
            await wait_for(pilot, lambda: isinstance(app.screen, HelpScreen), 5, "help")
            text = screen_text(app)
            assert "keys" in text and "takeoff" in text and "RTL" in text
            await pilot.press("escape")
            await wait_for(pilot, lambda: not isinstance(app.screen, HelpScreen), 5, "closed")
            titles = [c.title for c in app.get_system_commands(app.screen)]
            for wanted in ("Arm", "Land", "Return to launch", "Go to", "Mission start",
                           "Mode GUIDED", "Show params"):
                assert wanted in titles
            capture = screen_text(app)
            assert "skyloop ground station" in capture and "sys 1" in capture
            assert len(capture.splitlines()) == APP_SIZE[1]
            assert app.export_screenshot().startswith("<svg")
        await app_session.close()

    asyncio.run(scenario())


@pytest.mark.timeout(90)
def test_headless_demo_flies_and_summarises(autopilot, tmp_path, capsys):
    shot = tmp_path / "shot.txt"
    summary = asyncio.run(run_demo([f"udpin:127.0.0.1:{autopilot.port}"], side=15.0,
                                   timeout=75, screenshot=str(shot)))
    assert summary["ok"], summary
    assert summary["reached"][-1] == summary["items"]
    assert summary["max_altitude_m"] > 8
    assert "AUTO" in shot.read_text()
    json.dumps(summary)


def test_cli_app_rejects_a_bad_connection_string_before_opening(capsys):
    from gcs.cli import main
    assert main(["app", "--connect", "carrier-pigeon"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gcs: error: bad connection string") and "Traceback" not in err
