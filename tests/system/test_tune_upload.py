"""``gcs tune upload`` against the real ``autopilot`` process (plane, ``--airborne``).

The controller is designed as the issue describes (see `altitude_design`: a closed-
loop sweep of the same airframe in-process, gcs.ident, the mixed H2/H∞ synthesis of
gcs.synth, exported through the gate). Against the process, what this proves:

* the command shows the differences, writes every value with echo verification,
  commits, and reads back ``SSC_ACTIVE`` = the file's CRC; the vehicle then flies it
  (the altitude held, a step followed);
* a controller with an unstable A, uploaded anyway (written by hand, never through
  the gate), is refused by the vehicle with its reason; the command exits 1 and the
  vehicle keeps flying the controller it had;
* a destabilising controller with a stable A (positive feedback) is accepted by the
  checks but reverted by the divergence guard within ``SSC_GRD_TIME``; the vehicle
  goes back to the previous controller and keeps its altitude;
* a 2-DOF set (the same feedback with the climb-rate feed-forward ``SSC_FF`` and a
  climb-rate loop ``SSC_KV``, inside its checksum) is committed, and the 1-DOF file
  after it zeroes the stale ``SSC_FF`` and ``SSC_KV``
  so the vehicle's checksum matches the file's again;
* without a terminal and without ``--yes`` nothing is changed (exit 2).
"""

from __future__ import annotations

import math
import subprocess
import sys
import time

import numpy as np
import pytest

from .altitude_design import DESIGN, controller_file, identify, sweep, synthesise
from .harness import M, REPO

pytestmark = pytest.mark.timeout(600)

SPEEDUP = 10.0


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    rows = sweep(seed=3)
    P0, W2hat, _fr, _fit = identify(rows)
    Kd, report, _info = synthesise(P0, W2hat, DESIGN)
    path = tmp_path_factory.mktemp("tune") / "altitude.param"
    params = controller_file(path, Kd, report)
    return path, params, Kd, P0


def _write(path, Kd, umin, umax):
    from gcs.synth.export import controller_params, format_params

    params = controller_params(Kd, umin, umax)
    path.write_text(format_params(params))   # no gate: written by hand, on purpose
    return params


def gcs(*args, timeout=120.0):
    return subprocess.run([sys.executable, "-m", "gcs.cli", *map(str, args)], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)


def _param(ap, name):
    mon = ap.monitor
    since = mon.mark()
    mon.mav.param_request_read_send(ap.sysid, 1, name.encode(), -1)
    return mon.wait_for("PARAM_VALUE", lambda m: m.param_id == name, since=since).param_value



def _altitudes(ap, sim_seconds):
    """Relative altitudes (m) seen over ``sim_seconds`` of vehicle time."""
    since = ap.monitor.mark()
    time.sleep(sim_seconds / SPEEDUP)
    return np.array([m.relative_alt / 1000.0 for m in ap.monitor.messages("GLOBAL_POSITION_INT", since)])


