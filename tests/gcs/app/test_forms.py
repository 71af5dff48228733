"""Bad input in every form gives an inline error and changes nothing on the vehicle.

Each test records what the app's hub sends; a rejected field must send nothing, and
the vehicle's state (armed, mode, parameters, mission) must stay as it was.
"""

import asyncio

import pytest
from textual.widgets import Button, DataTable, Input, Label, ProgressBar, Select

from gcs.app import GroundStationApp
from gcs.app.screens.confirm_arm import ConfirmScreen
from gcs.app.screens.prompt import PromptScreen
from gcs.app.screens.tune import EXCITATION_FIELDS, NOT_AVAILABLE, NOT_FLYING
from gcs.app.widgets.mission_item_form import MissionItemForm
from gcs.app.widgets.param_table import ParamTable
from gcs.files.wpl import write_wpl
from gcs.link.codec import mavlink
from gcs.mission_item import MissionItem
from gcs.services.param import is_integer_type
from tests.gcs.app.conftest import APP_SIZE, click, wait_for

pytestmark = pytest.mark.timeout(120)

REL = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT


def record_sent(session):
    """Wrap the hub's send: returns the list of message types sent from now on."""
    sent = []
    hub = session.gs.hub
    original = hub.send

    def send(msg):
        if msg.get_type() != "HEARTBEAT":
            sent.append(msg)
        return original(msg)

    hub.send = send
    return sent


def kinds(sent):
    return [m.get_type() for m in sent]


def text_of(widget):
    return str(widget.render())


def unwritable(tmp_path, name):
    """Two paths no file can be written to: under a missing directory, under a file."""
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    return tmp_path / "no-such-dir" / name, a_file / name


async def path_refused(pilot, field, button, error, words, path):
    """Type `path`, press `button`: `words` and the path inline, the field marked."""
    field.value = str(path)
    await click(pilot, button)
    await wait_for(pilot, lambda: words in text_of(error), 5, f"{words!r} for {path}")
    assert str(path) in text_of(error) and field.has_class("-invalid")
    assert not path.exists()


async def started(pilot, app):
    await wait_for(pilot, lambda: app.selected_view() is not None
                   and app.selected_view().home is not None, 20, "the vehicle")
    return record_sent(app.session)


def run(app_session, body):
    async def scenario():
        app = GroundStationApp(app_session)
        async with app.run_test(size=APP_SIZE) as pilot:
            await body(app, pilot)
        await app_session.close()
    asyncio.run(scenario())


@pytest.mark.timeout(60)
def test_command_prompts_reject_bad_input_and_send_nothing(app_session):
    async def body(app, pilot):
        sent = await started(pilot, app)
        for key, bad_texts in (("t", ["abc", "-5", "0", "1e9", "", "nan"]),
                               ("g", ["1, 2", "91, 8.5, 10", "47, 200, 10", "a, b, c",
                                      "47.39, 8.54, 1e6"])):
            await pilot.press(key)
            await wait_for(pilot, lambda: isinstance(app.screen, PromptScreen), 5, "prompt")
            prompt = app.screen
            for text in bad_texts:
                prompt.query_one(Input).value = text
                await pilot.pause()
                await pilot.press("enter")
                await wait_for(pilot, lambda: text_of(prompt.query_one("#error", Label)), 5,
                               f"error for {text!r}")
                assert app.screen is prompt, text
                assert text_of(prompt.query_one("#error", Label)), text
                assert prompt.query_one(Input).has_class("-invalid")
            await pilot.press("escape")
            await wait_for(pilot, lambda: not isinstance(app.screen, PromptScreen), 5, "closed")
        # a cancelled confirmation sends nothing either
        for key in ("a", "l", "r"):
            await pilot.press(key)
            await wait_for(pilot, lambda: isinstance(app.screen, ConfirmScreen), 5, "confirm")
            await click(pilot, "#cancel")
            await wait_for(pilot, lambda: not isinstance(app.screen, ConfirmScreen), 5, "closed")
        await pilot.pause(0.3)
        assert [m for m in sent if m.get_type() in ("COMMAND_LONG", "COMMAND_INT")
                and m.command != mavlink.MAV_CMD_REQUEST_MESSAGE] == []
        view = app.selected_view()
        assert not view.armed and view.mode == "STABILIZE"
        assert any("cancelled" in e.text for e in app.session.log)

    run(app_session, body)


