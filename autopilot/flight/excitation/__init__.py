"""In-flight excitation signals for system identification: pure ``sample(t)`` generators.

:mod:`.chirp` is ArduPilot's exponential chirp, :mod:`.sweep` the thesis's linear
sweep, :mod:`.doublet` and :mod:`.multistep` (3-2-1-1) square-pulse inputs;
:mod:`.setup` holds the ``SID_*`` parameters, the axis table and the checks. None of
them performs I/O; :mod:`autopilot.flight.sysid` runs them in flight.
"""

from autopilot.flight.excitation.chirp import Chirp, raised_cosine_window
from autopilot.flight.excitation.doublet import Doublet
from autopilot.flight.excitation.multistep import MULTISTEP_3211, PulseTrain
from autopilot.flight.excitation.setup import (HELI_AXES, PLANE_AXES, Axis, SignalType, SystemIdSetup,
                                               axes_for, axis_limit, build_signal, check_setup,
                                               sid_params)
from autopilot.flight.excitation.sweep import LinearSweep

__all__ = [
    "Chirp", "LinearSweep", "Doublet", "PulseTrain", "MULTISTEP_3211", "raised_cosine_window",
    "SignalType", "Axis", "HELI_AXES", "PLANE_AXES", "axes_for", "SystemIdSetup", "sid_params",
    "build_signal", "check_setup", "axis_limit",
]
