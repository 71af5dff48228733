"""Parameter download from the real autopilot is complete and exact, for heli and plane.

What the ground station downloads is checked against two sources with no ``gcs`` code
in them: the vehicle's own answers to PARAM_REQUEST_READ (by name and by index, read by
a plain pymavlink monitor) and the ``--params`` file the autopilot rewrites atomically
after a set. Count, names, types and values (at float32, what MAVLink carries) match.
"""

import math
from pathlib import Path

import pytest

from gcs.link.codec import mavlink
from tests.system.gcs.support import f32, wait_until


def read_param_file(path):
    values = {}
    for line in Path(path).read_text().splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            name, value = line.replace(",", " ").split()[:2]
            values[name] = float(value)
    return values


# in range on both airframes: one float and one integer parameter
CHANGES = {"BATT_CAPACITY": 12500.0, "DISARM_DELAY": 17}


@pytest.mark.timeout(60)
@pytest.mark.parametrize("frame", ["heli", "plane"])
def test_download_matches_the_vehicle_and_its_param_file(frame, autopilot, ground_station, gcs_port):
    ap = autopilot(frame, links=[f"udpout:127.0.0.1:{gcs_port}"], params_file=True)
    gs = ground_station(f"udpin:127.0.0.1:{gcs_port}")
    v = gs.vehicle(1, timeout=15)

    params = v.params.download()

    # the count and every index the vehicle reports, read independently
    reference = ap.monitor.param_list(1)
    count = next(iter(reference.values())).param_count
    assert len(params) == count == len(reference)
    assert sorted(p.index for p in params.values()) == list(range(count))
    for index, msg in reference.items():
        p = params[msg.param_id]
        assert p.index == index and p.type == msg.param_type
        assert f32(p.value) == f32(msg.param_value), msg.param_id
    # a few by name, as a GCS that trusts nothing would re-read them
    for name in sorted(params)[:: max(1, count // 8)]:
        msg = ap.monitor.read_param(1, name)
        assert f32(params[name].value) == f32(msg.param_value)
        assert params[name].index == msg.param_index and msg.param_count == count
    int_params = [p for p in params.values() if p.type != mavlink.MAV_PARAM_TYPE_REAL32]
    assert int_params and all(isinstance(p.value, int) for p in int_params)  # C-cast decoded

    # a set is echoed, persisted atomically, and the file agrees with a fresh download
    assert params["DISARM_DELAY"].type != mavlink.MAV_PARAM_TYPE_REAL32
    for name, value in CHANGES.items():
        assert params[name].value != value
        assert v.params.set(name, value).value == value
        assert f32(ap.monitor.read_param(1, name).param_value) == value
    saved = wait_until(lambda: ap.params_path.exists() and read_param_file(ap.params_path),
                       10, "the autopilot's --params file")
    assert all(saved[n] == value for n, value in CHANGES.items())
    after = v.params.download()
    assert set(saved) == set(after) and len(saved) == count
    for n, p in after.items():
        assert f32(saved[n]) == f32(p.value), n
    assert all(after[n].value == value for n, value in CHANGES.items())
    assert not list(ap.params_path.parent.glob("*.tmp")), "temporary file left behind"
    assert all(math.isfinite(p.value) for p in after.values())
