"""Fixtures of the system tests: the real ``autopilot`` process and free UDP ports.

``start_autopilot(frame=..., client_ports=..., args=...)`` starts
``python -m autopilot.cli`` with a :class:`~tests.system.harness.Monitor` link,
waits (with a deadline) for its first HEARTBEAT and returns the
:class:`~tests.system.harness.AutopilotProcess`. At the end of the test every
process it started gets SIGTERM and must exit with status 0 and no traceback on
stderr; a failure there is reported as a test error.
"""

from __future__ import annotations

import pytest

from .harness import AutopilotProcess, free_udp_port, stop_all


@pytest.fixture
def udp_port():
    """A free UDP port on 127.0.0.1 (for a ground station under test to listen on)."""
    return free_udp_port()


@pytest.fixture
def start_autopilot(tmp_path):
    """Factory: start an autopilot process; all are stopped and checked at teardown."""
    started: list[AutopilotProcess] = []

    def start(frame: str = "heli", **options) -> AutopilotProcess:
        ap = AutopilotProcess(tmp_path / "autopilot", frame=frame, **options)
        started.append(ap)
        return ap

    yield start
    stop_all(started)
