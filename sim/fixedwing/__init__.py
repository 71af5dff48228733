"""Fixed-wing airframe: Aerosonde-class UAV with Beard & McLain's nonlinear model.

State (17): ``pn pe pd`` (m, NED), ``u v w`` (m/s, body), ``qw qx qy qz``
(body to NED), ``p q r`` (rad/s), then the actual deflections ``delta_e
delta_a delta_r`` (rad) and throttle ``delta_t`` (0..1). Commands (4):
``elevator aileron rudder`` (rad), ``throttle`` (0..1), clipped and lagged
by the actuators.

``AIRFRAME.initial_state(params)`` is trimmed level flight at 25 m/s, 100 m,
heading north; :func:`ground_state` gives the vehicle at rest on its gear.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from sim.airframe import Airframe
from sim.fixedwing.derivatives import DimensionalDerivatives, aero_derivatives
from sim.fixedwing.model import ACTUATOR_STATE_NAMES, INPUT_NAMES, advance, derivative, derivative_into
from sim.fixedwing.params import FixedWingParams, pack
from sim.fixedwing.trim import Trim, ground_state, trim_level, trim_turn
from sim.rigid_body import RIGID_STATE_NAMES

__all__ = [
    "AIRFRAME", "FixedWingParams", "Trim", "DimensionalDerivatives", "trim_level", "trim_turn",
    "ground_state", "aero_derivatives", "initial_state", "derivative", "derivative_into", "pack",
]

DEFAULT_AIRSPEED = 25.0  # m/s, the Aerosonde trim speed of the reference model
DEFAULT_ALTITUDE = 100.0  # m


@lru_cache(maxsize=64)
def _cached_trim_state(params: FixedWingParams, airspeed: float, altitude: float,
                       heading: float) -> np.ndarray:
    return trim_level(params, airspeed=airspeed, altitude=altitude, heading=heading).state


def initial_state(params: FixedWingParams | None = None, airspeed: float = DEFAULT_AIRSPEED,
                  altitude: float = DEFAULT_ALTITUDE, heading: float = 0.0) -> np.ndarray:
    """Trimmed level flight (the plane usually starts airborne).

    Cached per parameter set, so a batch of identical vehicles trims once.

    Returns
    -------
    ndarray, shape (17,)
    """
    params = FixedWingParams() if params is None else params
    return _cached_trim_state(params, float(airspeed), float(altitude), float(heading)).copy()


_defaults = FixedWingParams()
AIRFRAME = Airframe(
    name="plane",
    state_names=RIGID_STATE_NAMES + ACTUATOR_STATE_NAMES,
    input_names=INPUT_NAMES,
    input_limits=((-_defaults.max_elevator, _defaults.max_elevator),
                  (-_defaults.max_aileron, _defaults.max_aileron),
                  (-_defaults.max_rudder, _defaults.max_rudder),
                  (0.0, 1.0)),
    derivative=derivative,
    derivative_into=derivative_into,
    advance=advance,
    params_type=FixedWingParams,
    pack=pack,
    initial_state=initial_state,
)
del _defaults
