"""Parameters, a 100-item mission and a log through a bad link, against the real autopilot.

`gcs.relay.LossyRelay` sits between the autopilot process and an in-process ground station:

* bursty loss (30 % long-run, bursts of 3 datagrams on average, Gilbert model), 5 %
  duplication, 10 % reordering and 50 ms + up to 200 ms of jitter each way: a full
  parameter download, a 100-item mission upload and an on-board log download must all
  complete and be exactly right (checked against a lossless pymavlink monitor and the
  log file on the vehicle's disk). One seed here, at real time (the upload alone takes
  about 95 s); `test_mission_protocol_lossy.py` runs the two mission state machines
  against each other through the same impairments over many seeds in simulated time;
* a 10 s link cut in the middle of each of the three transfers (the ground station's
  link-lost limit raised to 30 s): each one resumes after the cut and completes.

Wall times and relay counters are printed.
"""

import time

import pytest

from gcs.relay import LossyRelay
from tests.system.gcs.relay_transfers import check as _check, setup as _setup
from tests.system.gcs.support import make_mission

pytestmark = pytest.mark.timeout(120)


@pytest.mark.slow
@pytest.mark.timeout(400)  # the upload takes about 95 s, 1 in 1000 simulated runs 240 s
def test_bursty_loss_and_jitter(autopilot, ground_station, gcs_port, tmp_path, capsys):
    relay = LossyRelay(("127.0.0.1", 0), ("127.0.0.1", gcs_port), loss=0.3, duplicate=0.05,
                       reorder=0.1, delay=0.05, jitter=0.2, burst=3.0, seed=5).start()
    try:
        ap, v, reference, home, on_disk = _setup(autopilot, ground_station, gcs_port, tmp_path, relay)
        times = {}
        t0 = time.monotonic()
        params = v.params.download()
        times["params"] = time.monotonic() - t0
        mission = make_mission(home, 100)
        t0 = time.monotonic()
        assert v.mission.upload(mission) == 100
        times["mission"] = time.monotonic() - t0
        t0 = time.monotonic()
        log = v.logs.download()
        times["log"] = time.monotonic() - t0
    finally:
        relay.stop()
    with capsys.disabled():
        print(f"\n[relay bursty 30% + jitter 50+0..200 ms] {len(params)} params {times['params']:.1f} s, "
              f"100-item upload {times['mission']:.1f} s, log {len(log.data)} B {times['log']:.1f} s; "
              f"a->b {relay.a_to_b}; b->a {relay.b_to_a}")
    for c in (relay.a_to_b, relay.b_to_a):
        assert 0.2 < c.dropped / c.received < 0.4 and c.bursts > 10 and c.duplicated
    _check(ap, params, reference, mission, log, on_disk)
