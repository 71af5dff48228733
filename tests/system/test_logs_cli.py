"""``gcs logs list | download | erase`` as a real command line against the real autopilot process.

One arming makes one on-board log; then, disarmed: ``list`` shows it with its size,
``download`` saves it in the current directory (path printed, CRC-32 checked against
the vehicle's, bytes identical to the on-board file), ``--no-verify`` says the check
was skipped, a log number the vehicle does not have and an ``--out`` under a file are
refused in one line with exit code 2 (nothing saved), and ``erase`` empties the list.
"""

import pytest

from gcs.api import connect
from tests.system.gcs.support import arm_when_ready, free_udp_port, run_gcs

pytestmark = pytest.mark.timeout(60)


def test_logs_list_download_erase_on_the_command_line(tmp_path, start_autopilot):
    gs_port, cli_port = free_udp_port(), free_udp_port()
    log_dir = tmp_path / "onboard"
    start_autopilot("heli", speedup=10.0, seed=4, client_ports=[gs_port, cli_port],
                    args=["--log-dir", str(log_dir)])  # stopped and checked (exit 0) at teardown
    with connect(f"udpin:127.0.0.1:{gs_port}") as gs:
        v = gs.vehicle(1, timeout=20.0)
        v.wait_for(lambda s: s.has_home, 30.0, "home")
        arm_when_ready(v, 20.0)
        v.disarm()
    onboard = log_dir / "00000001.BIN"
    data = onboard.read_bytes()
    assert len(data) > 0

    def gcs(*args, cwd=tmp_path):
        return run_gcs("logs", *args, "--connect", f"udpin:127.0.0.1:{cli_port}", "--wait", "20",
                       timeout=40.0, cwd=cwd)

    listed = gcs("list")
    assert listed.returncode == 0, listed.stderr
    assert listed.stdout.split()[:3] == ["1", str(len(data)), "B"]

    work = tmp_path / "work"
    work.mkdir()
    got = gcs("download", cwd=work)
    assert got.returncode == 0, got.stderr
    saved = work / "sysid1-log0001.bin"
    assert got.stdout.strip().splitlines()[-1] == str(saved.resolve())
    assert "CRC-32 matches the vehicle's" in got.stderr
    assert "download: 100 %" in got.stderr  # not a terminal: the 10 % lines
    assert saved.read_bytes() == data

    unverified = gcs("download", "1", "--no-verify", "--out", tmp_path / "plain" / "log.bin")
    assert unverified.returncode == 0, unverified.stderr
    assert "not checked against the vehicle's CRC-32 (--no-verify)" in unverified.stderr
    assert (tmp_path / "plain" / "log.bin").read_bytes() == data

    missing = gcs("download", "7", "--out", tmp_path / "never")
    assert missing.returncode == 2
    assert missing.stderr.strip() == "gcs: error: vehicle 1 has no log 7 (logs 1)", missing.stderr
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    bad_out = gcs("download", "--out", blocker / "sub")
    assert bad_out.returncode == 2
    assert bad_out.stderr.strip() == f"gcs: error: --out {blocker / 'sub'}: {blocker} is a file, not a directory"
    assert not (tmp_path / "never").exists()

    erased = gcs("erase")
    assert erased.returncode == 0, erased.stderr
    assert erased.stdout.strip() == "vehicle 1: Erased 1 logs"
    empty = gcs("list")
    assert empty.returncode == 0 and empty.stdout.strip() == "vehicle 1 has no logs"
    assert not onboard.exists()
