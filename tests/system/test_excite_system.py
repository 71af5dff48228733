"""``gcs excite`` and log download against the real autopilot process (``--speedup 10``).

A helicopter takes off and hovers (in-process ground station on a clean link); the
``gcs excite`` command line, on a link of its own, sets the SID_* parameters,
enters SYSTEMID, waits for the end and downloads the log; then, landed and
disarmed, the log is downloaded again through the 30 % loss relay
(`gcs.relay.LossyRelay`). Both downloads must equal the on-board file byte for byte
(the first one a prefix: the vehicle was still logging), be read by pymavlink's
DFReader and mavlogdump.py, and carry the chirp exactly. Bad inputs are refused
with the parameter named.
"""

import os
import shutil
import subprocess
import sys
import time
import zlib
from pathlib import Path

import pytest

from gcs.api import connect
from gcs.relay import LossyRelay
from tests.autopilot.flight import sysid_reference as ref
from tests.system.gcs.support import AutopilotProcess, arm_when_ready, f32, free_udp_port, run_gcs

pytestmark = pytest.mark.timeout(300)  # real processes at --speedup 10; a lossy download included

SPEEDUP = 10.0
CHIRP = dict(f0=0.5, f1=3.0, magnitude=15.0, duration=20.0)


@pytest.fixture
def hovering(tmp_path):
    """The autopilot with three links (ground station, CLI, lossy relay), hovering in LOITER."""
    log_dir = tmp_path / "onboard"
    gs_port, cli_port, lossy_port = free_udp_port(), free_udp_port(), free_udp_port()
    relay = LossyRelay(("127.0.0.1", 0), ("127.0.0.1", lossy_port), loss=0.3, duplicate=0.05,
                       reorder=0.1, seed=11).start()
    ap = AutopilotProcess(tmp_path / "autopilot", frame="heli", speedup=SPEEDUP,
                          links=[f"udpout:127.0.0.1:{gs_port}", f"udpout:127.0.0.1:{cli_port}",
                                 "udpout:%s:%d" % relay.listen_address],
                          extra=["--log-dir", str(log_dir)], seed=4)
    gs = None
    try:
        ap.wait_ready(timeout=60.0)
        gs = connect(f"udpin:127.0.0.1:{gs_port}")
        v = gs.vehicle(1, timeout=30.0)
        v.wait_for(lambda s: s.has_home, 60.0, "home")
        v.set_mode("GUIDED")
        v.arm()
        v.takeoff(10.0, wait=True, timeout=60.0)
        v.set_mode("LOITER")
        yield dict(ap=ap, gs=gs, v=v, log_dir=log_dir, cli_port=cli_port, lossy_port=lossy_port,
                   relay=relay, tmp=tmp_path)
    finally:
        if gs is not None:
            gs.close()
        relay.stop()
        try:
            ap.stop()
        finally:
            ap.kill()


def _excite(h, *extra, **kw):
    values = dict(CHIRP, **kw)
    args = ["excite", "--connect", f"udpin:127.0.0.1:{h['cli_port']}", "--sysid", "1", "--wait", "30",
            "--axis", "pitch", "--type", "chirp", "--f0", values["f0"], "--f1", values["f1"],
            "--magnitude", values["magnitude"], "--duration", values["duration"], *extra]
    return run_gcs(*args, timeout=240.0, cwd=h["tmp"])


