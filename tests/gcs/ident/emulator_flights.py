"""Identification flights on the emulator itself: real on-board ``.bin`` logs, truth known.

The autopilot flies the simulator in lockstep (in-process `autopilot.runner.Runner`,
no MAVLink links), with Dryden light turbulence and the simulated IMU's noise and bias;
the SID_* parameters are set through the runner's parameter store and each excitation
is started the way a pilot starts it (heli: SYSTEMID from LOITER; plane: aux 184 in a
flying mode). What the tests then read is only the log the on-board logger wrote.

Helicopter: the runs give their own SID_AXIS (the acceptance tests sweep the rate
loops, 7/8); identification uses the logged cyclic commands (RATE.ROut/POut, stick
units, exactly what the runner hands the simulator's servos) and the logged gyro
(IMU.GyrX/Y).

Plane: chirps of the height demand (SID_AXIS 23) or the elevator mixer (21) on a long
straight AUTO leg, the attitude loops and TECS closed around the airframe (the
stabilising loop of the seed paper). Each run records the mean airspeed the vehicle
measured, the operating point of the truth.

Tests may import ``autopilot`` and ``sim``; ``gcs`` never does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from autopilot.runner import Runner, RunnerConfig

__all__ = ["Run", "Flight", "fly_heli", "fly_plane", "LOITER", "SYSTEMID", "AUTO"]

LOITER, SYSTEMID, AUTO = 5, 25, 10
GUIDED_HELI = 4


@dataclass(frozen=True)
class Run:
    """One excitation: SID_* values and the log-clock span it ran over."""

    name: str
    sid: dict
    t0: float = math.nan
    t1: float = math.nan
    result: str = ""
    max_lean_deg: float = math.nan
    airspeed: float = math.nan  # mean of the airspeed the vehicle measured (m/s; NaN without a pitot)


@dataclass
class Flight:
    """A flight's log and what ran in it."""

    log: Path
    runs: list = field(default_factory=list)
    runner: Runner | None = None

    def run(self, name: str) -> Run:
        return next(r for r in self.runs if r.name == name)


def _set_sid(runner, values: dict) -> None:
    base = dict(abort_ang=0.0, abort_alt=10.0, t_fade_in=2.0, t_fade_out=1.0)
    base.update(values)
    for name, value in base.items():
        runner.params.set(f"SID_{name.upper()}", value, persist=False)


def _excite(runner, name, values, start, settle):
    fc = runner.flight
    _set_sid(runner, values)
    lean, speeds = 0.0, []
    outcome = start()
    if not outcome.ok:
        raise RuntimeError(f"{name}: excitation refused: {outcome.reason}")
    t0 = runner.time
    while fc.sysid.active and runner.time < t0 + values["t_rec"] + 5.0:
        runner.step(1)
        lean = max(lean, math.degrees(math.acos(max(-1.0, min(1.0, math.cos(fc.nav.roll) * math.cos(fc.nav.pitch))))))
        speeds.append(fc.nav.airspeed)
    run = Run(name, dict(values), t0, runner.time, fc.sysid.result, lean, sum(speeds) / max(len(speeds), 1))
    runner.run_for(settle)
    return run


def fly_heli(log_dir, runs, *, seed: int = 3, wind: str = "dryden:light", settle: float = 3.0) -> Flight:
    """Take off, LOITER at 10 m, fly every ``(name, sid_values)`` in SYSTEMID, land.

    Returns
    -------
    Flight
        The one log of the arming, and the runs with their log-clock spans.
    """
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, seed=seed, wind=wind,
                                 log_dir=str(log_dir)))
    fc = runner.flight
    if not runner.run_until(lambda r: fc.nav.health.ok and fc.home_set, timeout=10.0):
        raise RuntimeError("estimator never became healthy")
    for step in (fc.set_mode(GUIDED_HELI), fc.arm(), fc.takeoff(10.0)):
        if not step.ok:
            raise RuntimeError(f"take-off refused: {step.reason}")
    runner.run_until(lambda r: not fc.mode.taking_off, timeout=30.0)
    fc.set_mode(LOITER)
    runner.run_for(3.0)
    done = [_excite(runner, name, values, lambda: fc.set_mode(SYSTEMID), settle) for name, values in runs]
    fc.land()
    runner.run_until(lambda r: not fc.armed, timeout=60.0)
    runner.close()
    return Flight(Path(runner.logger.path), done, runner)


def fly_plane(log_dir, runs, *, seed: int = 7, wind: str = "dryden:light", settle: float = 8.0,
              mode: str = "AUTO", params: dict | None = None) -> Flight:
    """From trimmed level flight (airborne start), each ``(name, sid_values)`` started with
    aux 184.

    ``mode`` ``"FBWA"``: the attitude loops hold wings and pitch level and the throttle
    stays at ``TECS_THR_CRUISE`` (the seed paper's stabilising loop, and the airframe
    with a fixed throttle: what `sim.linearize` describes). ``"AUTO"``: a 20 km straight
    leg at the start height, TECS flying height and speed with the throttle too.
    ``params`` are set (not persisted) before take-off, e.g. ``TECS_THR_MIN`` =
    ``TECS_THR_MAX`` = ``TECS_THR_CRUISE`` to lock the throttle while TECS's pitch loop
    holds the height.

    Returns
    -------
    Flight
    """
    from autopilot.interface import MissionItem

    runner = Runner(RunnerConfig(frame="plane", links=(), lockstep=True, seed=seed, airborne=True, wind=wind,
                                 log_dir=str(log_dir)))
    fc = runner.flight
    for name, value in (params or {}).items():
        runner.params.set(name, value, persist=False)
    if not runner.run_until(lambda r: fc.nav.health.ok, timeout=10.0):
        raise RuntimeError("estimator never became healthy")
    if not fc.arm().ok:
        raise RuntimeError("plane did not arm")
    runner.run_for(3.0)
    if mode == "FBWA":
        runner.run_for(10.0)
        done = [_excite(runner, name, dict(values, abort_alt=values.get("abort_alt", 30.0)),
                        lambda: fc.aux_function(184, 2), settle) for name, values in runs]
        runner.close()
        return Flight(Path(runner.logger.path), done, runner)
    home = fc.home
    lat, lon, _ = home.to_geodetic(20000.0, 0.0, 0.0)
    items = [MissionItem(command=16, frame=0, lat_deg=home.lat_deg, lon_deg=home.lon_deg, alt=home.alt_amsl),
             MissionItem(command=16, frame=3, lat_deg=lat, lon_deg=lon, alt=fc.height_above_home())]
    outcome = fc.set_mission(items)
    if not outcome.ok:
        raise RuntimeError(f"mission refused: {outcome.reason}")
    # AUTO needs a converged position estimate (GPS innovations inside the gate).
    tries = []
    if not runner.run_until(lambda r: tries.append(fc.set_mode(AUTO)) or tries[-1].ok, timeout=30.0,
                            check_every=0.5):
        raise RuntimeError(f"AUTO refused: {tries[-1].reason}")
    runner.run_for(10.0)
    done = [_excite(runner, name, dict(values, abort_alt=values.get("abort_alt", 30.0)),
                    lambda: fc.aux_function(184, 2), settle) for name, values in runs]
    runner.close()
    return Flight(Path(runner.logger.path), done, runner)
