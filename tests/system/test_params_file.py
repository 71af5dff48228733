"""``autopilot --params FILE``: parameters survive a restart, as on an ArduPilot board.

Against the real process, what this proves:

* a parameter file in the MAVProxy/Mission Planner text format (``NAME VALUE``
  padded with spaces, ``#`` comments) is loaded at start; a name the vehicle
  lacks is reported on stderr as a warning and ignored, not fatal;
* an accepted PARAM_SET is written to the file, a refused one leaves it as it
  was, and the next start reads the new value back over MAVLink.
"""

from __future__ import annotations

import pytest

from .harness import M

pytestmark = pytest.mark.timeout(90)


def read_param(ap, name: str) -> float:
    mon = ap.monitor
    since = mon.mark()
    mon.mav.param_request_read_send(ap.sysid, 1, name.encode(), -1)
    return mon.wait_for("PARAM_VALUE", lambda m: m.param_id == name, since=since).param_value


def set_param(ap, name: str, value: float) -> float:
    """PARAM_SET; returns the value of the echo."""
    mon = ap.monitor
    since = mon.mark()
    mon.mav.param_set_send(ap.sysid, 1, name.encode(), value, M.MAV_PARAM_TYPE_REAL32)
    return mon.wait_for("PARAM_VALUE", lambda m: m.param_id == name, since=since).param_value


def test_params_file_is_loaded_written_and_reloaded(start_autopilot, tmp_path):
    path = tmp_path / "heli.parm"
    path.write_text("# saved by MAVProxy\nWPNAV_SPEED      7.500000\nNO_SUCH_PARAM    1\n"
                    "DISARM_DELAY     12\n")
    ap = start_autopilot("heli", args=["--params", str(path)])
    assert read_param(ap, "WPNAV_SPEED") == pytest.approx(7.5)
    assert read_param(ap, "DISARM_DELAY") == 12

    assert set_param(ap, "WPNAV_SPEED", 8.25) == pytest.approx(8.25)
    assert set_param(ap, "DISARM_DELAY", 1000) == 12  # refused: out of range
    stderr = ap.stop()
    assert "NO_SUCH_PARAM" in stderr and "warning" in stderr
    saved = {}
    for line in path.read_text().splitlines():
        name, value = line.replace(",", " ").split()[:2]
        saved[name] = float(value)
    assert saved["WPNAV_SPEED"] == pytest.approx(8.25)
    assert saved["DISARM_DELAY"] == 12

    again = start_autopilot("heli", sysid=2, args=["--params", str(path)])
    assert read_param(again, "WPNAV_SPEED") == pytest.approx(8.25)
    assert read_param(again, "DISARM_DELAY") == 12
