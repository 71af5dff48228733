"""Helicopter flight-test data from the simulator, where the truth is known.

The test pilot is a weak attitude PD on the true state (enough to hold hover
against the mildly unstable hover oscillation, weak enough that the sweep
dominates above ~1 rad/s); the sweep or doublet is added on one cyclic channel.
Physics at 400 Hz, Dryden turbulence (light), IMU gyro noise and bias. The
record holds what a flight log holds: the servo commands (RCOU), the gyro rates
(IMU/RATE) and the attitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.helicopter import AIRFRAME, HelicopterParams, LAT, LON, trim_hover
from sim.linearize import to_euler_state
from sim.rigid_body import P, Q
from sim.sensors import Imu
from sim.vehicle import Vehicle
from sim.wind.dryden import DrydenConfig, DrydenTurbulence

__all__ = ["FlightRecord", "fly", "log_sweep", "doublet", "DT", "TRUTH"]

DT = 0.0025  # s, physics step (400 Hz)
TRUTH = HelicopterParams()

# Weak attitude hold: stick per rad and per rad/s.
_K_ATT, _K_RATE = 0.4, 0.04
# Light turbulence near hover: the frozen-field model needs a nominal airspeed.
_TURBULENCE = DrydenConfig(sigma_u=0.3, sigma_v=0.3, sigma_w=0.2, length_u=30.0,
                           length_v=30.0, length_w=10.0, airspeed=5.0)


@dataclass(frozen=True)
class FlightRecord:
    """One simulated test point sampled at 400 Hz.

    Attributes
    ----------
    time : ndarray
        s from the start of the record.
    lat, lon : ndarray
        Cyclic servo commands (stick units, what the autopilot sends).
    p, q : ndarray
        Gyro roll and pitch rates (rad/s) with noise and bias.
    roll, pitch : ndarray
        True Euler angles (rad).
    trim : ndarray
        Trim command (4 sticks).
    """

    time: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    p: np.ndarray
    q: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    trim: np.ndarray


def log_sweep(t, f0, f1, duration, amplitude, fade=1.0):
    """Exponential sine sweep from f0 to f1 Hz with raised-cosine fades."""
    w0, w1 = 2 * math.pi * f0, 2 * math.pi * f1
    b = math.log(w1 / w0)
    phase = w0 * duration / b * (np.exp(b * t / duration) - 1.0)
    win = np.ones_like(t)
    up = t < fade
    win[up] = 0.5 * (1 - np.cos(math.pi * t[up] / fade))
    down = t > duration - fade
    win[down] = 0.5 * (1 - np.cos(math.pi * (duration - t[down]) / fade))
    win[(t < 0) | (t > duration)] = 0.0
    return amplitude * win * np.sin(phase)


def doublet(t, start, width, amplitude):
    """Symmetric doublet: +a for ``width`` s then −a for ``width`` s."""
    out = np.zeros_like(t)
    out[(t >= start) & (t < start + width)] = amplitude
    out[(t >= start + width) & (t < start + 2 * width)] = -amplitude
    return out


def fly(excitation_lat, excitation_lon, seed=0, turbulence=True, gyro_noise=True):
    """Fly hover with the given excitation sequences (one value per 400 Hz step).

    Returns
    -------
    FlightRecord
    """
    excitation_lat = np.asarray(excitation_lat, dtype=float)
    excitation_lon = np.asarray(excitation_lon, dtype=float)
    n = excitation_lat.size
    trim = trim_hover(TRUTH)
    veh = Vehicle(AIRFRAME, TRUTH, state=trim.state, dt=DT)
    imu = Imu(seed=seed) if gyro_noise else None
    gust = DrydenTurbulence(_TURBULENCE, dt=DT, seed=seed + 1).record(n) if turbulence else np.zeros((n, 3))
    roll0, pitch0 = trim.roll, trim.pitch
    out = {k: np.empty(n) for k in ("lat", "lon", "p", "q", "roll", "pitch")}
    wind = np.zeros(6)
    cmd = trim.command.copy()
    for k in range(n):
        x = veh.state
        z = to_euler_state(x)
        roll, pitch = z[6], z[7]
        if imu is not None:
            xdot = AIRFRAME.derivative(x, cmd, veh.packed, wind)
            p, q = imu.read(k * DT, x, xdot).gyro[:2]
        else:
            p, q = x[P], x[Q]
        cmd = trim.command.copy()
        # Roll stick right rolls right; pitch stick forward (+lon gives a_s > 0?) — the
        # signs follow the flapping derivatives: +lat → +b_s → +p; +lon → +a_s → +q.
        cmd[LAT] += -_K_ATT * (roll - roll0) - _K_RATE * x[P] + excitation_lat[k]
        cmd[LON] += -_K_ATT * (pitch - pitch0) - _K_RATE * x[Q] + excitation_lon[k]
        out["lat"][k], out["lon"][k] = cmd[LAT], cmd[LON]
        out["p"][k], out["q"][k] = p, q
        out["roll"][k], out["pitch"][k] = roll, pitch
        wind[3:] = gust[k]
        veh.step(cmd, wind)
    return FlightRecord(time=np.arange(n) * DT, trim=trim.command.copy(), **out)