@pytest.mark.timeout(60)
def test_parameter_edit_rejects_bad_values_and_sets_good_ones(app_session):
    async def body(app, pilot):
        sent = await started(pilot, app)
        await pilot.press("f2")
        await wait_for(pilot, lambda: app.current_mode == "params", 5, "params section")
        screen = app.screen
        await click(pilot, "#param-download")
        bar = screen.query_one("#param-progress", ProgressBar)
        await wait_for(pilot, lambda: bar.percentage == 1.0, 30, "download 100 %")
        params = app.session.params(app.selected)
        table = screen.query_one(ParamTable)
        await wait_for(pilot, lambda: table.row_count == len(params), 5, "the table")
        # a plain ranged INT8 (enumerations such as AHRS_EKF_TYPE refuse value ± 1 on board)
        int8 = params["BATT_LOW_TIMER"]
        assert int8.type == mavlink.MAV_PARAM_TYPE_INT8
        real = next(p for p in params.values() if not is_integer_type(p.type))
        # search narrows the table
        screen.query_one("#param-search", Input).value = int8.name
        await wait_for(pilot, lambda: table.row_count >= 1 and all(
            int8.name in str(k.value) for k in table.rows), 5, "search result")
        del sent[:]
        for param, bad_texts in ((int8, ["abc", "1.5", "300", "-129", ""]),
                                 (real, ["x1", "1e40", "nan", "inf", ""])):
            screen.query_one("#param-search", Input).value = param.name
            await wait_for(pilot, lambda: param.name in [k.value for k in table.rows], 5, "row")
            table.move_cursor(row=table.get_row_index(param.name))
            await wait_for(pilot, lambda: screen.editing == param.name, 5, "editing")
            field = screen.query_one("#param-value", Input)
            for text in bad_texts:
                field.value = text
                await pilot.pause()
                assert not text_of(screen.query_one("#param-error", Label))
                await click(pilot, "#param-set")
                await wait_for(pilot, lambda: text_of(screen.query_one("#param-error", Label)),
                               5, f"inline error for {text!r}")
                assert field.has_class("-invalid"), text
                assert param.name in text_of(screen.query_one("#param-error", Label))
        await pilot.pause(0.3)
        assert "PARAM_SET" not in kinds(sent)
        vehicle = app.session.vehicle(app.selected)
        assert (await vehicle.params.read(int8.name)).value == int8.value
        # a good value is sent and confirmed, then restored
        field = screen.query_one("#param-value", Input)
        new = int8.value - 1 if int8.value > -128 else int8.value + 1
        screen.query_one("#param-search", Input).value = int8.name
        await wait_for(pilot, lambda: int8.name in [k.value for k in table.rows], 5, "row")
        table.move_cursor(row=table.get_row_index(int8.name))
        await wait_for(pilot, lambda: screen.editing == int8.name, 5, "editing")
        field.value = str(new)
        await click(pilot, "#param-set")
        await wait_for(pilot, lambda: app.session.params(app.selected)[int8.name].value == new,
                       10, "the new value confirmed")
        assert not field.has_class("-invalid")
        assert "PARAM_SET" in kinds(sent)
        assert (await vehicle.params.set(int8.name, int8.value)).value == int8.value

    run(app_session, body)


