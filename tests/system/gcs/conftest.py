"""Fixtures of the ground-station acceptance tests: the real autopilot, a ground station.

``autopilot(frame=..., sysid=..., links=[...], ...)`` starts ``python -m autopilot.cli``
on free loopback ports (plus a monitor link of its own), waits with a deadline for its
first HEARTBEAT and returns the :class:`~tests.system.gcs.support.AutopilotProcess`.
At teardown every process it started gets SIGTERM and must exit with status 0 and no
traceback; anything else fails the test. ``ground_station(url, ...)`` opens an
in-process `gcs.api.GroundStation`, closed at teardown.
"""

import pytest

from gcs.api import connect
from tests.system.gcs.support import AutopilotProcess, free_udp_port
from tests.system.harness import stop_all


@pytest.fixture
def gcs_port():
    """A free UDP port for the ground station to listen on."""
    return free_udp_port()


@pytest.fixture
def autopilot(tmp_path):
    """Factory: start a ready autopilot process; all are stopped and checked at teardown."""
    started = []

    def start(frame="heli", sysid=1, links=(), **options):
        ap = AutopilotProcess(tmp_path / "autopilot", frame=frame, sysid=sysid, links=links,
                              **options)
        started.append(ap)
        ap.wait_ready()
        return ap

    yield start
    stop_all(started)


@pytest.fixture
def ground_station():
    """Factory: an in-process ground station on the given connection string(s)."""
    opened = []

    def open_gs(urls, **kwargs):
        gs = connect(urls, **kwargs)
        opened.append(gs)
        return gs

    yield open_gs
    for gs in opened:
        gs.close()
