"""Controllers: PID, the helicopter cascade and track shaping, the plane's TECS and L1."""

from autopilot.flight.control.pid import Pid, PidGains, pid_specs

__all__ = ["Pid", "PidGains", "pid_specs"]
