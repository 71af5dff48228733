"""The app's Tune screen flies excitations on the real autopilot process (``--speedup 10``).

A helicopter takes off and hovers in LOITER (through the app's own session); from
the Tune screen an 8 s pitch-rate chirp is confirmed and started, the progress bar
follows the vehicle's clock and the panel reports "finished"; the log is downloaded
from the panel and carries that chirp (SIDS axis 8, 800 SIDD samples at 100 Hz).
A 60 s chirp is then aborted mid-run: the panel reports the vehicle's "aborted:
stopped by aux switch" and the helicopter is back in LOITER. The vehicle's own
STATUSTEXT is checked on the independent pymavlink monitor link. A plane gets the
plane's axes in the form.
"""

import asyncio

import pytest
from textual.widgets import Button, Input, Label, ProgressBar, Select

from gcs.app import GroundStationApp
from gcs.app.screens.confirm_arm import ConfirmScreen
from gcs.app.screens.tune import NOT_FLYING
from gcs.app.session import Session
from tests.autopilot.flight import sysid_reference as ref
from tests.gcs.app.conftest import APP_SIZE, wait_for
from tests.system.gcs.support import free_udp_port

pytestmark = pytest.mark.timeout(120)

RECORD_S = 8.0


def _text(widget):
    return str(widget.render())


def _fill(screen, **values):
    for name, text in values.items():
        screen.query_one(f"#exc-{name}", Input).value = text


def _press(screen, selector):
    """Press a button as a click does (its Pressed handler; nothing if disabled).

    Not `pilot.click`: that waits for the process to go idle around each mouse event,
    up to 1 s apiece on a busy machine while telemetry streams in, and the log to
    download grows by the second.
    """
    screen.query_one(selector, Button).press()


async def _start(pilot, app, screen):
    _press(screen, "#exc-start")
    await wait_for(pilot, lambda: isinstance(app.screen, ConfirmScreen)
                   and len(app.screen.query("#confirm")) == 1, 10, "the confirmation")
    assert "The aircraft will move" in _text(app.screen.query_one("#question", Label))
    _press(app.screen, "#confirm")
    await wait_for(pilot, lambda: screen.running, 10, "the run to start")


def _statustext(ap, prefix, since=0):
    return ap.monitor.wait_for("STATUSTEXT", lambda m: m.text.startswith(prefix), timeout=10.0,
                               since=since, what=f"STATUSTEXT {prefix!r}").text


