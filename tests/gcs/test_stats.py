import random

import pytest

from gcs.link.stats import SenderStatistics, SequenceTracker

pytestmark = pytest.mark.timeout(120)


def test_wraparound_is_not_loss():
    t = SequenceTracker()
    for i in range(1000):
        t.update(i % 256)
    assert (t.received, t.lost, t.duplicates) == (1000, 0, 0)


def test_gap_across_wrap_counts_exact_loss():
    t = SequenceTracker()
    for seq in (250, 251, 254, 255, 2, 3):
        t.update(seq)
    assert t.lost == 4  # 252, 253, 0, 1


def test_duplicates_and_reordering_are_not_loss():
    t = SequenceTracker()
    for seq in (0, 1, 3, 2, 2, 4, 4, 5):
        t.update(seq)
    assert (t.received, t.lost, t.duplicates, t.late) == (6, 0, 2, 1)


def test_random_loss_estimate_is_exact():
    rng = random.Random(3)
    t = SequenceTracker()
    dropped = 0
    held = []
    for i in range(20000):
        if i > 0 and rng.random() < 0.3:
            dropped += 1
            continue
        if i > 0 and rng.random() < 0.1:
            held.append(i)
            continue
        t.update(i % 256)
        if rng.random() < 0.05:
            t.update(i % 256)
        while held and held[0] < i - 2:
            t.update(held.pop(0) % 256)
    for h in held:
        t.update(h % 256)
    t.update(20000 % 256)  # loss after the last packet is not observable yet
    assert t.lost == dropped


def test_rate_and_age():
    s = SenderStatistics(now=0.0)
    for k in range(20):
        s.update(k, 20, now=k * 0.1)
    assert abs(s.rate(1.9) - 10.0) < 1.0
    assert s.age(2.9) == pytest.approx(1.0)