def test_excite_runs_the_chirp_and_downloads_identical_logs_also_through_loss(hovering):
    h = hovering
    out_dir = h["tmp"] / "downloads"
    result = _excite(h, "--out", out_dir)
    assert result.returncode == 0, result.stderr
    path = Path(result.stdout.strip().splitlines()[-1])
    assert path.parent == out_dir.resolve() and path.name == "sysid1-log0001.bin"
    assert "SID_F_START_HZ = 0.5" in result.stderr and "excitation finished" in result.stderr
    assert "CRC-32 matches the vehicle's" in result.stderr
    v = h["v"]
    v.wait_for(lambda s: s.mode == "LOITER", 10.0, "back in LOITER")
    onboard = h["log_dir"] / "00000001.BIN"
    first = path.read_bytes()
    assert onboard.read_bytes()[:len(first)] == first  # the vehicle is still logging

    # the logged chirp is ArduPilot's, at float32 parameter values as they travelled
    (sids, sidd), = ref.sid_segments(path)
    assert sids.Ax == 8
    worst = 0.0
    for m in sidd:
        t = (m.TimeUS - sids.TimeUS) * 1e-6
        want = ref.ardupilot_chirp(t, f32(CHIRP["magnitude"]), f32(CHIRP["duration"]), f32(CHIRP["f0"]),
                                   f32(CHIRP["f1"]), f32(2.0), f32(1.0), 2.0 / f32(CHIRP["f0"]))[0]
        worst = max(worst, abs(m.Targ - want) / CHIRP["magnitude"])
    assert len(sidd) == 2000 and worst <= 1e-6
    print(f"\nSIDD vs ArduPilot chirp: max error {worst:.2e} of the magnitude over {len(sidd)} samples")

    # land, disarm: the log is closed; download it again through 30 % loss
    v.land()
    v.wait_for(lambda s: not s.armed, 120.0, "disarmed after landing")
    gs2 = connect(f"udpin:127.0.0.1:{h['lossy_port']}")
    try:
        v2 = gs2.vehicle(1, timeout=30.0)
        t0 = time.monotonic()
        dl = v2.logs.download(1)
        wall = time.monotonic() - t0
    finally:
        gs2.close()
    data = onboard.read_bytes()
    assert dl.data == data and dl.crc32 == zlib.crc32(data)
    assert dl.verified is True and dl.conflicts == 0
    assert h["relay"].b_to_a.dropped > 0 and h["relay"].a_to_b.dropped > 0
    print(f"30 % loss download: {len(data)} B in {wall:.1f} s ({len(data) / wall / 1000:.0f} kB/s), "
          f"{dl.rounds} repair rounds, {dl.requests} requests")
    saved = h["tmp"] / "lossy.bin"
    saved.write_bytes(dl.data)
    script = shutil.which("mavlogdump.py", path=os.path.dirname(sys.executable))
    dump = subprocess.run([sys.executable, script, "--verbose", "--types", "SIDS,SIDD,ATT,MODE", str(saved)],
                          capture_output=True, text=True, timeout=300)
    assert dump.returncode == 0 and "Traceback" not in dump.stderr
    assert "Targ:" in dump.stdout and "Hz" in dump.stdout and "deg/s" in dump.stdout

    listing = run_gcs("logs", "list", "--connect", f"udpin:127.0.0.1:{h['cli_port']}", "--wait", "30",
                      timeout=60.0)
    assert listing.returncode == 0 and listing.stdout.split()[:2] == ["1", str(len(data))]


def test_bad_excitations_are_refused_naming_the_parameter(hovering):
    h = hovering
    local = _excite(h, f0=3.0, f1=1.0)
    assert local.returncode == 2 and "--f0 (SID_F_START_HZ) 3 must be below --f1 (SID_F_STOP_HZ) 1" in local.stderr
    too_big = _excite(h, "--no-download", magnitude=500.0)
    assert too_big.returncode == 1
    assert "SID_MAGNITUDE 500 deg/s beyond the limit" in too_big.stderr, too_big.stderr
    axis = _excite(h, "--no-download", "--input", "rate", "--axis", "14")
    assert axis.returncode == 1 and "SID_AXIS" in axis.stderr, axis.stderr
    assert h["v"].state.mode == "LOITER"  # nothing moved


def test_plane_elevator_sweep_started_by_aux_184(tmp_path):
    log_dir = tmp_path / "onboard"
    gs_port, cli_port = free_udp_port(), free_udp_port()
    ap = AutopilotProcess(tmp_path / "autopilot", frame="plane", speedup=SPEEDUP,
                          links=[f"udpout:127.0.0.1:{gs_port}", f"udpout:127.0.0.1:{cli_port}"],
                          extra=["--airborne", "--log-dir", str(log_dir)], seed=2)
    gs = None
    try:
        ap.wait_ready(timeout=60.0)
        gs = connect(f"udpin:127.0.0.1:{gs_port}")
        v = gs.vehicle(1, timeout=30.0)
        v.wait_for(lambda s: s.has_home, 60.0, "home")
        arm_when_ready(v, 30.0)
        v.set_mode("LOITER")
        result = run_gcs("excite", "--connect", f"udpin:127.0.0.1:{cli_port}", "--wait", "30",
                         "--axis", "elevator", "--type", "sweep", "--f0", 0.3, "--f1", 2.0, "--magnitude", 0.08,
                         "--duration", 15, "--abort-alt", 50, "--out", tmp_path, timeout=240.0, cwd=tmp_path)
        assert result.returncode == 0, result.stderr
        assert "SID_AXIS = 21" in result.stderr and "excitation finished" in result.stderr
        assert v.state.mode == "LOITER"
        (sids, sidd), = ref.sid_segments(Path(result.stdout.strip().splitlines()[-1]))
        assert sids.Ax == 21 and len(sidd) == 1500
        worst = max(abs(m.Targ - ref.thesis_sweep((m.TimeUS - sids.TimeUS) * 1e-6, f32(0.08), f32(0.3),
                                                   f32(2.0), f32(15.0), f32(1.5), f32(0.75)))
                    for m in sidd) / 0.08
        assert worst <= 1e-6
    finally:
        if gs is not None:
            gs.close()
        try:
            ap.stop()
        finally:
            ap.kill()
