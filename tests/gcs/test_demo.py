"""`make demo` without a terminal: two commands' worth of set-up fly a real mission headless."""

import json
import subprocess
import sys

import pytest


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_demo_without_a_terminal_flies_the_scripted_mission():
    done = subprocess.run([sys.executable, "-m", "gcs.demo"], stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=230)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    assert summary["ok"] and summary["reached"] == list(range(1, summary["items"] + 1))
    assert "Traceback" not in done.stderr
