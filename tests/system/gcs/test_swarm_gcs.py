"""A hundred vehicles in one ``autopilot --count 100`` process at real time, one ground station.

Every vehicle sends to the ground station's one UDP port (``--mavlink udpout:``, each
from its own socket) at its swarm default of 10 Hz GLOBAL_POSITION_INT. Shown here:

* the ground station tracks all 100: over a 5 s window no vehicle's latest position
  is more than 1 s of vehicle time behind the newest heard from any of them (and,
  when the swarm holds real time, none older than 1 s of wall time: the app calls a
  vehicle stale at 1.5 s), and every position each vehicle sent (10 per second of its
  clock) was heard;
* group commands address each vehicle and only it: a different DISARM_DELAY set on
  each, a different mission uploaded to each (all at once), mode GUIDED on all; the
  vehicles' own reports (heartbeats, a pymavlink monitor's mission download) agree;
* a parameter download from every vehicle completes (bounded: a few lists in flight at
  once), each with its own values.
"""

import time

import pytest
from pymavlink import mavutil

from gcs.link.codec import mavlink
from gcs.mission_item import MissionItem, renumber
from tests.system.gcs.support import wait_until
from tests.system.harness import free_udp_port_block

pytestmark = pytest.mark.timeout(120)

COUNT = 100
WINDOW = 5.0


def download_mission_directly(port, sysid, timeout=10.0):
    """The mission of the vehicle listening on `port`, by pymavlink alone (no gcs code):
    MISSION_REQUEST_LIST, MISSION_REQUEST_INT per item, MISSION_ACK. Returns the z values."""
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=251,
                                      dialect="ardupilotmega")
    try:
        deadline = time.monotonic() + timeout

        def ask(send, kind, ok):
            while time.monotonic() < deadline:
                send()
                msg = conn.recv_match(type=kind, blocking=True, timeout=0.3)
                while msg is not None and not ok(msg):
                    msg = conn.recv_match(type=kind, blocking=True, timeout=0.3)
                if msg is not None:
                    return msg
            raise AssertionError(f"vehicle {sysid} on port {port}: no {kind}")

        def mine(m):
            return m.get_srcSystem() == sysid and m.target_system == 251

        conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        count = ask(lambda: conn.mav.mission_request_list_send(sysid, 1, 0), "MISSION_COUNT", mine).count
        zs = [ask(lambda seq=seq: conn.mav.mission_request_int_send(sysid, 1, seq, 0),
                  "MISSION_ITEM_INT", lambda m, seq=seq: mine(m) and m.seq == seq).z
              for seq in range(count)]
        conn.mav.mission_ack_send(sysid, 1, mavlink.MAV_MISSION_ACCEPTED, 0)
        return zs
    finally:
        conn.close()


