"""Navigation filters compared on identical recorded sensor streams.

One helicopter flight per noise case is recorded once: take-off to 10 m, a
quarter turn, a hover, a 30 m transit with a climb, a hover, in light Dryden
turbulence, controlled on the *truth* estimator so the flight does not depend on
the filters under test. Every :class:`~autopilot.hal.SensorFrame` and the true
state are kept; each filter (complementary, EKF, H∞) then replays the same
frames offline. Cases:

* ``white``: the default sensor models (white noise, random-walk biases);
* ``coloured``: Gauss–Markov IMU noise (gyro 0.005 rad/s, accel 0.15 m/s², τ 2 s),
  coloured GPS position/velocity noise (τ 10 s / 3 s) and baro (0.4 m, τ 3 s);
* ``vibration``: main-rotor vibration at 25 Hz (1500 rpm) with its 2/rev
  harmonic: accel 3/3/6 m/s², gyro 0.05/0.05/0.02 rad/s;
* ``gps_steps``: multipath-like GPS position steps (σ 2 m, 0.1 per s, mean 5 s);
* ``mag_ramp``: a hard-iron offset ramping 0.1 µT/s (to 5 µT, ≈ 14° on a 21 µT
  horizontal field, by the end);
* ``gps_outage``: default sensors in calm air, no GPS fix from 26 s to 56 s (the
  end of the hover, the transit and the start of the second hover); the EKF is
  also replayed without its rotor-flapping airspeed (``EK_FLAP_USE`` 0, "EKF, INS only").

The flight code's actuator commands are recorded with the frames and handed to
the filters that take them (``set_controls``), as the flight controller does.

Errors after the first 10 s (alignment and take-off excluded): attitude
per axis (deg) and position (m) in the simulator frame, with the GPS receiver's
own slow Gauss–Markov drift removed (no GPS-aided filter can see it; the
multipath steps are not removed, they are the test). CPU: wall-clock µs per
``update`` on this host. Prints a table, then one JSON line.

    python -m bench.estimation [--seconds 70] [--seed 31] [--cases white,coloured]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from dataclasses import dataclass

import numpy as np

__all__ = ["CASES", "record", "replay", "main"]

WARMUP = 10.0  # s excluded from the statistics (alignment, take-off)


def _cases():
    from sim.sensors import BaroConfig, GpsConfig, ImuConfig, MagConfig

    return {
        "white": {},
        "coloured": dict(
            imu_config=ImuConfig(gyro_colored_sigma=0.005, gyro_colored_tau=2.0,
                                 accel_colored_sigma=0.15, accel_colored_tau=2.0),
            gps_config=GpsConfig(noise_tau=10.0, velocity_noise_tau=3.0),
            baro_config=BaroConfig(colored_sigma=0.4, colored_tau=3.0)),
        "vibration": dict(imu_config=ImuConfig(vibration_frequency=25.0, vibration_accel=(3.0, 3.0, 6.0),
                                               vibration_gyro=(0.05, 0.05, 0.02),
                                               vibration_harmonics=(0.5,))),
        "gps_steps": dict(gps_config=GpsConfig(step_rate=0.1, step_sigma=2.0, step_duration=5.0)),
        "mag_ramp": dict(mag_config=MagConfig(hard_iron_rate=(1.0e-7, 0.0, 0.0), hard_iron_ramp_start=20.0)),
        "gps_outage": dict(wind="", gps_config=GpsConfig(outage_start=26.0, outage_duration=30.0)),
    }


CASES = tuple(_cases())


@dataclass
class Recording:
    """Frames and truth of one flight."""

    case: str
    frames: list
    dt: float
    euler: np.ndarray        # (n, 3) true roll, pitch, yaw at each frame
    position: np.ndarray     # (n, 3) true NED position (sim frame)
    gps_drift: np.ndarray    # (n, 3) the receiver's slow drift (without multipath steps)
    controls: list           # (ActuatorCommand, airborne) the flight code sent after each frame
    home: tuple
    declination: float


def record(case: str, seconds: float = 70.0, seed: int = 31) -> Recording:
    """Fly the scripted helicopter flight with sensor case ``case`` and keep everything."""
    from autopilot.flight.vecmath import euler_from_quat
    from autopilot.runner import Runner, RunnerConfig

    options = {"wind": "dryden:light", **_cases()[case]}
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, seed=seed, estimator="truth",
                                 **options))
    fc = runner.flight
    frames, euler, pos, drift, controls = [], [], [], [], []
    script = [
        (2.0, lambda: (fc.set_mode(4), fc.arm(), fc.takeoff(10.0))),
        (14.0, lambda: _hold(fc, math.radians(90.0))),
        (24.0, lambda: fc.set_mode(5)),
        (34.0, lambda: (fc.set_mode(4), fc.set_position_target(30.0, 20.0, -14.0, None, None, None, None))),
        (52.0, lambda: fc.set_mode(5)),
    ]
    update = fc.update

    def recording(frame, dt):
        # Called by Runner.step between sensing and physics: the truth is that of
        # the frame's instant.
        frames.append(frame)
        euler.append(euler_from_quat(runner.true_quaternion))
        pos.append(runner.true_position_ned)
        d, m = runner.gps.drift, runner.gps.multipath
        drift.append((d[0] - m[0], d[1] - m[1], d[2]))
        command = update(frame, dt)
        controls.append((command, not fc.land_detector.landed))
        return command

    fc.update = recording
    for _ in range(int(round(seconds / runner.dt_control))):
        while script and runner.time >= script[0][0] - 1e-9:
            script.pop(0)[1]()
        runner.step()
    return Recording(case, frames, runner.dt_control, np.array(euler), np.array(pos), np.array(drift),
                     controls, runner.config.home, runner.mag.config.declination)


def _hold(fc, yaw):
    p = fc.status().position_ned
    return fc.set_position_target(p[0], p[1], p[2], None, None, None, yaw)


def replay(rec: Recording, kind: int, overrides: dict | None = None) -> dict:
    """Run estimator ``AHRS_EKF_TYPE`` ``kind`` (parameters ``overrides``) on the recorded frames."""
    from autopilot.flight import flight_param_groups
    from autopilot.flight.estimator import make_estimator
    from autopilot.flight.geo import GeoReference
    from autopilot.flight.vecmath import wrap_pi
    from autopilot.params import ParamStore

    params = ParamStore(flight_param_groups("heli"))
    params.set("COMPASS_DEC", rec.declination, persist=False)
    for name, value in (overrides or {}).items():
        params.set(name, value, persist=False)
    est = make_estimator(params, rate=1.0 / rec.dt, kind=kind)
    feed = getattr(est, "set_controls", None)
    sim_origin = GeoReference(*rec.home)
    att, pos = [], []
    cpu = 0.0
    first = int(round(WARMUP / rec.dt))
    for i, frame in enumerate(rec.frames):
        t0 = time.perf_counter()
        nav = est.update(frame, rec.dt)
        if feed is not None:
            feed(*rec.controls[i])
        cpu += time.perf_counter() - t0
        if i < first or nav.origin is None:
            continue
        att.append([wrap_pi(a - b) for a, b in zip((nav.roll, nav.pitch, nav.yaw), rec.euler[i])])
        ned = sim_origin.to_ned(*nav.origin.to_geodetic(*nav.position_ned))
        pos.append(np.subtract(ned, rec.position[i]) - rec.gps_drift[i])
    att = np.degrees(np.array(att))
    pos = np.array(pos)
    return dict(
        att_rms=np.sqrt(np.mean(att ** 2, axis=0)).round(3).tolist(),
        att_max=np.abs(att).max(axis=0).round(2).tolist(),
        pos_rms=np.sqrt(np.mean(pos ** 2, axis=0)).round(3).tolist(),
        pos_max=np.abs(pos).max(axis=0).round(2).tolist(),
        us_per_update=round(1e6 * cpu / len(rec.frames), 1),
    )


FILTER_NAMES = {0: "complementary", 2: "EKF", 10: "H∞"}
# Extra replays per case: (name, AHRS_EKF_TYPE, parameter overrides).
VARIANTS = {"gps_outage": [("EKF, INS only", 2, {"EK_FLAP_USE": 0})]}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=70.0)
    parser.add_argument("--seed", type=int, default=31)
    parser.add_argument("--cases", default=",".join(CASES))
    args = parser.parse_args(argv)
    results: dict = {}
    print(f"{'case':10s} {'filter':13s} {'att RMS r/p/y deg':>22s} {'att max':>19s} "
          f"{'pos RMS n/e/d m':>20s} {'pos max':>19s} {'µs/upd':>7s}")
    for case in args.cases.split(","):
        rec = record(case, args.seconds, args.seed)
        results[case] = {}
        runs = [(name, kind, None) for kind, name in FILTER_NAMES.items()] + VARIANTS.get(case, [])
        for name, kind, overrides in runs:
            r = replay(rec, kind, overrides)
            results[case][name] = r
            fmt = lambda v: "/".join(f"{x:.2f}" for x in v)
            print(f"{case:10s} {name:13s} {fmt(r['att_rms']):>22s} {fmt(r['att_max']):>19s} "
                  f"{fmt(r['pos_rms']):>20s} {fmt(r['pos_max']):>19s} {r['us_per_update']:7.0f}")
    summary = dict(bench="estimation", seconds=args.seconds, seed=args.seed, host=platform.node(),
                   python=platform.python_version(), results=results)
    print(json.dumps(summary, ensure_ascii=False))
    return summary


if __name__ == "__main__":
    main()
