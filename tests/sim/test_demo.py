"""The physics-only demo, `python -m sim.demo` (a hover and a level flight, no MAVLink),
runs in a subprocess and prints both summaries. (`make demo` runs the ground-station
demo, `gcs.demo`, which is tested with the gcs package.)"""

import subprocess
import sys

import pytest

pytestmark = pytest.mark.timeout(120)


@pytest.mark.timeout(120)
def test_demo_prints_hover_and_cruise_summaries():
    done = subprocess.run([sys.executable, "-m", "sim.demo"], capture_output=True, text=True, timeout=110)
    assert done.returncode == 0, done.stderr
    assert "trim collective 8.1" in done.stdout
    assert "faster than real time" in done.stdout
    assert "Traceback" not in done.stderr
