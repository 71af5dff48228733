"""Parameter protocol, one message at a time with a fake clock."""

import math

import pytest

from autopilot.mavlink.param_server import ParamServer, Step
from autopilot.mavlink.wire import mavlink
from autopilot.params import ParamSpec, ParamStore, ParamType, param_group

from .helpers import FakeClock, Outbox, from_gcs, make_store

pytestmark = pytest.mark.timeout(120)

M = mavlink


@pytest.fixture
def rig():
    clock, out, texts = FakeClock(), Outbox(), []
    store = make_store(extra=20)
    server = ParamServer(store, out.append, clock, lambda sev, text: texts.append((sev, text)),
                         rate=100.0, burst=5)
    return server, store, clock, out, texts


def _set(server, name, value, ptype=M.MAV_PARAM_TYPE_REAL32):
    server.handle_param_set(from_gcs(M.MAVLink_param_set_message(1, 1, name.encode(), value, ptype)))


def test_request_list_streams_every_parameter_paced(rig):
    server, store, clock, out, _ = rig
    server.handle_param_request_list(from_gcs(M.MAVLink_param_request_list_message(1, 1)))
    assert len(out) == 5  # the first burst goes out at once
    server.update()
    assert len(out) == 5  # no time passed: no more tokens
    while server.stream.step is Step.STREAMING:
        clock.advance(0.01)  # 1 parameter per 10 ms at 100/s
        before = len(out)
        server.update()
        assert len(out) - before <= 5
    values = out.of("PARAM_VALUE")
    assert sorted(v.param_index for v in values) == list(range(len(store)))
    assert {v.param_count for v in values} == {len(store)}
    assert [v.param_id for v in values] == [s.name for s in store.specs]


def test_request_list_restarts_from_the_first_index(rig):
    server, store, clock, out, _ = rig
    request = from_gcs(M.MAVLink_param_request_list_message(1, 1))
    server.handle_param_request_list(request)
    server.handle_param_request_list(request)
    assert [v.param_index for v in out] == [0, 1, 2, 3, 4, 0, 1, 2, 3, 4]


def test_request_read_by_index_and_by_name(rig):
    server, store, _, out, _ = rig
    server.handle_param_request_read(from_gcs(M.MAVLink_param_request_read_message(1, 1, b"", 3)))
    server.handle_param_request_read(from_gcs(
        M.MAVLink_param_request_read_message(1, 1, b"TST_GAIN", -1)))
    assert [(v.param_id, v.param_index) for v in out] == [
        (store.specs[3].name, 3), ("TST_GAIN", store.index_of("TST_GAIN"))]


def test_unknown_read_gets_no_answer_as_ardupilot(rig):
    server, _, _, out, _ = rig
    server.handle_param_request_read(from_gcs(M.MAVLink_param_request_read_message(1, 1, b"", 999)))
    server.handle_param_request_read(from_gcs(M.MAVLink_param_request_read_message(1, 1, b"NOPE", -1)))
    assert out == []


def test_set_applies_and_echoes_the_new_value(rig):
    server, store, _, out, texts = rig
    _set(server, "TST_GAIN", 0.75)
    echo = out.last("PARAM_VALUE")
    assert (echo.param_id, echo.param_value, echo.param_type) == ("TST_GAIN", 0.75, M.MAV_PARAM_TYPE_REAL32)
    assert store["TST_GAIN"] == 0.75
    assert len(out) == 1 and texts == []  # one echo, not a second broadcast from the listener


def test_set_out_of_range_echoes_the_old_value_and_says_why(rig):
    server, store, _, out, texts = rig
    _set(server, "TST_GAIN", 3.0)
    assert out.last("PARAM_VALUE").param_value == 0.5
    assert store["TST_GAIN"] == 0.5
    assert "outside range" in texts[-1][1] and texts[-1][0] == M.MAV_SEVERITY_WARNING


def test_set_fraction_on_integer_parameter_is_refused(rig):
    server, store, _, out, texts = rig
    _set(server, "TST_COUNT", 2.5)
    assert out.last("PARAM_VALUE").param_value == 10.0
    assert "integer parameter" in texts[-1][1]


def test_set_value_outside_enumeration_is_refused(rig):
    server, store, _, out, texts = rig
    _set(server, "TST_MODE", 7)
    assert out.last("PARAM_VALUE").param_value == 1.0
    assert "not one of" in texts[-1][1]


def test_set_ignores_the_declared_type_as_ardupilot(rig):
    server, store, _, out, _ = rig
    _set(server, "TST_COUNT", 42, ptype=M.MAV_PARAM_TYPE_REAL32)  # what pymavlink sends
    echo = out.last("PARAM_VALUE")
    assert store["TST_COUNT"] == 42 and echo.param_type == M.MAV_PARAM_TYPE_INT16


def test_set_unknown_name_is_explained_not_echoed(rig):
    server, _, _, out, texts = rig
    _set(server, "NO_SUCH", 1.0)
    assert out == [] and "unknown parameter NO_SUCH" in texts[-1][1]


def test_set_nan_is_refused(rig):
    server, store, _, out, texts = rig
    _set(server, "TST_GAIN", math.nan)
    assert store["TST_GAIN"] == 0.5 and texts


def test_integers_travel_c_cast_with_their_type(rig):
    server, store, _, out, _ = rig
    msg = server.encode(store.index_of("TST_BIG"))
    assert (msg.param_value, msg.param_type) == (100000.0, M.MAV_PARAM_TYPE_INT32)
    msg = server.encode(store.index_of("TST_MODE"))
    assert (msg.param_value, msg.param_type) == (1.0, M.MAV_PARAM_TYPE_INT8)


def test_change_made_elsewhere_is_broadcast(rig):
    server, store, _, out, _ = rig
    store.set("TST_COUNT", 7, persist=False)
    assert out.last("PARAM_VALUE").param_value == 7.0


def test_accepted_set_is_persisted(tmp_path):
    path = tmp_path / "vehicle.param"
    store = ParamStore([param_group("TST_", ParamSpec("GAIN", 0.5, range=(0, 1)))], path=path)
    server = ParamServer(store, Outbox().append, FakeClock(), lambda *a: None)
    _set(server, "TST_GAIN", 0.25)
    assert "TST_GAIN,0.25" in path.read_text()


def test_sixteen_character_names_round_trip():
    store = ParamStore([[ParamSpec("ABCDEFGHIJKLMNOP", 1, type=ParamType.INT8)]])
    out = Outbox()
    server = ParamServer(store, out.append, FakeClock(), lambda *a: None)
    server.handle_param_request_read(from_gcs(
        M.MAVLink_param_request_read_message(1, 1, b"ABCDEFGHIJKLMNOP", -1)))
    assert from_gcs(out.last("PARAM_VALUE"), 1, 1).param_id == "ABCDEFGHIJKLMNOP"
