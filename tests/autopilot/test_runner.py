"""The runner: scheduling, wind and home parsing, battery, MAVLink hookup and the CLI."""

from __future__ import annotations

import math
import socket
import subprocess
import sys
import time

import pytest

from autopilot.cli import main
from autopilot.interface import MissionItem
from autopilot.runner import BatteryModel, Runner, RunnerConfig, parse_home, parse_wind
from sim.errors import SimConfigError

pytestmark = pytest.mark.timeout(120)


def test_lockstep_mission_speed():
    """How many times faster than real time a whole heli mission flies (printed, not asserted)."""
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, seed=21, wind="dryden:light"))
    fc = runner.flight
    runner.params.set("LAND_ALT_LOW", 4.0, persist=False)
    runner.run_until(lambda r: fc.nav.health.ok and fc.home_set, timeout=10.0)
    home = fc.home
    def wp(n, e, alt):
        lat, lon, _ = home.to_geodetic(n, e, 0.0)
        return MissionItem(16, 3, lat_deg=lat, lon_deg=lon, alt=alt)
    fc.set_mission([MissionItem(16, 0, lat_deg=home.lat_deg, lon_deg=home.lon_deg, alt=home.alt_amsl),
                    MissionItem(22, 3, alt=10.0), wp(40, 0, 10), wp(40, 40, 10), wp(0, 40, 10),
                    MissionItem(20, 3)])
    fc.set_mode(5)
    fc.arm()
    fc.set_mode(3)
    start_sim, start_wall, start_cpu = runner.time, time.perf_counter(), time.process_time()
    while fc.armed and runner.time < 300.0:
        runner.step(10)
        fc.status()  # what the telemetry would take at 10 Hz
    wall = time.perf_counter() - start_wall
    cpu = time.process_time() - start_cpu
    simulated = runner.time - start_sim
    # CPU time too: on a shared host the wall-clock figure depends on the other load.
    print(f"\nlockstep heli mission: {simulated:.1f} s simulated in {wall:.2f} s wall "
          f"({cpu:.2f} s CPU) = {simulated / wall:.0f}x real time ({simulated / cpu:.0f}x per CPU second)")
    assert not fc.armed and fc.landed


def test_plane_lockstep_speed():
    runner = Runner(RunnerConfig(frame="plane", links=(), lockstep=True, seed=22, airborne=True))
    runner.run_for(1.0)  # compile the stepper first
    start, start_cpu = time.perf_counter(), time.process_time()
    runner.run_for(60.0)
    wall = time.perf_counter() - start
    cpu = time.process_time() - start_cpu
    print(f"\nlockstep plane: 60 s simulated in {wall:.2f} s wall ({cpu:.2f} s CPU) = "
          f"{60.0 / wall:.0f}x real time ({60.0 / cpu:.0f}x per CPU second)")
    # the speed is reported, not asserted; what must hold is that the whole minute was
    # simulated (a disarmed glide in FBWA) with a finite state
    assert runner.time >= 61.0 - 1e-9
    assert all(math.isfinite(v) for v in runner.true_position_ned)


class FakeClock:
    def __init__(self):
        self.now = 0.0
        self.slept = 0.0

    def wall(self):
        return self.now

    def sleep(self, seconds):
        assert seconds > 0.0
        self.slept += seconds
        self.now += seconds


@pytest.mark.parametrize("speedup", [1.0, 10.0])
def test_real_time_and_speedup_pacing(speedup):
    runner = Runner(RunnerConfig(frame="heli", links=(), speedup=speedup))
    clock = FakeClock()
    runner.run(duration=2.0, sleep=clock.sleep, wall_clock=clock.wall)
    assert runner.time == pytest.approx(2.0)
    assert clock.now == pytest.approx(2.0 / speedup, rel=0.02)


def test_lockstep_never_sleeps():
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True))
    clock = FakeClock()
    runner.run(duration=1.0, sleep=clock.sleep, wall_clock=clock.wall)
    assert clock.slept == 0.0 and runner.time == pytest.approx(1.0)


def test_run_stops_when_asked():
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True))
    runner.run(should_stop=lambda: runner.time >= 0.5)
    assert runner.time == pytest.approx(0.5)


def test_wind_specifications():
    calm = parse_wind("")
    assert calm.turbulence is None and calm.steady.speed == 0.0
    w = parse_wind("steady:5,270+dryden:light+gust:3,50,20,v")
    assert w.steady.speed == 5.0 and math.isclose(w.steady.direction_from, math.radians(270.0))
    assert w.turbulence is not None and len(w.gusts) == 1 and w.gusts[0].axis == "v"
    assert parse_wind("dryden:beard_mclain_moderate").turbulence.sigma_u == pytest.approx(2.12)
    for bad in ("steady:5", "breeze:1", "dryden:", "dryden:hurricane", "steady:a,b", "gust:1,2"):
        with pytest.raises(SimConfigError) as err:
            parse_wind(bad)
        assert "wind" in str(err.value)


