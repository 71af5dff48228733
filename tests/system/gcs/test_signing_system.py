"""MAVLink 2 signing end to end: ``gcs signing keygen|setup`` against the real autopilot.

After setup the vehicle must ignore unsigned, wrongly signed and replayed requests (an
independent pymavlink monitor sends them and counts answers), keep its key across a
restart, and talk to a ground station holding the key ("verified" heartbeats). The
counts are printed.
"""

import stat
import time

import pytest

from gcs.link.signing import generate_key, read_key_file, signing_timestamp
from tests.system.gcs.support import MONITOR_COMPID, MONITOR_SYSID, mavlink, run_gcs

pytestmark = pytest.mark.timeout(120)

TRIES = 10


def _answers(ap, data, name="SYSID_THISMAV"):
    """How many of TRIES sends of the same raw frame the vehicle answered."""
    answered = 0
    for _ in range(TRIES):
        since = ap.monitor.mark()
        ap.monitor._sock.sendto(data, ap.monitor._peer)
        try:
            ap.monitor.wait_for("PARAM_VALUE", lambda m: m.get_srcSystem() == ap.sysid, 0.25, since)
            answered += 1
        except AssertionError:
            pass
    return answered


def _encoder(key=None, unix=None):
    mav = mavlink.MAVLink(None, srcSystem=MONITOR_SYSID, srcComponent=MONITOR_COMPID)
    if key is not None:
        mav.signing.secret_key, mav.signing.sign_outgoing = key, True
        mav.signing.timestamp = signing_timestamp(time.time() if unix is None else unix)
    return mav


def _request(mav, name):
    data = mavlink.MAVLink_param_request_read_message(1, 1, name.encode(), -1).pack(mav)
    mav.seq = (mav.seq + 1) % 256
    return data


@pytest.mark.slow
@pytest.mark.timeout(180)
def test_signing_setup_rejects_forgeries_and_survives_restart(autopilot, ground_station,
                                                              gcs_port, tmp_path, capsys):
    key_file, vehicle_key = tmp_path / "gcs.key", tmp_path / "vehicle" / "signing.key"
    assert run_gcs("signing", "keygen", "--out", key_file).returncode == 0
    key = read_key_file(key_file)
    name = "ATC_RAT_RLL_P"
    ap = autopilot("heli", links=[f"udpout:127.0.0.1:{gcs_port}"],
                   extra=["--signing-key", str(vehicle_key)])
    assert _answers(ap, _request(_encoder(), name)) == TRIES  # no key yet: unsigned is fine

    done = run_gcs("signing", "setup", "--connect", f"udpin:127.0.0.1:{gcs_port}",
                   "--key", key_file, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "verified" in done.stdout
    assert read_key_file(vehicle_key) == key
    assert stat.S_IMODE(vehicle_key.stat().st_mode) == 0o600

    unsigned = _answers(ap, _request(_encoder(), name))
    wrong = _answers(ap, _request(_encoder(generate_key()), name))
    good_mav = _encoder(key)
    first = _request(good_mav, name)
    fresh = _answers(ap, _request(good_mav, name))  # same bytes TRIES times: 1 answer, the rest replays
    replayed = _answers(ap, first)                   # older than what was accepted already
    assert (unsigned, wrong, replayed) == (0, 0, 0)
    assert fresh == 1

    ap.stop()
    ap2 = autopilot("heli", links=[f"udpout:127.0.0.1:{gcs_port}"],
                    extra=["--signing-key", str(vehicle_key)])
    assert _answers(ap2, _request(_encoder(), name)) == 0  # still signing after the restart
    gs = ground_station(f"udpin:127.0.0.1:{gcs_port}", signing_key=key_file)
    v = gs.vehicle(1, timeout=20)
    v.wait_for(lambda s: s.signing == "verified", 10, "a verified heartbeat")
    assert v.params.get(name) > 0  # a signed request, answered
    status = v.signing_status()
    assert status.key_loaded and status.accepted > 0

    with capsys.disabled():
        print(f"\n[signing] vehicle answered: unsigned {unsigned}/{TRIES}, wrong key {wrong}/{TRIES}, "
              f"replayed {replayed}/{TRIES}, same fresh frame x{TRIES}: {fresh}; "
              f"gcs after restart: {status}")