@pytest.mark.timeout(90)
def test_tune_screen_runs_a_chirp_to_its_end_downloads_the_log_and_aborts_a_second(autopilot, tmp_path):
    port = free_udp_port()
    params = tmp_path / "vehicle.param"
    params.write_text("DISARM_DELAY 0\n")  # at 10x a landed heli would disarm before its takeoff
    ap = autopilot("heli", links=[f"udpout:127.0.0.1:{port}"], seed=3,
                   extra=["--log-dir", str(tmp_path / "onboard"), "--params", str(params)])
    session = Session([f"udpin:127.0.0.1:{port}"], stream_rate=2.0, tick=0.1)

    async def scenario():
        app = GroundStationApp(session)
        async with app.run_test(size=APP_SIZE) as pilot:
            await wait_for(pilot, lambda: app.selected_view() is not None
                           and app.selected_view().home is not None, 30, "the vehicle's home")
            # the form first: the on-board log to download grows from arming on
            await pilot.press("f4")
            await wait_for(pilot, lambda: app.current_mode == "tune", 5, "tune section")
            screen = app.screen
            bar = screen.query_one("#exc-progress", ProgressBar)
            status = screen.query_one("#exc-status", Label)
            screen.query_one("#exc-axis", Select).value = "pitch"
            await wait_for(pilot, lambda: _text(screen.query_one("#exc-unit", Label)) == "deg/s", 5,
                           "the rate unit")
            _fill(screen, magnitude="10", f_start="1", f_stop="3", duration=f"{RECORD_S:g}",
                  fade_in="1", fade_out="1")
            v = session.vehicle(app.selected)
            await v.set_mode("GUIDED")
            await v.arm()
            await v.takeoff(10.0, wait=True, timeout=60.0)
            await v.set_mode("LOITER")

            # 1: a chirp run to its end, the bar following the vehicle's clock
            mark = ap.monitor.mark()
            await _start(pilot, app, screen)
            seen = set()

            def done():
                seen.add(bar.progress)
                return not screen.running

            await wait_for(pilot, done, 30, "the end of the chirp")
            assert _text(status) == "excitation finished", _text(status)
            assert bar.total == RECORD_S and bar.progress == RECORD_S
            inside = sorted(p for p in seen if 0 < p < RECORD_S)
            assert len(inside) >= 2, seen  # it moved during the run, not only at the end
            assert screen.outcome.finished and screen.outcome.axis == 8
            assert RECORD_S - 0.5 <= screen.outcome.elapsed_s <= RECORD_S + 1.0  # vehicle seconds
            assert _statustext(ap, "SystemID Finished", mark)
            assert any(e.text == "excitation finished" for e in session.log)
            assert any(e.text == "SID_T_REC = 8" for e in session.log)  # echo-verified
            await wait_for(pilot, lambda: app.selected_view().mode == "LOITER", 10, "back in LOITER")

            # the log, from the panel: it carries this chirp
            download = screen.query_one("#exc-download", Button)
            assert not download.disabled
            screen.query_one("#exc-log-out", Input).value = str(tmp_path / "logs")
            _press(screen, "#exc-download")
            await wait_for(pilot, lambda: "saved to" in _text(status) or "refused" in _text(status)
                           or "failed" in _text(status), 60, "the log download")
            assert "CRC-32 verified" in _text(status), _text(status)
            path = tmp_path / "logs" / "sysid1-log0001.bin"
            assert str(path) in _text(status)
            (sids, sidd), = ref.sid_segments(path)
            assert sids.Ax == 8 and len(sidd) == 800

            # 2: a long chirp aborted mid-run
            _fill(screen, duration="60")
            mark = ap.monitor.mark()
            await _start(pilot, app, screen)
            await wait_for(pilot, lambda: bar.progress >= 2.0, 20, "2 s into the run")
            _press(screen, "#exc-abort")
            await wait_for(pilot, lambda: not screen.running, 20, "the end after the abort")
            assert _text(status) == "excitation aborted: stopped by aux switch", _text(status)
            assert not screen.outcome.finished and bar.progress < 60.0
            assert any("excitation abort accepted" in e.text for e in session.log)
            assert _statustext(ap, "SystemID aborted: stopped by aux switch", mark)
            await wait_for(pilot, lambda: app.selected_view().mode == "LOITER", 10, "back in LOITER")
            assert not screen.query_one("#exc-download", Button).disabled
        await session.close()

    try:
        asyncio.run(scenario())
    finally:
        for entry in session.log:  # shown with a failure
            print(f"{entry.source} {entry.severity} {entry.text}")


@pytest.mark.timeout(60)
def test_tune_screen_offers_a_plane_its_axes(autopilot):
    port = free_udp_port()
    autopilot("plane", links=[f"udpout:127.0.0.1:{port}"], seed=2)
    session = Session([f"udpin:127.0.0.1:{port}"], stream_rate=2.0, tick=0.1)

    async def scenario():
        app = GroundStationApp(session)
        async with app.run_test(size=APP_SIZE) as pilot:
            await wait_for(pilot, lambda: app.selected_view() is not None, 30, "the plane")
            await pilot.press("f4")
            await wait_for(pilot, lambda: app.current_mode == "tune", 5, "tune section")
            screen = app.screen
            axis = screen.query_one("#exc-axis", Select)
            await wait_for(pilot, lambda: not screen.heli and axis.value == "aileron", 10,
                           "the plane's axes")
            unit = screen.query_one("#exc-unit", Label)
            level = screen.query_one("#exc-level", Select)
            # the aileron at its default level, the mixer (it also offers angle and rate)
            assert _text(unit) == "-1..1" and level.value == "mixer" and not level.disabled
            assert screen.query_one("#exc-magnitude", Input).value == "0.05"
            axis.value = "altitude"
            await wait_for(pilot, lambda: _text(unit) == "m", 5, "the altitude unit")
            assert level.value == "altitude"
            _press(screen, "#exc-start")  # on the ground: refused before anything is sent
            error = screen.query_one("#exc-error", Label)
            await wait_for(pilot, lambda: NOT_FLYING in _text(error), 10, "not flying")
        await session.close()

    asyncio.run(scenario())
