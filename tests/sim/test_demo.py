"""The physics demo runs as `make demo` runs it and prints both summaries."""

import subprocess
import sys

import pytest


@pytest.mark.timeout(120)
def test_demo_prints_hover_and_cruise_summaries():
    done = subprocess.run([sys.executable, "-m", "sim.demo"], capture_output=True, text=True, timeout=110)
    assert done.returncode == 0, done.stderr
    assert "trim collective 8.1" in done.stdout
    assert "faster than real time" in done.stdout
    assert "Traceback" not in done.stderr
