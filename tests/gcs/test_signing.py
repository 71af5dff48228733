"""Ground-station signing: the framer verifies, the encoder signs, key files are private."""

import os
import stat

import pytest

from gcs.link.codec import Encoder, Framer, mavlink
from gcs.link.signing import (Signing, SigningKeyError, generate_key, read_key_file,
                              signing_timestamp, write_key_file)

pytestmark = pytest.mark.timeout(120)

UNIX = 1.7e9
KEY = bytes(range(1, 33))


def vehicle_encoder(key=None, unix=UNIX):
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    if key is not None:
        mav.signing.secret_key, mav.signing.sign_outgoing = key, True
        mav.signing.timestamp = signing_timestamp(unix)
    return mav


def heartbeat(mav):
    data = mavlink.MAVLink_heartbeat_message(4, 3, 0, 0, 3, 3).pack(mav)
    mav.seq = (mav.seq + 1) % 256
    return data


def test_framer_accepts_only_verified_fresh_frames():
    signing = Signing(KEY, unix_clock=lambda: UNIX)
    framer = Framer(signing=signing)
    good = vehicle_encoder(KEY)
    first = heartbeat(good)
    radio = mavlink.MAVLink_radio_status_message(200, 190, 90, 50, 40, 10, 3).pack(vehicle_encoder())
    stream = (heartbeat(vehicle_encoder()) + heartbeat(vehicle_encoder(generate_key())) + first
              + first + radio + heartbeat(good))
    got = framer.feed(stream, datagram=True)
    assert [m.get_type() for m in got] == ["HEARTBEAT", "RADIO_STATUS", "HEARTBEAT"]
    c = signing.counters
    assert (c.rejected_unsigned, c.rejected_signature, c.rejected_replay) == (1, 1, 1)
    assert (c.accepted, c.unsigned_allowed) == (2, 1)
    assert framer.counters.rejected_frames == 3 and framer.counters.bad_bytes == 0


def test_encoder_signs_with_link_id_and_wall_clock():
    signing = Signing(KEY, unix_clock=lambda: UNIX)
    enc = Encoder(255, 190)
    enc.attach_signing(signing, 2)
    data = enc.pack(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    assert data[2] & 1 and data[-13] == 2
    assert int.from_bytes(data[-12:-6], "little") == signing_timestamp(UNIX)
    check = Signing(KEY, unix_clock=lambda: UNIX)
    assert [m.get_type() for m in Framer(signing=check).feed(data)] == ["HEARTBEAT"]
    signing.set_key(None)
    assert not enc.pack(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))[2] & 1


def test_key_files(tmp_path):
    path = write_key_file(tmp_path / "k", generate_key())
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert len(read_key_file(path)) == 32
    os.chmod(path, 0o640)
    with pytest.raises(SigningKeyError, match="accessible by others"):
        read_key_file(path)
    with pytest.raises(SigningKeyError, match="cannot read"):
        read_key_file(tmp_path / "missing")
