"""A short physics demonstration: the helicopter's hover and the plane's level flight.

Prints the hover trim and its modes, the open-loop hover's response to a small
gust, and a minute of open-loop level flight of the Aerosonde through a
1 − cosine gust (its phugoid), with how much faster than real time the physics
ran. Closed-loop flight is the autopilot's job.

    python -m sim.demo
"""

from __future__ import annotations

import time

import numpy as np

from sim.airframe import get_airframe
from sim.fixedwing import trim_level
from sim.helicopter import trim_hover
from sim.linearize import linearize
from sim.rigid_body import PD, PE, PN, U, V, W
from sim.vehicle import Vehicle
from sim.wind import GustConfig, WindConfig, WindField

__all__ = ["main"]

DT = 0.0025


def _hover_summary() -> list[str]:
    heli = get_airframe("heli")
    params = heli.with_params(yaw_gyro=0.0)
    trim = trim_hover(params)
    model = linearize(heli, params, trim.state, trim.command).select(
        ["u", "v", "w", "p", "q", "r", "roll", "pitch", "a_s", "b_s"])
    modes = sorted(np.linalg.eigvals(model.A), key=lambda z: (-abs(z.imag), z.real))
    trim_gyro = trim_hover(heli.default_params())
    vehicle = Vehicle(heli, state=trim_gyro.state, dt=DT)
    start = vehicle.state[[PN, PE, PD]].copy()
    gust = WindField(WindConfig(gusts=(GustConfig(start_time=0.5, length=0.5, amplitude=0.5, axis="north",
                                                   speed=1.0),)), dt=DT)
    drifts = []
    for _ in range(int(10.0 / DT)):
        vehicle.step(trim_gyro.command, gust.update(DT))
        drifts.append(np.linalg.norm(vehicle.state[[PN, PE, PD]] - start))
    lines = [
        "Helicopter (X-Cell-class truth model) at hover:",
        f"  trim collective {np.degrees(trim.collective_pitch):.2f} deg, roll {np.degrees(trim.roll):.2f} deg, "
        f"residual {trim.residual:.1e}",
        "  modes without the yaw gyro: " + ", ".join(_format_mode(z) for z in modes if z.imag >= 0),
        f"  open loop from trim, 0.5 m/s gust: drift {drifts[int(2 / DT)]:.2f} m at 2 s, "
        f"{drifts[-1]:.2f} m at 10 s (hover needs feedback)",
    ]
    return lines


def _format_mode(z: complex) -> str:
    return f"{z.real:.3f}{z.imag:+.2f}j" if abs(z.imag) > 1e-9 else f"{z.real:.3f}"


def _cruise_summary(seconds: float = 60.0) -> list[str]:
    plane = get_airframe("plane")
    trim = trim_level(plane.default_params(), airspeed=25.0, altitude=100.0)
    # The paper's 120 m gust length at 172 m/s, scaled to the Aerosonde's speed.
    wind = WindField(WindConfig(gusts=(GustConfig(start_time=10.0, length=120.0 * 25.0 / 172.0, amplitude=2.0,
                                                  axis="w", speed=25.0, shape="rise_fall"),)), dt=DT)
    vehicle = Vehicle(plane, state=trim.state, dt=DT)
    altitudes, airspeeds = [], []
    wall = time.perf_counter()
    for _ in range(int(seconds / DT)):
        x = vehicle.step(trim.command, wind.update(DT, vehicle.state))
        altitudes.append(-x[PD])
        airspeeds.append(float(np.linalg.norm(x[[U, V, W]])))
    wall = time.perf_counter() - wall
    alt = np.array(altitudes)
    return [
        "Aerosonde, trimmed level flight at 25 m/s, 100 m, open loop:",
        f"  trim alpha {np.degrees(trim.alpha):.2f} deg, elevator {trim.command[0]:.3f} rad, "
        f"throttle {trim.command[3]:.3f}",
        f"  {seconds:.0f} s through a 2 m/s 1-cos gust pulse on the body w axis at 10 s (the phugoid answers):",
        f"  altitude {alt.min():.1f}..{alt.max():.1f} m, body speed {min(airspeeds):.1f}..{max(airspeeds):.1f} m/s",
        f"  physics + wind ran {seconds / wall:.0f}x faster than real time",
    ]


def main() -> None:
    for line in _hover_summary() + [""] + _cruise_summary():
        print(line)


if __name__ == "__main__":
    main()
