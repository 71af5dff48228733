"""Serial link end to end: the autopilot and the ground station on two real ttys at 57600.

Two pseudo-terminals (``os.openpty``) are joined by a thread copying bytes between their
master sides, so the autopilot (``--mavlink /dev/pts/N,57600``) and the ground station
(``serial:/dev/pts/M:57600``) each open a real tty with pyserial. A pty does not enforce
the baud rate it is set to (bytes pass at memory speed), so the joining thread paces
each direction at 57600 baud (10 bits a byte) with a small FIFO, as a telemetry radio
would; the vehicle runs in real time, because its telemetry at ten times real time is
more than 57600 baud can carry. Over this link a full parameter download and a
100-item mission upload and download complete and match the vehicle's own copy.
"""

import os
import select
import threading
import time
import tty

import pytest

from gcs.files.tlog import read_tlog
from tests.system.gcs.support import (f32, make_mission, message_values, mission_differences,
                                      wire_values)

pytestmark = pytest.mark.timeout(120)

BAUD = 57600


class PacedPtyPair:
    """Two ptys whose masters are joined by a thread, paced at `baud` each way.

    Attributes
    ----------
    paths : tuple of str
        The two slave ttys (/dev/pts/N).
    carried : dict
        Bytes delivered per direction (``"a>b"``, ``"b>a"``).
    """

    def __init__(self, baud=BAUD, fifo=64, buffer=8192):
        self.baud, self.fifo, self.buffer = baud, fifo, buffer
        self._masters, self._slaves = [], []
        for _ in range(2):
            master, slave = os.openpty()
            tty.setraw(slave)  # no echo, no line discipline before pyserial opens it
            os.set_blocking(master, False)
            self._masters.append(master)
            self._slaves.append(slave)  # held open: a master reads EIO with no slave open
        self.paths = tuple(os.ttyname(s) for s in self._slaves)
        self.carried = {"a>b": 0, "b>a": 0}
        self.max_rate = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="pty-pair", daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(2)
        for fd in self._masters + self._slaves:
            os.close(fd)

    def _run(self):
        a, b = self._masters
        peer = {a: b, b: a}
        queue = {a: bytearray(), b: bytearray()}  # bytes waiting to be written to that master
        tokens = {a: 0.0, b: 0.0}
        name = {b: "a>b", a: "b>a"}
        per_second = self.baud / 10.0
        last = time.monotonic()
        window = [last, {a: 0, b: 0}]  # for the highest one-second throughput seen
        while not self._stop.is_set():
            busy = any(queue.values())
            # a side is read only while its direction has room: like a UART at this baud
            # rate, a full line pushes back on the writer (its tty buffer fills and its
            # writes come up short) instead of cutting frames in the middle
            open_ = [fd for fd in (a, b) if len(queue[peer[fd]]) < self.buffer]
            readable, _, _ = select.select(open_, [], [], 0.002 if busy else 0.05)
            for fd in readable:
                out = queue[peer[fd]]
                room = self.buffer - len(out)
                try:
                    data = os.read(fd, min(4096, room))
                except (BlockingIOError, OSError):
                    continue
                out += data
            now = time.monotonic()
            for fd in (a, b):
                tokens[fd] = min(self.fifo, tokens[fd] + (now - last) * per_second)
                n = min(int(tokens[fd]), len(queue[fd]))
                if n:
                    try:
                        written = os.write(fd, bytes(queue[fd][:n]))
                    except (BlockingIOError, OSError):
                        written = 0
                    del queue[fd][:written]
                    tokens[fd] -= written
                    self.carried[name[fd]] += written
                    window[1][fd] += written
            last = now
            if now - window[0] >= 1.0:
                self.max_rate = max(self.max_rate, *(n / (now - window[0]) for n in window[1].values()))
                window[:] = [now, {a: 0, b: 0}]


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_params_and_mission_round_trip_over_a_57600_baud_tty(autopilot, ground_station, capsys,
                                                              tmp_path):
    with PacedPtyPair() as ptys:
        vehicle_tty, gcs_tty = ptys.paths
        # the ground station listens first, so it reads the vehicle's stream from its start
        gs = ground_station(f"serial:{gcs_tty}:{BAUD}", tlog=tmp_path / "serial.tlog")
        ap = autopilot("heli", links=[f"{vehicle_tty},{BAUD}"], speedup=1.0)
        reference = ap.monitor.param_list(1)
        v = gs.vehicle(1, timeout=15)
        state = v.wait_for(lambda s: s.has_home, 15, "HOME_POSITION")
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
        link = gs.core.hub.links[0]
        counters = link.counters

    gs.close()  # flush the tlog
    with capsys.disabled():
        print(f"\n[serial {BAUD} baud via ptys {vehicle_tty} <-> {gcs_tty}] {len(params)} params "
              f"{t_params:.2f} s, 100-item upload {t_upload:.2f} s, download {t_download:.2f} s; "
              f"carried {ptys.carried}, peak {ptys.max_rate:.0f} B/s, "
              f"GCS framer discarded {counters.bad_bytes} bytes")

    count = next(iter(reference.values())).param_count
    assert len(params) == count
    for index, msg in reference.items():
        p = params[msg.param_id]
        assert (p.index, p.type, f32(p.value)) == (index, msg.param_type, f32(msg.param_value))
    assert not mission_differences(mission[1:], downloaded[1:])
    raw = ap.monitor.download_mission(1)
    assert [message_values(m) for m in raw[1:]] == [wire_values(it) for it in mission[1:]]

    assert link.transport.description == f"serial {gcs_tty} @ {BAUD}"
    # whole packets only: the vehicle drops what the full line cannot take, never half a frame
    assert (counters.bad_bytes, counters.bad_frames) == (0, 0)
    assert ptys.max_rate <= BAUD / 10 * 1.05  # and the pacing held

    # no duplicate chains: each spurious retransmission costs one extra request, not one per
    # item for the rest of the upload (that was 469 requests for 100 items before the fix)
    requests = [m for _, m in read_tlog(gs.tlog_path) if m.get_type() == "MISSION_REQUEST_INT"
                and m.get_srcSystem() == 1]
    assert len(requests) < 150, f"{len(requests)} MISSION_REQUEST_INT for a 100-item upload"