@pytest.mark.timeout(60)
def test_parameter_files_bad_and_good(app_session, tmp_path):
    async def body(app, pilot):
        await started(pilot, app)
        await pilot.press("f2")
        await wait_for(pilot, lambda: app.current_mode == "params", 5, "params section")
        screen = app.screen
        error = screen.query_one("#param-file-error", Label)
        path_field = screen.query_one("#param-file", Input)
        await click(pilot, "#param-download")
        bar = screen.query_one("#param-progress", ProgressBar)
        await wait_for(pilot, lambda: bar.percentage == 1.0, 30, "download 100 %")
        sent = record_sent(app.session)
        bad = tmp_path / "bad.param"
        bad.write_text("GOOD_ONE 1\nBROKEN abc\n")
        for path in (tmp_path / "missing.param", bad):
            path_field.value = str(path)
            for button in ("#param-load", "#param-diff"):
                await click(pilot, button)
                await pilot.pause()
                assert "cannot read parameters" in text_of(error), path
                assert path_field.has_class("-invalid")
        assert "line 2" in text_of(error)
        params = app.session.params(app.selected)
        name, p = next((n, p) for n, p in sorted(params.items()) if is_integer_type(p.type))
        good = tmp_path / "good.param"
        good.write_text(f"{name} {p.value + 1}\nNOT_A_PARAM 3\n")
        path_field.value = str(good)
        await click(pilot, "#param-load")
        await pilot.pause()
        assert "2 differences" in text_of(error) and "NOT_A_PARAM" in text_of(error)
        diff = screen.query_one("#param-diff-table", DataTable)
        assert diff.row_count == 2
        apply = screen.query_one("#param-apply", Button)
        assert not apply.disabled and "1 values" in str(apply.label)
        # saving writes the downloaded values
        out = tmp_path / "saved.param"
        path_field.value = str(out)
        await click(pilot, "#param-save")
        await pilot.pause()
        assert out.exists() and name in out.read_text()
        assert "PARAM_SET" not in kinds(sent)

    run(app_session, body)


@pytest.mark.timeout(60)
def test_mission_form_and_files_reject_bad_input(app_session, tmp_path):
    async def body(app, pilot):
        sent = await started(pilot, app)
        home = app.selected_view().home
        await pilot.press("f3")
        await wait_for(pilot, lambda: app.current_mode == "mission", 5, "mission section")
        screen = app.screen
        path_field = screen.query_one("#mission-path", Input)
        error = screen.query_one("#mission-file-error", Label)
        bad = tmp_path / "bad.waypoints"
        bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\tNOPE\t8.5\t488\t1\n")
        not_plan = tmp_path / "bad.plan"
        not_plan.write_text("{ not json")
        for path, words in ((tmp_path / "missing.plan", "missing.plan"), (bad, "line 2"),
                            (not_plan, "invalid JSON")):
            path_field.value = str(path)
            await click(pilot, "#mission-load")
            await pilot.pause()
            assert words in text_of(error), path
            assert path_field.has_class("-invalid")
        # upload with nothing loaded: inline error, nothing sent
        await click(pilot, "#mission-upload")
        await wait_for(pilot, lambda: "load a mission" in text_of(error), 5, "no-mission error")
        good = tmp_path / "good.waypoints"
        items = [MissionItem(frame=mavlink.MAV_FRAME_GLOBAL, x=home[0], y=home[1], z=home[2]),
                 MissionItem(frame=REL, x=home[0] + 0.0002, y=home[1], z=10.0)]
        write_wpl(good, items)
        path_field.value = str(good)
        await click(pilot, "#mission-load")
        await pilot.pause()
        assert text_of(error) == "" and not path_field.has_class("-invalid")
        table = screen.query_one("#mission-table", DataTable)
        table.move_cursor(row=1)
        form = screen.query_one(MissionItemForm)
        await wait_for(pilot, lambda: form.seq == 1, 5, "item 1 in the form")
        before = list(app.session.mission_items)
        for name, text in (("x", "123"), ("x", "abc"), ("y", "200"), ("param1", "1,5"),
                           ("param2", "abc"), ("param2", ""), ("param3", "1e999"),
                           ("param3", "-inf"), ("param4", "0x10"), ("param4", "1 2"),
                           ("command", "FROBNICATE"), ("frame", "999"), ("z", "")):
            form.load(app.session.mission_items[1])
            form.query_one(f"#item-{name}", Input).value = text
            await pilot.pause()
            await click(pilot, "#item-apply")
            await wait_for(pilot, lambda: text_of(form.query_one("#item-error", Label)), 5,
                           f"error for {name}")
            assert name in text_of(form.query_one("#item-error", Label)), (name, text)
            assert form.query_one(f"#item-{name}", Input).has_class("-invalid")
            assert app.session.mission_items == before
        # a good edit changes the local item only
        form.load(app.session.mission_items[1])
        form.query_one("#item-z", Input).value = "15"
        await pilot.pause()
        await click(pilot, "#item-apply")
        await wait_for(pilot, lambda: text_of(form.query_one("#item-error", Label)), 5, "ok")
        assert app.session.mission_items[1].z == 15.0
        assert "changed" in text_of(form.query_one("#item-error", Label))
        # saving where no file can be written: inline error, the field marked, no file
        for out in unwritable(tmp_path, "x.plan") + unwritable(tmp_path, "x.waypoints"):
            await path_refused(pilot, path_field, "#mission-save", error, "cannot save mission",
                               out)
        # saving as .plan and reading it back keeps the edit
        out = tmp_path / "edited.plan"
        path_field.value = str(out)
        await click(pilot, "#mission-save")
        await wait_for(pilot, lambda: out.exists(), 5, "the saved file")
        assert text_of(error) == "" and not path_field.has_class("-invalid")
        path_field.value = str(out)
        await click(pilot, "#mission-load")
        await pilot.pause()
        assert app.session.mission_items[1].z == 15.0 and len(app.session.mission_items) == 2
        assert not {"MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_CLEAR_ALL"} & set(kinds(sent))

    run(app_session, body)


