"""Through a relay losing 30 % each way, with duplicates and reordering, transfers finish."""

import time

import pytest

from gcs.api import connect
from gcs.mission_item import MissionItem, renumber
from gcs.relay import LossyRelay
from tests.gcs.fake_vehicle import FakeVehicle, make_params

pytestmark = pytest.mark.timeout(120)

N_PARAMS = 600


@pytest.mark.parametrize("seed", [1, 2])
def test_param_download_and_mission_upload_complete_through_loss(gcs_port, seed):
    params = make_params(N_PARAMS)
    mission = renumber([MissionItem(x=-35.0 + i * 1e-3, y=149.0 + i * 1e-4, z=10.0 + i)
                        for i in range(100)])
    with LossyRelay(("127.0.0.1", 0), ("127.0.0.1", gcs_port), loss=0.3, duplicate=0.05,
                    reorder=0.1, seed=seed) as relay, \
            connect(f"udpin:127.0.0.1:{gcs_port}") as gs, \
            FakeVehicle(relay.listen_address, params=params) as peer:
        v = gs.vehicle(1, timeout=10)
        t0 = time.monotonic()
        got = v.params.download()
        t_params = time.monotonic() - t0
        t0 = time.monotonic()
        v.mission.upload(mission)
        t_mission = time.monotonic() - t0
        status = v.link_status()
        dropped = relay.b_to_a.dropped, relay.a_to_b.dropped

    print(f"\nseed {seed}: {N_PARAMS} params {t_params:.2f} s, 100-item upload {t_mission:.2f} s, "
          f"measured loss {status.loss_fraction:.3f}, relay dropped {dropped}")
    assert {n: p.value for n, p in got.items()} == {n: val for n, (val, _) in params.items()}
    stored = [(m.seq, m.x, m.y, m.z) for m in peer.missions[0]]
    assert stored == [(it.seq, round(it.x * 1e7), round(it.y * 1e7), it.z) for it in mission]
    assert t_params < 15 and t_mission < 15
    # the loss figure is what the relay actually dropped towards the GCS
    assert abs(status.loss_fraction - 0.3) < 0.06
