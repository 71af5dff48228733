"""Through a 30 %-lossy relay, the real autopilot's parameters and a 100-item mission transfer.

`gcs.relay.LossyRelay` sits between the ground station and the autopilot process and
drops 30 % of datagrams each way, duplicates and reorders some (seeded). Over it:

* a full parameter download completes and equals the list the vehicle gives a lossless
  pymavlink monitor (count, index, name, type and value), in under 15 s of wall time;
* a 100-item mission upload completes, in under 15 s, and the vehicle holds it exactly
  (read back through the relay by the ground station and, independently, by the monitor).

Both airframes at the harness's 10x speed-up, and the helicopter at real time: a vehicle
answers at its 50 Hz MAVLink poll and re-requests a lost item after 1 s of its own
(simulated) time, so at 10x its timers cover for the ground station ten times as fast
as a real vehicle's would; at 1x the ground station's own repeats must carry the
transfers. The wall times are printed with the relay's counters.
"""

import time

import pytest

from gcs.relay import LossyRelay
from tests.system.gcs.support import (SPEEDUP, f32, make_mission, message_values,
                                      mission_differences, wire_values)

WALL_LIMIT = 15.0


@pytest.mark.slow
@pytest.mark.timeout(120)
@pytest.mark.parametrize("frame, seed, speedup", [("heli", 1, SPEEDUP), ("plane", 2, SPEEDUP),
                                                  ("heli", 3, 1.0)],
                         ids=["heli", "plane", "heli-real-time"])
def test_params_and_mission_complete_through_loss(frame, seed, speedup, autopilot,
                                                  ground_station, gcs_port, capsys):
    relay = LossyRelay(("127.0.0.1", 0), ("127.0.0.1", gcs_port), loss=0.3, duplicate=0.05,
                       reorder=0.1, seed=seed).start()
    try:
        ap = autopilot(frame, links=[f"udpout:127.0.0.1:{relay.listen_address[1]}"],
                       speedup=speedup)
        reference = ap.monitor.param_list(1)  # before the GCS starts: a quiet, lossless read
        gs = ground_station(f"udpin:127.0.0.1:{gcs_port}")
        v = gs.vehicle(1, timeout=20)
        state = v.wait_for(lambda s: s.has_home, 20, "HOME_POSITION")
        home = (state.home_latitude_deg, state.home_longitude_deg, state.home_altitude_msl)

        t0 = time.monotonic()
        params = v.params.download()
        t_params = time.monotonic() - t0

        mission = make_mission(home, 100)
        t0 = time.monotonic()
        assert v.mission.upload(mission) == 100
        t_upload = time.monotonic() - t0
        t0 = time.monotonic()
        downloaded = v.mission.download()
        t_download = time.monotonic() - t0
        status = v.link_status()
    finally:
        relay.stop()

    with capsys.disabled():
        print(f"\n[lossy relay {frame} x{speedup:g} seed {seed}] {len(params)} params {t_params:.2f} s, "
              f"100-item upload {t_upload:.2f} s, download {t_download:.2f} s; "
              f"relay a→b {relay.a_to_b}, b→a {relay.b_to_a}; "
              f"GCS-measured loss {status.loss_fraction:.3f}")

    # the impairment was real
    assert relay.a_to_b.dropped > 0.2 * relay.a_to_b.received
    assert relay.b_to_a.dropped > 0.2 * relay.b_to_a.received
    assert relay.a_to_b.duplicated and relay.b_to_a.delayed

    count = next(iter(reference.values())).param_count
    assert len(params) == count
    for index, msg in reference.items():
        p = params[msg.param_id]
        assert (p.index, p.type, f32(p.value)) == (index, msg.param_type, f32(msg.param_value))

    assert not mission_differences(mission[1:], downloaded[1:])
    raw = ap.monitor.download_mission(1)
    assert [message_values(m) for m in raw[1:]] == [wire_values(it) for it in mission[1:]]

    assert t_params < WALL_LIMIT, f"parameter download took {t_params:.1f} s"
    assert t_upload < WALL_LIMIT, f"mission upload took {t_upload:.1f} s"