@pytest.mark.timeout(60)
def test_tuning_forms_validate_and_refuse_a_landed_vehicle(app_session, tmp_path):
    async def body(app, pilot):
        sent = await started(pilot, app)
        await pilot.press("f4")
        await wait_for(pilot, lambda: app.current_mode == "tune", 5, "tune section")
        screen = app.screen
        error = screen.query_one("#exc-error", Label)
        unit = screen.query_one("#exc-unit", Label)
        good = {name: default for name, _, default in EXCITATION_FIELDS}
        assert text_of(unit) == "deg/s"  # heli roll at rate level
        for name, text, words in (
                ("magnitude", "x", "magnitude: 'x' is not a number"),
                ("magnitude", "0", "magnitude (SID_MAGNITUDE) must be positive"),
                ("f_start", "-1", "f_start (SID_F_START_HZ) must be positive"),
                ("f_stop", "0.1", "must be below f_stop (SID_F_STOP_HZ) 0.1"),
                ("duration", "abc", "duration: 'abc' is not a number"),
                ("duration", "3", "duration (SID_T_REC) 3 s must exceed the 4 s dwell"),
                ("fade_in", "-1", "fade_in (SID_T_FADE_IN) must not be negative"),
                ("fade_in", "29", "exceed duration (SID_T_REC) 30 s"),
                ("fade_out", "1e999", "fade_out: '1e999' is not a finite number")):
            screen.query_one(f"#exc-{name}", Input).value = text
            await pilot.pause()
            await click(pilot, "#exc-start")
            await wait_for(pilot, lambda: words in text_of(error), 5, f"error for {name}={text}")
            assert screen.query_one(f"#exc-{name}", Input).has_class("-invalid"), (name, text)
            screen.query_one(f"#exc-{name}", Input).value = good[name]
        # the collective is mixer-only: no input level, magnitude a fraction of travel
        screen.query_one("#exc-axis", Select).value = "collective"
        await wait_for(pilot, lambda: text_of(unit) == "-1..1", 5, "the mixer unit")
        level = screen.query_one("#exc-level", Select)
        assert level.disabled and level.value == "mixer"
        assert screen.query_one("#exc-magnitude", Input).value == "0.05"  # the unit's default
        screen.query_one("#exc-magnitude", Input).value = "2"
        await click(pilot, "#exc-start")
        await wait_for(pilot, lambda: "beyond 1" in text_of(error), 5, "mixer magnitude error")
        assert "SID_AXIS 13" in text_of(error)
        screen.query_one("#exc-axis", Select).value = "pitch"
        await wait_for(pilot, lambda: not level.disabled, 5, "levels for pitch")
        level.value = "angle"
        await wait_for(pilot, lambda: text_of(unit) == "deg", 5, "the angle unit")
        screen.query_one("#exc-magnitude", Input).value = "5"
        assert "PARAM_SET" not in kinds(sent)
        # a valid form on a landed vehicle (it has SID_* parameters): refused, nothing sent
        await click(pilot, "#exc-start")
        await wait_for(pilot, lambda: NOT_FLYING in text_of(error), 10, "not flying")
        assert NOT_AVAILABLE not in text_of(error)
        assert any(NOT_FLYING in e.text for e in app.session.log)
        assert not isinstance(app.screen, ConfirmScreen)
        # the log destination is checked before anything is downloaded
        a_file = unwritable(tmp_path, "x")[1].parent
        log_out = screen.query_one("#exc-log-out", Input)
        log_error = screen.query_one("#exc-log-error", Label)
        for bad in (a_file / "logs", a_file / "sub" / "x.bin"):
            log_out.value = str(bad)
            log_out.focus()
            await pilot.press("enter")
            await wait_for(pilot, lambda: f"{a_file} is not a directory" in text_of(log_error), 5,
                           f"error for {bad}")
            assert log_out.has_class("-invalid")
        # Download is enabled after an excitation run (here: as if one had ended); a bad
        # destination refuses the download before any LOG_REQUEST is sent
        download = screen.query_one("#exc-download", Button)
        download.disabled = False
        log_out.value = str(a_file / "logs")
        await click(pilot, "#exc-download")
        await wait_for(pilot, lambda: "is not a directory" in text_of(log_error), 5,
                       "download refused")
        assert log_out.has_class("-invalid")
        log_out.value = str(tmp_path / "new" / "logs")  # created when saved: accepted
        await pilot.pause()
        assert not log_out.has_class("-invalid") and text_of(log_error) == ""
        log_out.focus()
        await pilot.press("enter")
        await pilot.pause()
        assert not log_out.has_class("-invalid") and text_of(log_error) == ""
        download.disabled = True
        gains_error = screen.query_one("#gains-error", Label)
        screen.query_one("#gains-file", Input).value = str(tmp_path / "nope.param")
        await click(pilot, "#gains-load")
        await wait_for(pilot, lambda: "cannot read parameters" in text_of(gains_error), 5,
                       "gains file error")
        assert screen.query_one("#gains-upload", Button).disabled
        assert screen.query_one("#gains-file", Input).has_class("-invalid")
        assert "PARAM_SET" not in kinds(sent)
        assert not [k for k in kinds(sent) if k.startswith("LOG_REQUEST")]
        assert [m for m in sent if m.get_type() == "COMMAND_LONG"
                and m.command != mavlink.MAV_CMD_REQUEST_MESSAGE] == []

    run(app_session, body)