def _fly_guided(ap, altitude=100.0):
    mon = ap.monitor
    ack = mon.command(ap.sysid, M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    deadline = time.monotonic() + 30.0
    while True:   # GUIDED needs the position estimate, a few simulated seconds after start
        ack = mon.command(ap.sysid, M.MAV_CMD_DO_SET_MODE, 1, 15)
        if ack.result == M.MAV_RESULT_ACCEPTED:
            break
        assert time.monotonic() < deadline, "GUIDED refused"
        time.sleep(0.2)
    lat = 47.397742 + 20000.0 / 111318.84502145034   # 20 km north: straight, level flight
    ack = mon.command(ap.sysid, M.MAV_CMD_DO_REPOSITION, -1, 0, 0, math.nan, lat, 8.545594,
                      altitude)
    assert ack.result == M.MAV_RESULT_ACCEPTED, ack


def _target_altitude(ap, altitude):
    lat = 47.397742 + 20000.0 / 111318.84502145034
    ack = ap.monitor.command(ap.sysid, M.MAV_CMD_DO_REPOSITION, -1, 0, 0, math.nan, lat, 8.545594,
                             altitude)
    assert ack.result == M.MAV_RESULT_ACCEPTED, ack


def test_upload_commit_and_fly_then_bad_controllers_are_refused_or_reverted(
        start_autopilot, udp_port, designed, tmp_path):
    path, params, Kd, P0 = designed
    ap = start_autopilot("plane", speedup=SPEEDUP, client_ports=[udp_port], args=["--airborne"])
    _fly_guided(ap)
    time.sleep(15.0 / SPEEDUP)
    link = ["--sysid", ap.sysid, "--connect", f"udpin:127.0.0.1:{udp_port}"]

    # no terminal, no --yes: refused before anything is written
    run = gcs("tune", "upload", path, *link)
    assert run.returncode == 2, run.stderr
    assert "use --yes" in run.stderr
    assert _param(ap, "SSC_ACTIVE") == 0

    since = ap.monitor.mark()
    run = gcs("tune", "upload", path, "--yes", *link)
    assert run.returncode == 0, run.stdout + run.stderr
    crc = float(np.float32(params["SSC_CRC"]))
    assert f"committed: SSC_ACTIVE = {int(crc)}" in run.stdout
    assert "SSC_A00" in run.stdout and "vehicle=0 file=" in run.stdout   # the diff was shown
    assert _param(ap, "SSC_ACTIVE") == crc
    ap.monitor.wait_text(r"^SSC: controller committed \(order \d", since=since)

    # the vehicle flies it: level, then a 20 m step followed
    held = _altitudes(ap, 20.0)
    assert np.all(np.abs(held - 100.0) < 3.0), (held.min(), held.max())
    _target_altitude(ap, 120.0)
    climbed = _altitudes(ap, 30.0)
    assert abs(climbed[-1] - 120.0) < 2.0, climbed[-10:]
    _target_altitude(ap, 100.0)
    time.sleep(30.0 / SPEEDUP)

    # unstable A, uploaded anyway: the vehicle refuses with its reason, keeps the old one
    import control as ct

    unstable = ct.ss([[1.002, 0.0], [0.0, 0.9]], [[0.01], [0.01]], [[0.1, 0.1]], [[0.01]], 0.01)
    bad = tmp_path / "unstable.param"
    _write(bad, unstable, -0.26, 0.26)
    run = gcs("tune", "upload", bad, "--yes", *link)
    assert run.returncode == 1, run.stdout + run.stderr
    assert "SSC: unstable controller (max |eig(A)| = 1.002" in run.stderr
    assert _param(ap, "SSC_ACTIVE") == crc

    # destabilising but stable A (the designed controller with its sign flipped): the
    # checks pass, the guard reverts to the designed one within SSC_GRD_TIME
    flipped = tmp_path / "flipped.param"
    _write(flipped, -Kd, -0.26, 0.26)
    since = ap.monitor.mark()
    run = gcs("tune", "upload", flipped, "--yes", *link)
    assert run.returncode == 0, run.stdout + run.stderr
    text = ap.monitor.wait_text(r"^SSC: altitude .*reverted to the previous controller",
                                timeout=60.0, since=since)
    assert "pinned" in text or "GRD_ERR" in text
    assert _param(ap, "SSC_ACTIVE") == crc
    after = _altitudes(ap, 40.0)
    assert abs(after[-1] - 100.0) < 3.0, after[-10:]
    assert np.all(np.abs(after - 100.0) < 30.0)

    # the 2-DOF set with the cascade's climb-rate loop: SSC_FF and SSC_KV are part of the
    # checksum the vehicle recomputes and reports
    from gcs.synth import rate_feedforward
    from gcs.synth.export import controller_params, format_params
    from gcs.verify.design import EPS

    two = controller_params(Kd, -0.26, 0.26, ff=0.5 * rate_feedforward(P0, integrator=EPS), kv=0.01)
    two_path = tmp_path / "two_dof.param"
    two_path.write_text(format_params(two))
    run = gcs("tune", "upload", two_path, "--yes", *link)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "SSC_FF" in run.stdout and _param(ap, "SSC_FF") == pytest.approx(two["SSC_FF"], rel=1e-6)
    assert _param(ap, "SSC_KV") == pytest.approx(0.01, rel=1e-6)
    assert _param(ap, "SSC_ACTIVE") == float(np.float32(two["SSC_CRC"])) != crc
    # back to the 1-DOF file (no SSC_FF in it): the stale gain is written as 0, the commit holds
    run = gcs("tune", "upload", path, "--yes", *link)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "SSC_FF" in run.stdout and _param(ap, "SSC_FF") == 0.0 and _param(ap, "SSC_KV") == 0.0
    assert _param(ap, "SSC_ACTIVE") == crc


def test_bad_files_are_refused_before_connecting(designed, tmp_path):
    path, params, _Kd, _P0 = designed
    text = path.read_text()
    edited = tmp_path / "edited.param"
    import re

    edited.write_text(re.sub(r"(?m)^SSC_UMAX,.*$", "SSC_UMAX,0.25", text))   # changed by hand
    run = gcs("tune", "upload", edited, "--yes", "--connect", "udpin:127.0.0.1:9", "--wait", "1")
    assert run.returncode == 2 and "SSC_CRC is" in run.stderr and "edited or truncated" in run.stderr
    fed = tmp_path / "fed.param"
    fed.write_text(text.replace("SSC_CRC,", "SSC_FF,0.02\nSSC_CRC,"))    # a gain added by hand
    run = gcs("tune", "upload", fed, "--yes", "--connect", "udpin:127.0.0.1:9", "--wait", "1")
    assert run.returncode == 2 and "SSC_CRC is" in run.stderr and "edited or truncated" in run.stderr
    stale = tmp_path / "stale.param"
    stale.write_text(text + "SSC_A88,0.5\n")
    run = gcs("tune", "upload", stale, "--yes", "--connect", "udpin:127.0.0.1:9", "--wait", "1")
    assert run.returncode == 2 and "SSC_A88 is set but SSC_ORDER is" in run.stderr
    none = tmp_path / "none.param"
    none.write_text("TECS_CLMB_MAX,5\n")
    run = gcs("tune", "upload", none, "--yes", "--connect", "udpin:127.0.0.1:9", "--wait", "1")
    assert run.returncode == 2 and "no state-space controller" in run.stderr


def _upload_on_a_terminal(path, link, answer, timeout=120.0):
    """``gcs tune upload`` with its stdin/stdout on a pty; ``answer`` typed at the prompt."""
    import os
    import pty
    import select

    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "gcs.cli", "tune", "upload", str(path), *map(str, link)],
                            cwd=REPO, stdin=slave, stdout=slave, stderr=slave, close_fds=True)
    os.close(slave)
    seen, answered = b"", False
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 0.5)
            if ready:
                try:
                    chunk = os.read(master, 4096)
                except OSError:          # the child closed the terminal (exited)
                    break
                if not chunk:
                    break
                seen += chunk
            if not answered and b"[y/N]" in seen:
                os.write(master, answer.encode() + b"\n")
                answered = True
            if proc.poll() is not None and not ready:
                break
        code = proc.wait(timeout=max(1.0, deadline - time.monotonic()))
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
    return code, seen.decode(errors="replace"), answered


@pytest.mark.timeout(300)
def test_confirmation_prompt_on_a_terminal_no_changes_nothing_yes_commits(start_autopilot, udp_port,
                                                                         designed):
    path, params, _Kd, _P0 = designed
    ap = start_autopilot("plane", speedup=SPEEDUP, client_ports=[udp_port], args=["--airborne"])
    link = ["--sysid", ap.sysid, "--connect", f"udpin:127.0.0.1:{udp_port}"]
    a00 = _param(ap, "SSC_A00")
    code, out, answered = _upload_on_a_terminal(path, link, "n")
    assert answered, out
    assert code == 2 and "not confirmed: nothing was changed" in out, out
    assert "SSC_A00" in out                                     # the diff was shown before asking
    assert _param(ap, "SSC_ACTIVE") == 0 and _param(ap, "SSC_A00") == a00
    code, out, answered = _upload_on_a_terminal(path, link, "y")
    assert answered and code == 0, out
    crc = float(np.float32(params["SSC_CRC"]))
    assert f"committed: SSC_ACTIVE = {int(crc)}" in out, out
    assert _param(ap, "SSC_ACTIVE") == crc
