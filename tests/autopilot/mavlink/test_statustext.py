"""STATUSTEXT chunking and the bounded queue."""

import pytest

from autopilot.mavlink.statustext import StatusTextQueue, build_statustext
from autopilot.mavlink.wire import Severity

from .helpers import Outbox, from_gcs

pytestmark = pytest.mark.timeout(120)


def test_short_text_is_one_message_without_id():
    (msg,) = build_statustext(Severity.WARNING, "PreArm: GPS not healthy")
    assert (msg.severity, msg.text, msg.id, msg.chunk_seq) == (4, "PreArm: GPS not healthy", 0, 0)


def test_long_text_is_split_into_chunks_sharing_an_id():
    text = "x" * 120
    msgs = build_statustext(Severity.INFO, text, text_id=9)
    assert [len(m.text) for m in msgs] == [50, 50, 20]
    assert {m.id for m in msgs} == {9} and [m.chunk_seq for m in msgs] == [0, 1, 2]
    assert "".join(from_gcs(m, 1, 1).text for m in msgs) == text


def test_exact_multiple_gets_an_empty_terminating_chunk():
    msgs = build_statustext(Severity.INFO, "y" * 100, text_id=1)
    assert [len(m.text) for m in msgs] == [50, 50, 0]


def test_non_ascii_text_does_not_raise():
    (msg,) = build_statustext(Severity.INFO, "altitude ≥ 5 m")
    assert msg.text == "altitude ? 5 m"


def test_queue_sends_a_few_per_flush_and_drops_oldest_when_full():
    out = Outbox()
    queue = StatusTextQueue(out.append, capacity=3, per_flush=2)
    for i in range(5):
        queue.add(Severity.INFO, f"message {i}")
    assert queue.dropped == 2
    queue.flush()
    assert out.texts() == ["message 2", "message 3"]
    queue.add(Severity.INFO, "z" * 60)  # two chunks
    queue.flush()
    queue.flush()
    assert out.texts()[2:] == ["message 4", "z" * 50, "z" * 10] and len(queue) == 0


def test_long_texts_get_distinct_ids():
    out = Outbox()
    queue = StatusTextQueue(out.append)
    queue.add(Severity.INFO, "a" * 60)
    queue.add(Severity.INFO, "b" * 60)
    queue.flush()
    assert len({m.id for m in out}) == 2 and 0 not in {m.id for m in out}