@pytest.mark.timeout(60)
def test_tlog_recording_and_replay(app_session, tmp_path):
    async def body(app, pilot):
        await started(pilot, app)
        await pilot.press("f5")
        await wait_for(pilot, lambda: app.current_mode == "logs", 5, "logs section")
        screen = app.screen
        status = screen.query_one("#tlog-status", Label)
        tlog_path = screen.query_one("#tlog-path", Input)
        tlog_error = screen.query_one("#tlog-error", Label)
        # a directory that does not exist, a "directory" that is a file: inline errors
        for bad in unwritable(tmp_path, "x.tlog"):
            await path_refused(pilot, tlog_path, "#tlog-record", tlog_error, "cannot record", bad)
            assert app.session.recording is None and "not recording" in text_of(status)
        tlog_path.value = str(tmp_path)
        await pilot.pause()
        assert text_of(tlog_error) == "" and not tlog_path.has_class("-invalid")
        await click(pilot, "#tlog-record")
        await wait_for(pilot, lambda: ".tlog" in text_of(status) and "KiB" in text_of(status)
                       and not text_of(status).endswith("(0.0 KiB)"), 10, "file and size")
        path = app.session.recording
        await click(pilot, "#tlog-record")
        await wait_for(pilot, lambda: "not recording" in text_of(status), 5, "stopped")
        assert path.stat().st_size > 0
        error = screen.query_one("#replay-error", Label)
        junk = tmp_path / "junk.tlog"
        junk.write_bytes(b"\x00" * 8 + b"\x42" * 40)
        for replay, speed, words in ((junk, "1", "not a MAVLink start byte"),
                                     (tmp_path / "none.tlog", "1", "cannot replay"),
                                     (path, "fast", "speed")):
            screen.query_one("#replay-path", Input).value = str(replay)
            screen.query_one("#replay-speed", Input).value = speed
            await click(pilot, "#replay-start")
            await wait_for(pilot, lambda: words in text_of(error), 5, f"error for {replay}")
            wrong = "#replay-speed" if speed == "fast" else "#replay-path"
            assert screen.query_one(wrong, Input).has_class("-invalid"), replay
        screen.query_one("#replay-speed", Input).value = "5"
        await click(pilot, "#replay-start")
        await wait_for(pilot, lambda: any("replaying" in e.text for e in app.session.log), 15,
                       "replay started")

    run(app_session, body)
