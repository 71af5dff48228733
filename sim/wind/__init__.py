"""Wind for the airframes: steady wind, 1 − cosine gusts, Dryden turbulence.

:class:`WindField` composes them into the 6-number wind input (NED wind, then
body-axis wind, m/s).
"""

from sim.wind.dryden import DrydenConfig, DrydenTurbulence, low_altitude_turbulence
from sim.wind.field import WindConfig, WindField
from sim.wind.gust import DiscreteGust, GustConfig, gust_profile
from sim.wind.steady import SteadyWind, SteadyWindConfig, steady_wind_ned

__all__ = [
    "DrydenConfig",
    "DrydenTurbulence",
    "low_altitude_turbulence",
    "WindConfig",
    "WindField",
    "DiscreteGust",
    "GustConfig",
    "gust_profile",
    "SteadyWind",
    "SteadyWindConfig",
    "steady_wind_ned",
]