def test_home_parsing():
    assert parse_home("47.0,8.5,500") == (47.0, 8.5, 500.0)
    for bad in ("47,8", "a,b,c", "95,0,0", "0,200,0", "0,0,nan", "0,0,20000"):
        with pytest.raises(SimConfigError):
            parse_home(bad)


def test_home_used_by_gps_and_flight_code():
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True, home=(-33.9, 151.2, 20.0)))
    runner.run_until(lambda r: r.flight.home_set, timeout=5.0)
    home = runner.flight.home
    assert home.lat_deg == pytest.approx(-33.9, abs=1e-4)
    assert home.lon_deg == pytest.approx(151.2, abs=1e-4)
    assert home.alt_amsl == pytest.approx(20.0, abs=5.0)


def test_battery_model_sags_and_drains():
    b = BatteryModel()
    assert b.voltage(0.0, 0.0) == pytest.approx(12 * 4.2)
    assert b.voltage(0.0, 50.0) < b.voltage(0.0, 0.0)
    assert b.voltage(5000.0, 0.0) < b.voltage(0.0, 0.0)
    runner = Runner(RunnerConfig(frame="heli", links=(), lockstep=True))
    fc = runner.flight
    runner.run_until(lambda r: fc.nav.health.ok, timeout=10.0)
    idle = fc.status().battery_current
    fc.arm()
    fc.takeoff(5.0)
    runner.run_for(10.0)
    status = fc.status()
    assert status.battery_current > idle
    assert status.battery_remaining < 1.0 and status.battery_voltage < 12 * 4.2


def test_bad_config_refused():
    for kwargs in (dict(frame="quad"), dict(sysid=0), dict(speedup=0.0), dict(estimator="magic"),
                   dict(physics_rate=250.0)):
        with pytest.raises(SimConfigError):
            RunnerConfig(**kwargs)


def test_mavlink_heartbeat_over_loopback_udp():
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(5.0)
    port = sock.getsockname()[1]
    runner = Runner(RunnerConfig(frame="heli", sysid=7, links=(f"udpout:127.0.0.1:{port}",), lockstep=True))
    try:
        runner.run_for(2.5)
        parser = mavlink.MAVLink(None)
        parser.robust_parsing = True
        beats = []
        while not beats:
            data = sock.recv(4096)
            beats += [m for m in (parser.parse_buffer(data) or []) if m.get_type() == "HEARTBEAT"]
        hb = beats[0]
        assert hb.get_srcSystem() == 7
        assert hb.type == mavlink.MAV_TYPE_HELICOPTER
        assert hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        assert hb.custom_mode == 0
    finally:
        runner.close()
        sock.close()


def test_endpoint_seam_receives_polls():
    polled = []

    class Endpoint:
        def poll(self, now):
            polled.append(now)

        def close(self):
            polled.append("closed")

    runner = Runner(RunnerConfig(frame="heli", links=()), endpoint_factory=lambda fc, p, clock: Endpoint())
    runner.run_for(0.2)
    runner.close()
    assert polled[-1] == "closed" and len(polled) == 11
    assert polled[0] == pytest.approx(0.02)


# -- command line ------------------------------------------------------------------

@pytest.mark.parametrize("argv, words", [
    (["--sysid", "0"], "system id must be 1..255"),
    (["--frame", "quad"], "invalid choice"),
    (["--wind", "tornado:9"], "unknown kind"),
    (["--home", "1,2"], "LAT,LON,ALT"),
    (["--speedup", "-3"], "positive"),
    (["--speedup", "2", "--lockstep"], "not allowed with"),
    (["--airborne"], "only for --frame plane"),
    (["--mavlink", "nonsense:1:2:3"], "connection"),
])
def test_cli_errors_are_one_line(argv, words, capsys):
    with pytest.raises(SystemExit) as exc:
        status = main(argv + ["--duration", "0.1", "--lockstep"] if "--lockstep" not in argv
                      and "--speedup" not in argv else argv)
        raise SystemExit(status)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert words in err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("autopilot: error:")


def test_cli_runs_and_stops(capsys):
    assert main(["--frame", "plane", "--airborne", "--lockstep", "--duration", "1",
                 "--mavlink", "udpout:127.0.0.1:14999"]) == 0
    err = capsys.readouterr().err
    assert "plane sysid 1" in err and "stopped at t=1.0" in err


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_cli_clean_shutdown_on_signal(sig):
    import signal

    proc = subprocess.Popen([sys.executable, "-m", "autopilot.cli", "--lockstep",
                             "--mavlink", "udpout:127.0.0.1:14998"],
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stderr.readline()  # printed once the loop is about to start
        assert "heli sysid 1" in line
        proc.send_signal(getattr(signal, sig))
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0
    assert "stopped at" in err and "Traceback" not in err
