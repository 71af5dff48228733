import random

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.link.codec import Encoder, Framer

pytestmark = pytest.mark.timeout(120)


def _heartbeat():
    return mavlink.MAVLink_heartbeat_message(4, 3, 81, 4, 3, 3)


def test_garbage_between_packets_costs_only_itself():
    enc = Encoder(1, 1)
    good = [enc.pack(_heartbeat()) for _ in range(3)]
    # a fake start marker claiming a long frame must not swallow the next real packet
    data = good[0] + b"\xfd\xf0\x00junk" + good[1] + bytes(random.Random(1).randbytes(300)) + good[2]
    framer = Framer()
    msgs = framer.feed(data, datagram=True)
    assert [m.get_seq() for m in msgs] == [0, 1, 2]
    assert framer.counters.bad_bytes > 300
    # on a stream the same bytes resolve once the next packet arrives
    stream = Framer()
    msgs = stream.feed(data) + stream.feed(b"".join(enc.pack(_heartbeat()) for _ in range(20)))
    assert [m.get_seq() for m in msgs] == list(range(23))


def test_stream_split_anywhere_still_parses():
    enc = Encoder(7, 1)
    data = b"".join(enc.pack(_heartbeat()) for _ in range(20))
    framer = Framer()
    out = []
    for i in range(0, len(data), 5):
        out += framer.feed(data[i:i + 5])
    assert len(out) == 20 and all(m.get_srcSystem() == 7 for m in out)


def test_partial_frame_at_datagram_end_is_dropped():
    enc = Encoder(1, 1)
    framer = Framer()
    assert framer.feed(enc.pack(_heartbeat())[:8], datagram=True) == []
    assert len(framer.feed(enc.pack(_heartbeat()), datagram=True)) == 1


def test_corrupted_crc_is_rejected():
    pkt = bytearray(Encoder(1, 1).pack(_heartbeat()))
    pkt[-1] ^= 0xFF
    framer = Framer()
    assert framer.feed(bytes(pkt), datagram=True) == []


def test_encoder_writes_mavlink2_with_gcs_identity():
    pkt = Encoder(255, 190).pack(_heartbeat())
    assert pkt[0] == 0xFD
    msg = Framer().feed(pkt)[0]
    assert (msg.get_srcSystem(), msg.get_srcComponent()) == (255, 190)
