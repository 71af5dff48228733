"""The two mission state machines against each other through a bad path, many seeds.

`tests.system.gcs.mission_sim` runs a 100-item upload from the ground station's
`MissionUpload` to the vehicle's `MissionServer` over real MAVLink 2 frames through a
simulated `LossyRelay` path (bursty loss, duplication, reordering, jitter) in simulated
time: at the acceptance figures for 20 seeds, then on harsher paths. The real-process,
real-socket, real-time version of the same acceptance point is
`test_relay_impairments.py::test_bursty_loss_and_jitter` (one seed: it takes minutes).
"""

import pytest

from tests.system.gcs.mission_sim import HOME, RELAY, SIM_LIMIT, Simulation, held
from tests.system.gcs.support import make_mission, wire_values

pytestmark = pytest.mark.timeout(120)

# the acceptance figures, then harsher paths
CASES = ([("relay", RELAY, seed) for seed in range(20)]
         + [("40 % loss", {**RELAY, "loss": 0.4}, seed) for seed in range(3)]
         + [("0.8 s jitter", {**RELAY, "jitter": 0.8}, seed) for seed in range(3)]
         + [("30 % duplicated", {**RELAY, "duplicate": 0.3, "reorder": 0.3}, seed) for seed in range(3)])


@pytest.mark.timeout(60)
@pytest.mark.parametrize("name, impairments, seed", CASES,
                         ids=[f"{name}-seed{seed}" for name, _, seed in CASES])
def test_hundred_item_upload_completes_through_a_bad_path(name, impairments, seed):
    sim = Simulation(seed, **impairments)
    mission = make_mission(HOME, 100)
    op = sim.upload(mission)
    where = f"{name}, seed {seed}"
    assert op.done, f"{where}: upload still running after {SIM_LIMIT:g} simulated s"
    assert op.error is None, f"{where}: {op.error!r}; vehicle said {sim.texts}"
    assert op.result == 100
    assert len(sim.flight.called("set_mission")) == 1
    assert held(sim.flight) == [wire_values(it) for it in mission]
    assert sim.server.upload is None  # nothing left half-open on the vehicle
    # the path really was as bad as promised
    loss = impairments["loss"]
    for path in (sim.up, sim.down):
        assert loss - 0.15 < path.dropped / path.sent < loss + 0.15