def mission_for(sysid, home):
    lat, lon, alt = home
    items = [MissionItem(frame=mavlink.MAV_FRAME_GLOBAL, x=lat, y=lon, z=alt)]
    items += [MissionItem(x=round((lat + 1e-4 * k) * 1e7) / 1e7, y=round((lon + 1e-4 * sysid) * 1e7) / 1e7,
                          z=float(sysid) + k) for k in (1, 2)]
    return renumber(items)


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_hundred_vehicles_tracked_commanded_and_every_parameter_list_downloaded(
        autopilot, ground_station, gcs_port):
    base = free_udp_port_block(COUNT)  # vehicle i also listens on base + i (pymavlink reads there)
    ap = autopilot("heli", sysid=1, speedup=1.0,
                   links=[f"udpout:127.0.0.1:{gcs_port}", f"udpin:127.0.0.1:{base}"],
                   extra=["--count", str(COUNT), "--no-logs"])
    gs = ground_station(f"udpin:127.0.0.1:{gcs_port}", stream_rate=None)
    ids = list(range(1, COUNT + 1))
    wait_until(lambda: gs.vehicles() == ids, 60, f"{COUNT} vehicles heard")

    last, stamps = {}, {}

    async def track():
        def on_message(msg):
            if msg.get_type() == "GLOBAL_POSITION_INT":
                s = msg.get_srcSystem()
                last[s] = time.monotonic()
                stamps.setdefault(s, []).append(msg.time_boot_ms)
        return gs.core.hub.subscribe(on_message)

    sub = gs.call(track())
    wait_until(lambda: len(last) == COUNT, 10, "positions from every vehicle")
    start, worst, behind = time.monotonic(), 0.0, 0.0
    first = {s: len(stamps[s]) for s in ids}
    while time.monotonic() - start < WINDOW:
        now = time.monotonic()
        worst = max(worst, max(now - last[s] for s in ids))
        newest = max(stamps[s][-1] for s in ids)
        behind = max(behind, max(newest - stamps[s][-1] for s in ids) / 1000.0)
        time.sleep(0.1)  # the sampling period of the window
    elapsed = time.monotonic() - start
    sub.cancel()
    # positions per second of the vehicles' own clock: 10 Hz sent, all of them heard
    rates = {}
    for s in ids:
        window = stamps[s][first[s]:]
        rates[s] = (len(window) - 1) / ((window[-1] - window[0]) / 1000.0)
    realtime = (stamps[1][-1] - stamps[1][first[1]]) / 1000.0 / elapsed
    print(f"swarm at {realtime:.2f}x real time; oldest position {worst:.2f} s wall, "
          f"{behind:.2f} s of vehicle time behind the newest")
    assert behind < 1.0, f"a vehicle's position was {behind:.2f} vehicle s behind the others"
    assert min(rates.values()) >= 9.0, sorted(rates.items(), key=lambda kv: kv[1])[:5]
    if realtime > 0.9:  # the swarm held real time (on a machine not shared at the moment)
        assert worst < 1.0, f"a vehicle's position was {worst:.2f} s old"

    group = gs.group(ids)
    # a different value to each vehicle, all at once
    delays = {s: 10 + s % 50 for s in ids}
    sets = group.each(lambda v: v.params.set("DISARM_DELAY", delays[v.system_id]))
    assert sets.ok, sets.summary("set DISARM_DELAY")
    # a different mission to each, all at once
    homes = {}
    for s in ids:
        v = gs.vehicle(s)
        wait_until(lambda v=v: v.state.has_home, 20, f"home of vehicle {s}")
        st = v.state
        homes[s] = (st.home_latitude_deg, st.home_longitude_deg, st.home_altitude_msl)
    missions = {s: mission_for(s, homes[s]) for s in ids}
    uploaded = group.upload_missions(missions)
    assert uploaded.ok and set(uploaded.succeeded.values()) == {3}, uploaded.summary("upload")
    modes = group.set_mode("GUIDED")
    assert modes.ok, modes.summary("mode GUIDED")

    # the vehicles' own word: heartbeats in GUIDED (monitor link), missions read by pymavlink
    # on each vehicle's own port
    since = ap.monitor.mark()
    for s in ids:
        beat = ap.monitor.wait_for("HEARTBEAT", lambda m, s=s: m.get_srcSystem() == s, 10, since)
        assert beat.custom_mode == 4, f"vehicle {s} in mode {beat.custom_mode}"
    for s in (1, 37, 100):
        assert download_mission_directly(base + s - 1, s)[1:] == [it.z for it in missions[s][1:]]

    # every parameter list, from every vehicle
    params = group.download_params()
    assert params.ok, params.summary("parameter download")
    sizes = {len(p) for p in params.succeeded.values()}
    assert len(sizes) == 1 and sizes.pop() > 50
    assert {s: p["DISARM_DELAY"].value for s, p in params.succeeded.items()} == delays
    # and the ground station's view of modes agrees for all 100
    assert all(gs.vehicle(s).state.mode == "GUIDED" for s in ids)
