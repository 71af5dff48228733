"""A 10 s link cut in the middle of each transfer (parameters, a 100-item mission, a log),
against the real autopilot through `gcs.relay.LossyRelay`: each resumes after the cut and
completes exactly (see `test_relay_impairments.py` for the bursty-loss run)."""

import threading
import time

import pytest

from gcs.relay import LossyRelay
from tests.system.gcs.relay_transfers import CUT, check as _check, setup as _setup
from tests.system.gcs.support import make_mission

pytestmark = pytest.mark.timeout(120)


def _with_cut(relay, run, fraction, cuts):
    """Run `run(progress)` on a thread, cutting the link once `fraction` is done."""
    out = {}

    def progress(done, total):
        if not cuts and done >= fraction * total:
            relay.cut(CUT)
            cuts.append(time.monotonic())

    def target():
        t0 = time.monotonic()
        try:
            out["result"] = run(progress)
        except Exception as exc:  # noqa: BLE001 - handed to the test thread
            out["error"] = exc
        out["seconds"] = time.monotonic() - t0

    thread = threading.Thread(target=target)
    thread.start()
    thread.join(90)
    assert not thread.is_alive(), "transfer did not finish"
    if "error" in out:
        raise out["error"]
    assert cuts, "the link was never cut"
    return out["result"], out["seconds"]


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_transfers_resume_after_a_ten_second_cut(autopilot, ground_station, gcs_port, tmp_path,
                                                 capsys):
    relay = LossyRelay(("127.0.0.1", 0), ("127.0.0.1", gcs_port), loss=0.05, duplicate=0.0,
                       reorder=0.0, delay=0.02, jitter=0.05, seed=6).start()
    try:
        ap, v, reference, home, on_disk = _setup(autopilot, ground_station, gcs_port, tmp_path, relay,
                                                 link_lost_after=30.0)
        mission = make_mission(home, 100)
        params, t_params = _with_cut(relay, lambda p: v.params.download(progress=p), 0.3, [])
        count, t_mission = _with_cut(relay, lambda p: v.mission.upload(mission, progress=p), 0.3, [])
        assert count == 100
        log, t_log = _with_cut(relay, lambda p: v.logs.download(progress=p), 0.3, [])
    finally:
        relay.stop()
    with capsys.disabled():
        print(f"\n[relay 10 s cut at 30 %] params {t_params:.1f} s, 100-item upload {t_mission:.1f} s, "
              f"log {len(log.data)} B {t_log:.1f} s; cut drops a->b {relay.a_to_b.cut}, "
              f"b->a {relay.b_to_a.cut}")
    for seconds in (t_params, t_mission, t_log):
        assert CUT <= seconds < CUT + 30
    _check(ap, params, reference, mission, log, on_disk)
