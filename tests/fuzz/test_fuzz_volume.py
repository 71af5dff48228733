"""The volume run: 1,000,000 random bytes and 100,000 mutated packets into each side.

Acceptance: no exception, every interleaved valid packet processed, traced memory flat
(growth after warm-up under 1 MiB), under 60 s per side. Figures printed (``-s``).
"""

import pytest

from bench.fuzz_volume import fuzz_gcs, fuzz_vehicle

pytestmark = pytest.mark.timeout(120)

RANDOM_BYTES, MUTATED = 1_000_000, 100_000


@pytest.mark.slow
@pytest.mark.timeout(180)
@pytest.mark.parametrize("side", ["autopilot", "ground station"])
def test_fuzz_volume(side, capsys):
    run = fuzz_vehicle if side == "autopilot" else fuzz_gcs
    report = run(RANDOM_BYTES, MUTATED, seed=1)
    with capsys.disabled():
        print(f"\n[fuzz volume] {report}")
    assert report.random_bytes >= RANDOM_BYTES and report.mutated_packets >= MUTATED
    assert report.valid_processed == report.valid_sent > 1000
    assert report.bad_counted > 0
    assert report.memory_growth_kb < 1024, f"memory grew {report.memory_growth_kb:.0f} KiB"
    assert report.seconds < 60
