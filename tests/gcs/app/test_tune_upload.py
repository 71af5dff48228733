"""The Tune screen commits a state-space controller as ``gcs tune upload`` does.

Against a real plane autopilot subprocess (its ``SSC_*`` slot): a controller file
written by `gcs.synth.export` is checked, diffed against a fresh parameter download,
and after confirmation staged with echo verification, committed, and ``SSC_ACTIVE``
read back (shown on screen, the vehicle's STATUSTEXT in the messages). An unstable
controller is refused by the vehicle with its reason shown, and what flies does not
change; a hand-edited file is refused before anything is sent.
"""

import asyncio
import re

import numpy as np
import pytest
from textual.widgets import Button, DataTable, Input, Label, ProgressBar

from gcs.app import GroundStationApp
from gcs.app.screens.confirm_arm import ConfirmScreen
from gcs.app.session import Session
from tests.gcs.app.conftest import APP_SIZE, AutopilotProcess, click, free_udp_port, wait_for

pytestmark = pytest.mark.timeout(120)


@pytest.fixture(scope="module")
def plane(tmp_path_factory):
    """One real plane autopilot (on the ground) for the module."""
    ap = AutopilotProcess(free_udp_port(), frame="plane", workdir=tmp_path_factory.mktemp("plane"))
    yield ap
    ap.stop()
    assert "Traceback" not in ap.stderr(), ap.stderr()


def write_controller(path, A, B, C, D):
    """A controller file as ``gcs synth`` exports it (no gate: unstable ones on purpose)."""
    import control as ct

    from gcs.synth.export import controller_params, format_params

    params = controller_params(ct.ss(A, B, C, D, 0.01), -0.26, 0.26)
    path.write_text(format_params(params))
    return params


def text_of(widget):
    return str(widget.render())


def param_sets(session):
    """Record the PARAM_SETs the app's hub sends from now on."""
    sent = []
    hub = session.gs.hub
    original = hub.send

    def send(msg):
        if msg.get_type() == "PARAM_SET":
            sent.append(msg.param_id)
        return original(msg)

    hub.send = send
    return sent


def test_controller_is_committed_and_an_unstable_one_refused(plane, tmp_path):
    stable = tmp_path / "stable.param"
    good = write_controller(stable, [[0.9, 0.0], [0.0, 0.8]], [[0.01], [0.02]], [[0.1, 0.1]],
                            [[0.01]])
    crc = int(np.float32(good["SSC_CRC"]))
    unstable = tmp_path / "unstable.param"
    write_controller(unstable, [[1.002, 0.0], [0.0, 0.9]], [[0.01], [0.01]], [[0.1, 0.1]], [[0.01]])
    edited = tmp_path / "edited.param"
    edited.write_text(re.sub(r"(?m)^SSC_UMAX,.*$", "SSC_UMAX,0.25", stable.read_text()))
    session = Session([f"udpin:127.0.0.1:{plane.port}"], stream_rate=2.0, tick=0.1)

    async def scenario():
        app = GroundStationApp(session)
        async with app.run_test(size=APP_SIZE) as pilot:
            await wait_for(pilot, lambda: app.selected_view() is not None, 20, "the plane")
            assert not app.selected_view().is_copter
            await pilot.press("f4")
            await wait_for(pilot, lambda: app.current_mode == "tune", 5, "tune section")
            screen = app.screen
            field = screen.query_one("#gains-file", Input)
            error = screen.query_one("#gains-error", Label)
            status = screen.query_one("#gains-status", Label)
            upload = screen.query_one("#gains-upload", Button)
            table = screen.query_one("#gains-table", DataTable)
            messages = screen.query_one("#tune-messages")
            sent = param_sets(session)

            # a hand-edited file: refused inline by gcs tune upload's checks, nothing sent
            field.value = str(edited)
            await click(pilot, "#gains-load")
            await wait_for(pilot, lambda: "edited or truncated" in text_of(error), 10, "CRC check")
            assert field.has_class("-invalid") and upload.disabled and sent == []

            async def load_and_commit(path):
                field.value = str(path)
                await click(pilot, "#gains-load")
                await wait_for(pilot, lambda: "flying now SSC_ACTIVE" in text_of(status), 30,
                               "the diff against the vehicle")
                assert not field.has_class("-invalid") and not upload.disabled
                assert "SSC_A00" in [k.value for k in table.rows]
                assert screen.query_one("#gains-progress", ProgressBar).percentage == 1.0
                await click(pilot, "#gains-upload")
                await wait_for(pilot, lambda: isinstance(app.screen, ConfirmScreen), 5, "confirm")
                assert "CRC" in str(app.screen.query_one("#question").render())
                await click(pilot, "#confirm")
                await wait_for(pilot, lambda: "committed:" in text_of(status)
                               or text_of(error), 30, "the vehicle's answer")

            # a stable controller: staged, committed, SSC_ACTIVE read back = the CRC
            await load_and_commit(stable)
            assert f"committed: SSC_ACTIVE = {crc}" in text_of(status), text_of(error)
            assert text_of(error) == ""
            assert "SSC_COMMIT" in sent and "SSC_A00" in sent
            await wait_for(pilot, lambda: any(re.match(r"SSC: controller committed \(order 2",
                                                       line) for line in messages.lines_text),
                           5, "the vehicle's STATUSTEXT in the messages")
            vehicle = session.vehicle(app.selected)
            assert np.float32((await vehicle.params.read("SSC_ACTIVE")).value) == np.float32(crc)
            assert upload.disabled  # load again to diff again

            # unstable A: staged, but the vehicle refuses the commit with its reason
            await load_and_commit(unstable)
            assert "SSC: unstable controller (max |eig(A)| = 1.002" in text_of(error)
            assert f"SSC_ACTIVE = {crc}" in text_of(error)  # what flies is unchanged
            assert "committed:" not in text_of(status)
            assert any("controller upload refused" in e.text for e in session.log)
            assert np.float32((await vehicle.params.read("SSC_ACTIVE")).value) == np.float32(crc)
        await session.close()

    asyncio.run(scenario())
