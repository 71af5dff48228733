"""Fuzzing every file reader: .tlog, .bin, .ulg, CSV, .plan, QGC WPL, .param, model JSON.

Each reader gets valid files cut short, bit-flipped, overwritten and spliced, and pure
random bytes. The only error allowed out is the ground station's `GcsError` family
(`FileFormatError`: one line naming the file and place), never a traceback-worthy
``struct.error``, ``IndexError``, ``KeyError``, ``UnicodeDecodeError`` or the like.
There are no scenario files in the project to fuzz.
"""

import json
import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gcs.errors import GcsError
from gcs.files import read_mission_file
from gcs.files.param_file import format_param_text, read_param_file
from gcs.files.plan import Plan, format_plan
from gcs.files.tlog import read_tlog
from gcs.files.wpl import format_wpl
from gcs.ident.model_file import ModelFile, TransferFunctionEntry, read_model
from gcs.logs.readers import read_log
from gcs.mission_item import MissionItem
from tests.gcs.logs.fixtures import write_tlog, write_ulog

pytestmark = pytest.mark.timeout(120)

SETTINGS = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.function_scoped_fixture])


class _Seeds(dict):
    """The seed files by kind (a short repr: hypothesis prints the arguments of a failure)."""

    def __repr__(self):
        return "<seed files>"


@pytest.fixture(scope="module")
def seeds(tmp_path_factory):
    """One valid file of each kind (a real on-board log from a short simulated flight)."""
    from autopilot.runner import Runner, RunnerConfig

    d = tmp_path_factory.mktemp("seeds")
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, log_dir=str(d / "logs")))
    fc = runner.flight
    runner.run_until(lambda r: fc.nav.health.ok and fc.home_set, timeout=10.0)
    fc.set_mode(4)
    fc.arm()
    runner.run_for(1.5)
    runner.close()
    bin_file = next((d / "logs").glob("*.BIN"))
    tlog = d / "a.tlog"
    write_tlog(tlog, [(1.7e9 + 0.1 * k, lambda mav, k=k: mav.attitude_encode(100 * k, 0.1, 0.2, 0.3, 0, 0, 0))
                      for k in range(30)])
    ulg = d / "a.ulg"
    write_ulog(ulg, "vehicle_angular_velocity", ["xyz[0]", "xyz[1]"], [(10_000 * k, 0.01 * k, -0.5)
                                                                       for k in range(50)])
    items = [MissionItem(frame=0, command=16, x=47.39, y=8.54, z=488.0)] + [
        MissionItem(frame=3, command=16, x=47.39 + 1e-4 * k, y=8.54, z=10.0 + k) for k in range(5)]
    texts = {
        "a.csv": "time[ms],p[deg/s],u[]\n" + "".join(f"{10 * k},{k},0.5\n" for k in range(30)),
        "a.plan": format_plan(Plan(items=items[1:], home=(47.39, 8.54, 488.0))),
        "a.waypoints": format_wpl(items),
        "a.param": format_param_text({"ATC_RAT_RLL_P": 0.1, "SYSID_THISMAV": 1, "FENCE_ENABLE": 1}),
        "a.json": json.dumps(ModelFile(inputs=["u"], outputs=["y"], transfer_functions=[
            TransferFunctionEntry("u", "y", [1.0], [1.0, 2.0])]).to_dict()),
    }
    for name, text in texts.items():
        (d / name).write_text(text)
    return _Seeds({"bin": bin_file.read_bytes(), "tlog": tlog.read_bytes(), "ulg": ulg.read_bytes(),
                   **{name.split(".")[1]: (d / name).read_bytes() for name in texts}})


READERS = {
    "bin": lambda p: read_log(p),
    "tlog": lambda p: (read_log(p), read_tlog(p)),
    "ulg": lambda p: read_log(p),
    "csv": lambda p: read_log(p),
    "plan": read_mission_file,
    "waypoints": read_mission_file,
    "param": read_param_file,
    "json": read_model,
}


def _mutate_file(data, rng):
    b = bytearray(data)
    for _ in range(rng.randint(1, 6)):
        kind = rng.randrange(5)
        if kind == 0 and b:
            b = b[:rng.randrange(len(b))]                         # cut short (a crash)
        elif kind == 1 and b:
            i = rng.randrange(len(b))
            b[i] ^= 1 << rng.randrange(8)
        elif kind == 2 and b:
            i = rng.randrange(len(b))
            b[i:i + 8] = rng.randbytes(min(8, len(b) - i))
        elif kind == 3:
            i = rng.randrange(len(b) + 1)
            b[i:i] = rng.randbytes(rng.randint(1, 16))
        elif b:
            i, j = sorted(rng.randrange(len(b)) for _ in range(2))
            b[i:j] = b''                                          # a lost block
    return bytes(b)


def _read(kind, data, tmp_path):
    """``"read"`` or ``"refused"`` (a one-line GcsError); anything else raised fails the test."""
    path = tmp_path / f"fuzz.{kind}"
    path.write_bytes(data)
    try:
        READERS[kind](path)
    except GcsError as exc:
        # a clear, one-line refusal is the right answer to a broken file
        assert str(exc) and "\n" not in str(exc)
        return "refused"
    return "read"


@pytest.mark.parametrize("kind", sorted(READERS))
@SETTINGS
@given(seed=st.integers(0, 2 ** 32 - 1))
def test_reader_survives_mutated_files(kind, seed, seeds, tmp_path):
    assert _read(kind, _mutate_file(seeds[kind], random.Random(seed)), tmp_path) in ("read", "refused")


@pytest.mark.parametrize("kind", sorted(READERS))
@SETTINGS
@given(data=st.binary(max_size=2000))
def test_reader_survives_random_bytes(kind, data, tmp_path):
    assert _read(kind, data, tmp_path) in ("read", "refused")


@pytest.mark.parametrize("kind", ["plan", "json"])
@SETTINGS
@given(value=st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
                          lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=10), c,
                                                                                max_size=5),
                          max_leaves=30))
def test_json_readers_survive_any_json(kind, value, seeds, tmp_path):
    """Valid JSON of the wrong shape, and the seed with one value replaced."""
    assert _read(kind, json.dumps(value).encode(), tmp_path) in ("read", "refused")
    doc = json.loads(seeds[kind])
    key = sorted(doc)[len(str(value)) % len(doc)]
    doc[key] = value
    assert _read(kind, json.dumps(doc).encode(), tmp_path) in ("read", "refused")


def test_truncated_logs_keep_every_complete_record(seeds, tmp_path):
    """A log cut anywhere (a crash) reads up to its last complete record."""
    from gcs.files.tlog import iter_tlog_packets

    full = tmp_path / "full.tlog"
    full.write_bytes(seeds["tlog"])
    records = list(iter_tlog_packets(full))
    for cut in range(0, len(seeds["tlog"]), 7):
        p = tmp_path / "cut.tlog"
        p.write_bytes(seeds["tlog"][:cut])
        got = list(iter_tlog_packets(p))
        assert got == records[:len(got)] and len(got) >= len(records) * cut // len(seeds["tlog"]) - 1
