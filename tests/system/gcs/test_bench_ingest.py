"""``bench/gcs_ingest.py`` runs on a capture recorded from the real autopilot and checks itself.

The benchmark records a couple of seconds of a real ``autopilot`` process's traffic,
feeds it to bare pymavlink and to the gcs receive path, and must end with one JSON line
whose self-checks passed (the same message count on every path, one .tlog record per
message, the vehicle state updated). Speed is printed, not asserted (shared CI cores).
"""

import json
import subprocess
import sys

import pytest

from tests.system.gcs.support import REPO


@pytest.mark.timeout(90)
def test_ingest_benchmark_on_a_real_capture(capsys):
    result = subprocess.run([sys.executable, "-m", "bench.gcs_ingest", "--record", "2", "--repeat", "2",
                             "--min-messages", "3000"],  # fed twice or so: the replay path, cheaply
                            capture_output=True, text=True, timeout=80, cwd=REPO)
    assert result.returncode == 0, result.stdout + result.stderr
    lines = result.stdout.strip().splitlines()
    figures = json.loads(lines[-1])
    with capsys.disabled():
        print("\n" + "\n".join(lines[:-1]))
    assert figures["checks_ok"] and figures["messages"] > 200
    assert figures["messages"] == figures["captured_datagrams"] * figures["replays"] >= 3000
    assert figures["pymavlink_msgs_per_s"] > 0 and figures["ratio_full_to_pymavlink"] > 0
