"""Physics speed: skyloop's airframes against JSBSim's c172x, side by side in one run.

Single-vehicle steps per second (one Python call per step, as the vehicle runner
uses it) and batched vehicle-steps per second for N = 1, 100, 1000, each at the
runner's physics step (400 Hz), next to JSBSim stepping its c172x at the same rate.
Also the IMU model's per-call cost (a fresh sample every call, from the trimmed
hover state), against the same JSBSim step and against one heli physics step.
Prints a table, then one JSON line with every figure, the ratios and the 1-minute
load average (the machine is shared).

    python -m bench.sim_speed [--seconds 2]
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import json
import os
import platform
import tempfile
import time

import numpy as np

from sim.airframe import get_airframe
from sim.sensors.imu import Imu
from sim.vehicle import N_WIND, Batch, Vehicle

__all__ = ["main"]

DT = 1.0 / 400.0
BATCH_SIZES = (1, 100, 1000)


def _trimmed(name):
    airframe = get_airframe(name)
    params = airframe.default_params()
    if name == "heli":
        from sim.helicopter import trim_hover

        trim = trim_hover(params)
    else:
        from sim.fixedwing import trim_level

        trim = trim_level(params, airspeed=25.0, altitude=100.0)
    return airframe, trim.state, trim.command


def _rate(step, seconds):
    """Calls per second of ``step`` over about ``seconds`` (after a warm-up call)."""
    step()
    calls, start = 0, time.perf_counter()
    while True:
        for _ in range(200):
            step()
        calls += 200
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return calls / elapsed


def measure_single(name, seconds):
    airframe, x0, u0 = _trimmed(name)
    vehicle = Vehicle(airframe, state=x0, dt=DT)
    return _rate(lambda: vehicle.step(u0), seconds)


def measure_batch(name, n, seconds):
    airframe, x0, u0 = _trimmed(name)
    batch = Batch(airframe, n, states=np.tile(x0, (n, 1)), dt=DT)
    commands = np.tile(u0, (n, 1))
    return n * _rate(lambda: batch.step(commands), seconds)


def measure_imu(seconds):
    """IMU reads per second, each one a new sample (time moves one IMU period per call)."""
    airframe, x0, u0 = _trimmed("heli")
    xdot = airframe.derivative(x0, u0, airframe.pack(airframe.default_params()), np.zeros(N_WIND))
    imu = Imu(seed=0)
    period, ticks = 1.0 / imu.config.rate, itertools.count()
    return _rate(lambda: imu.read(next(ticks) * period, x0, xdot), seconds)


def measure_jsbsim(seconds):
    import jsbsim

    # c172x writes a CSV log into the working directory: keep it out of the tree.
    with tempfile.TemporaryDirectory() as scratch, contextlib.chdir(scratch):
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(0)
        fdm.load_model("c172x")
        fdm.disable_output()
        fdm.set_dt(DT)
        fdm["ic/h-sl-ft"] = 3000.0
        fdm["ic/vc-kts"] = 100.0
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        fdm["fcs/throttle-cmd-norm"] = 0.8
        return _rate(fdm.run, seconds)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="measuring time per figure")
    args = parser.parse_args(argv)
    jsb = measure_jsbsim(args.seconds)
    result = {"bench": "sim_speed", "dt": DT, "machine": f"{platform.machine()} {os.cpu_count()} cores",
              "date": time.strftime("%Y-%m-%d"), "load_average_1min": round(os.getloadavg()[0], 2),
              "jsbsim_c172x_steps_per_s": round(jsb)}
    print(f"{'case':34s} {'steps/s':>14s} {'× JSBSim':>9s}")
    print(f"{'JSBSim c172x (single)':34s} {jsb:14,.0f} {1.0:9.2f}")
    for name in ("heli", "plane"):
        single = measure_single(name, args.seconds)
        result[f"{name}_single_steps_per_s"] = round(single)
        result[f"{name}_single_ratio_jsbsim"] = round(single / jsb, 2)
        print(f"{name + ' single':34s} {single:14,.0f} {single / jsb:9.2f}")
        for n in BATCH_SIZES:
            rate = measure_batch(name, n, args.seconds)
            result[f"{name}_batch{n}_vehicle_steps_per_s"] = round(rate)
            result[f"{name}_batch{n}_ratio_jsbsim"] = round(rate / jsb, 2)
            print(f"{name + f' batch N={n} (vehicle-steps)':34s} {rate:14,.0f} {rate / jsb:9.2f}")
    imu = measure_imu(args.seconds)
    result["imu_read_per_s"] = round(imu)
    result["imu_read_us_per_call"] = round(1e6 / imu, 2)
    result["imu_read_ratio_jsbsim"] = round(imu / jsb, 2)
    # > 1: one IMU read costs less than one single-vehicle heli physics step.
    result["imu_read_ratio_heli_step"] = round(imu / result["heli_single_steps_per_s"], 2)
    print(f"{'IMU read (calls/s, fresh sample)':34s} {imu:14,.0f} {imu / jsb:9.2f}   "
          f"{1e6 / imu:.1f} µs/call, {result['imu_read_ratio_heli_step']:.2f}× heli single step")
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
