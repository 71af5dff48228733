"""The identification issue's acceptance, on ``.bin`` logs written by our own emulator.

Session fixtures fly the emulator once (in-process runner, lockstep, Dryden light
turbulence, simulated IMU noise and bias; see `tests.gcs.ident.emulator_flights`) and keep
only the on-board logs; every test then works from a log exactly as from a real flight:
`gcs.logs.read_log` → `gcs.ident` (which never imports ``autopilot`` or ``sim``). The
truth is the simulator's: `sim.helicopter.HelicopterParams` defaults and `sim.linearize`
of the fixed-wing at trim.

Helicopter, why rate-loop sweeps (SID_AXIS 7/8) analysed from the logged cyclic: the
rotor sees the stick the controller outputs, whatever the injection point, and that
stick is logged exactly (RATE.ROut/POut, stick units −1…1, which the runner hands to the
simulator's servos unchanged: RCOU is the same value as PWM, 1500 + 500·stick µs, to
1 µs). The closed loop correlates the two cyclic inputs, so the responses are the
conditioned (MISO) ones of both sticks to both gyro rates, pooled over the roll and pitch
sweeps. A rate sweep gives the stick much more power over the band than a mixer sweep of
the same lean (the loop no longer cancels it at low frequency), which is what keeps the
direct closed-loop estimate unbiased against turbulence; the servo (ωn 38.2 rad/s,
ζ 0.51) is the known actuator factor and a pure delay takes the 100 Hz hold (≈ 5 ms).

Plane, why elevator → pitch rate q: the 100 Hz gyro resolves the whole 0.1–5 Hz band
(altitude is logged at 10 Hz only, so its Nyquist frequency is the band's top, and the
estimated pitch angle carries the estimator's own dynamics), and q/δe contains the
phugoid and short period (orders 3/4, the elevator servo lag in the delay). The loops
around the airframe are the stabilising gain: TECS flies height with pitch (AUTO, level
straight leg) while its throttle is locked at TECS_THR_CRUISE, so the logged elevator
drives the airframe that `sim.linearize` describes (fixed throttle, trim at the airspeed
flown, which the turbulence moves by ±0.5 m/s from run to run). With the autothrottle
free, the measured q/δe near the phugoid also holds the throttle path.

Plane, why the excitation and the estimate are what they are (measured on emulator flights like these):
in light turbulence the loop answers the gusts with elevator, so the direct estimate
``G_uy/G_uu`` is pulled towards the loop's inverse (elevator chirps, three seeds: |q/δe|
40–65 % low at 0.1 Hz, low every time), while the estimate referred to the injected
excitation (``--instrument SIDD.Targ``, the joint input–output estimate) scatters about
the truth within its error bar. It also leaks less: the two closed-loop responses it
divides carry the phugoid (0.08 Hz, ζ 0.11) damped by the loop, where the direct one
sees the open-loop phugoid through 40–100 s windows (calm air, 0.1 Hz: 7.8 % direct,
8.6 % on a noise-free linear simulation of the truth, 4.4 % joint). Below 0.5 Hz the
loop takes most of an elevator chirp back out, so the lowest band is flown as a chirp of
the height demand (SID_AXIS 23, the loop's reference; TECS_HDEM_TCONST 0.5 s so the
demand is not filtered away), the upper bands as elevator chirps; each chirp starts and
ends outside the band its member covers, because a spectral window estimates only what
its main lobe sees inside the excited band (`gcs.ident.frequency`).
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest

from gcs.ident import command
from gcs.ident.errors import (BadSamplesError, IdentError, MissingFieldError, NoExcitationError,
                              RecordTooShortError)
from gcs.ident.greybox import simulate
from gcs.ident.model_file import read_model
from gcs.ident.pipeline import IdentRequest, identify
from gcs.ident.polynomial import theil_u
from gcs.ident.preprocess import PreprocessOptions, preprocess
from gcs.logs import read_log
from gcs.logs.table import LogTable, Series
from tests.gcs.ident.emulator_flights import fly_heli, fly_plane

pytestmark = pytest.mark.slow

KEY = ("Lbs", "Mas", "tau", "Alon", "Blat")
HELI_BAND_HZ = (0.3, 5.0)
PLANE_BAND_HZ = (0.1, 5.0)
SWEEP = dict(type=0, magnitude=30.0, f_start_hz=0.2, f_stop_hz=6.0, t_rec=60.0, t_fade_in=2.0, t_fade_out=1.0)
DOUBLET = dict(type=2, magnitude=30.0, f_start_hz=1.0, f_stop_hz=2.0, t_rec=6.0, t_fade_in=1.0, t_fade_out=3.0)
HELI_RUNS = [("roll sweep", dict(SWEEP, axis=7)), ("pitch sweep", dict(SWEEP, axis=8)),
             ("roll doublet", dict(DOUBLET, axis=7)), ("pitch doublet", dict(DOUBLET, axis=8))]
# The plane family (module docstring): height-demand chirp (m) for the lowest band, elevator
# chirps (normalised) above; each starts below and stops above the band its member covers.
PLANE_CHIRPS = [("height 0.05-0.6 Hz", dict(axis=23, magnitude=8.0, f_start_hz=0.05, f_stop_hz=0.6, t_rec=160.0,
                                            t_fade_in=5.0)),
                ("elevator 0.25-2.5 Hz", dict(axis=21, magnitude=0.3, f_start_hz=0.25, f_stop_hz=2.5, t_rec=60.0)),
                ("elevator 1-6 Hz", dict(axis=21, magnitude=0.3, f_start_hz=1.0, f_stop_hz=6.0, t_rec=30.0))]
PLANE_SID = dict(type=0, t_fade_out=1.0, abort_alt=30.0)
THR_CRUISE = 0.6


def _truth_heli():
    from sim.helicopter import HelicopterParams
    return HelicopterParams()


def _run_cli(argv):
    parser = argparse.ArgumentParser(prog="gcs")
    command.add_parser(parser.add_subparsers())
    return command.run(parser.parse_args(["ident"] + argv))


# ------------------------------------------------------------------ the flights (once)
@pytest.fixture(scope="session")
def heli_flight(tmp_path_factory):
    return fly_heli(tmp_path_factory.mktemp("emulator_heli"), HELI_RUNS, seed=4)


@pytest.fixture(scope="session")
def heli_table(heli_flight):
    return read_log(heli_flight.log)


@pytest.fixture(scope="session")
def hover_table(tmp_path_factory):
    """A flight with no excitation at all: take off, hover in LOITER, land."""
    return read_log(fly_heli(tmp_path_factory.mktemp("emulator_hover"), [], seed=8).log)


@pytest.fixture(scope="session")
def plane_flight(tmp_path_factory):
    runs = [(name, dict(PLANE_SID, **v)) for name, v in PLANE_CHIRPS]
    # Dryden light turbulence and the IMU's noise and bias, as the helicopter's flights
    return fly_plane(tmp_path_factory.mktemp("emulator_plane"), runs, seed=7, mode="AUTO", wind="dryden:light",
                     params={"TECS_THR_CRUISE": THR_CRUISE, "TECS_THR_MIN": THR_CRUISE,
                             "TECS_THR_MAX": THR_CRUISE, "TECS_HDEM_TCONST": 0.5})


@pytest.fixture(scope="session")
def heli_fit(heli_flight, heli_table):
    truth = _truth_heli()
    sweeps = [heli_flight.run("roll sweep"), heli_flight.run("pitch sweep")]
    req = IdentRequest(inputs=("RATE.ROut", "RATE.POut"), outputs=("IMU.GyrX", "IMU.GyrY"), method="greybox",
                       segment=tuple((r.t0, r.t1) for r in sweeps),
                       band=tuple(2 * math.pi * f for f in HELI_BAND_HZ),
                       actuator=(truth.servo_wn, truth.servo_zeta), windows="band")
    return identify(heli_table, req)


# ------------------------------------------------------------------ reading our .bin
def test_emulator_bin_reads_with_sidd_sids_and_si_units(heli_flight, heli_table):
    t = heli_table
    assert t.format == "dataflash"
    for name, unit in (("IMU.GyrX", "rad/s"), ("RATE.R", "rad/s"), ("ATT.Roll", "rad"), ("SIDD.Gx", "rad/s"),
                       ("SIDD.F", "Hz"), ("RCOU.C1", "us")):
        assert t.unit(name) == unit, name
    sids = [e for e in t.events if e.kind == "sids"]
    assert [int(e.data["Ax"]) for e in sids] == [7, 8, 7, 8]
    assert sum(e.kind == "mode" and e.data["mode"] == 25 for e in t.events) == len(HELI_RUNS)
    # one segment per SIDD run, each carrying its SIDS band
    from gcs.ident.segments import find_segments
    segs = find_segments(t, "RATE.ROut")
    assert [s.axis for s in segs] == [7, 8, 7, 8]
    assert segs[0].band == pytest.approx((2 * math.pi * 0.2, 2 * math.pi * 6.0), rel=1e-6)
    for seg, run in zip(segs, heli_flight.runs):
        assert seg.t0 == pytest.approx(run.t0, abs=0.02) and seg.duration == pytest.approx(run.sid["t_rec"], abs=0.02)
    # sign and unit convention of the cyclic: RCOU = 1500 + 500 · stick, stick = RATE.ROut
    for ch, name in ((1, "RATE.ROut"), (2, "RATE.POut")):
        stick, pwm = t[name], t[f"RCOU.C{ch}"]
        assert np.array_equal(stick.time, pwm.time)
        assert np.max(np.abs(pwm.values - (1500 + 500 * stick.values))) <= 0.5 + 1e-6
    # the logged gyro is what the rate loop saw: RATE.R (deg/s logged) equals IMU.GyrX but for the bias
    d = t["RATE.R"].values - t["IMU.GyrX"].values
    assert np.std(d) < 0.01 * np.std(t["IMU.GyrX"].values)


# ------------------------------------------------------------------ helicopter acceptance
def test_heli_flapping_parameters_within_10_percent_and_covered_by_cramer_rao(heli_fit):
    g = heli_fit.greybox
    truth = _truth_heli()
    print("\nparameter   identified   truth     error    CR(1σ)   error/CR")
    for name in KEY:
        tv = getattr(truth, name)
        err = g.values[name] - tv
        print(f"{name:8s} {g.values[name]:11.4g} {tv:9.4g} {100 * err / tv:+7.2f} % {g.cramer_rao_percent[name]:6.2f} % "
              f"{err / g.cramer_rao[name]:+6.2f}")
    print(f"delay {1e3 * g.values['delay']:.1f} ms (CR {g.cramer_rao_percent['delay']:.0f} %)")
    for name in KEY:
        tv = getattr(truth, name)
        err = g.values[name] - tv
        assert abs(err) < 0.10 * abs(tv), name
        # Covered at twice the 1σ bound (CIFER practice, gcs.ident.greybox), not once: these
        # errors are a bias, not scatter. They keep their sign over seeds (seeds 4-6: Lbs
        # −0.7…−1.3 %, Mas −1.25…−1.45 %), stay in calm air where the bound shrinks to
        # 0.25 % (error/CR ≈ −5), and a noise-free linear simulation of the exact truth
        # (sim.linearize, 100 Hz hold) driven by the logged sweeps gives −0.9 % as well: the
        # spectral estimate's own bias at the sweep's top (its last seconds fall in the last
        # window's taper and the record ends before the response does; a 2.5 s tail after
        # the sweep halves it). A Cramér–Rao bound is a bound on the variance and cannot
        # cover a bias; at 2× it does here (|error|/CR ≤ 1.8).
        assert abs(err) <= 2.0 * g.cramer_rao[name], (name, err, g.cramer_rao[name])
        assert g.cramer_rao_percent[name] <= 20.0


def test_heli_cifer_cost_and_low_coherence_reported(heli_fit):
    fig = heli_fit.model.figures
    print(f"\nJ per response {fig['J']}, J_avg {fig['J_avg']:.2f}; warnings {fig['warnings']}")
    assert fig["J_avg"] < 50
    assert all(v < 100 for v in fig["J"].values())
    # the on-axis responses are coherent; an off-axis one is named when it is not
    resp = heli_fit.responses
    assert resp[("RATE.ROut", "IMU.GyrX")].mean_coherence(heli_fit.request.band) > 0.9
    assert resp[("RATE.POut", "IMU.GyrY")].mean_coherence(heli_fit.request.band) > 0.9
    low = [k for k, fr in resp.items() if fr.mean_coherence(heli_fit.request.band) < 0.6]
    for k in low:
        assert any(f"low coherence: {k[1]}/{k[0]}" in w for w in heli_fit.warnings)


@pytest.mark.parametrize("name", ["roll doublet", "pitch doublet"])
def test_heli_doublet_validation_theil_u(heli_flight, heli_table, heli_fit, name):
    run = heli_flight.run(name)
    rec = heli_table.resample(["RATE.ROut", "RATE.POut", "IMU.GyrX", "IMU.GyrY"], t0=run.t0, t1=run.t1)
    # trim = the quiet lead-in before the pulse (SID_T_FADE_IN), no detrend: a doublet is not drift
    _, x, dt, _ = preprocess(rec.time, rec.values, PreprocessOptions(trim="initial", trim_time=run.sid["t_fade_in"],
                                                                     detrend=False, cutoff_hz=None))
    g = heli_fit.greybox
    y_hat = simulate(g.model, g.values, x[:, :2], dt)
    us = [theil_u(x[:, 2 + k], y_hat[:, k]) for k in range(2)]
    on = 0 if name.startswith("roll") else 1
    print(f"\n{name}: Theil U p {us[0]:.3f}, q {us[1]:.3f} (on-axis {'pq'[on]})")
    assert us[on] < 0.25


def test_gcs_ident_cli_on_an_emulator_log(heli_flight, tmp_path, capsys):
    truth = _truth_heli()
    sweeps = [heli_flight.run("roll sweep"), heli_flight.run("pitch sweep")]
    out, rep = tmp_path / "heli.json", tmp_path / "report"
    code = _run_cli([str(heli_flight.log), "--input", "RATE.ROut,RATE.POut", "--output", "IMU.GyrX,IMU.GyrY",
                     "--method", "greybox", "--segment", ",".join(f"{r.t0}:{r.t1}" for r in sweeps),
                     "--band", f"{HELI_BAND_HZ[0]}:{HELI_BAND_HZ[1]}",
                     "--actuator", f"{truth.servo_wn},{truth.servo_zeta}", "--windows", "band",
                     "--out", str(out), "--report", str(rep)])
    assert code == 0, capsys.readouterr().err
    m = read_model(out)
    assert m.provenance["format"] == "dataflash" and len(m.provenance["segments"]) == 2
    assert m.state_space["A"] and m.figures["J_avg"] < 50
    for name in KEY:
        p = m.parameters[name]
        assert abs(p["value"] / getattr(truth, name) - 1) < 0.10 and p["cramer_rao_percent"] < 20
    assert (rep / "report.md").exists() and len(list(rep.glob("bode_*.png"))) == 4
    assert "grey-box J_avg" in capsys.readouterr().out


# ------------------------------------------------------------------ plane acceptance
def _plane_truth(runs):
    """q/δe of `sim.linearize` at level trim at the flown airspeed, per µs of RCOU.C2.

    The airspeed is the mean the vehicle's pitot measured over the runs, weighted by
    their length (GPS ground speed carries the gusts' mean over the record, ±0.3 m/s).

    The runner maps the normalised elevator e (+ nose up) to the airframe's δe = −0.6 e rad
    (Beard & McLain: + nose down); RCOU is 1500 + 500 e µs. The 100 Hz control holds
    each output one period: the zero-order hold (1 − e^(−sT))/(sT) is part of the path
    from a logged command to a logged gyro sample, so it is part of the truth.
    """
    from sim.fixedwing import AIRFRAME, FixedWingParams, trim_level
    from sim.linearize import linearize

    spans = np.array([r.t1 - r.t0 for r in runs])
    airspeed = float(np.sum(spans * np.array([r.airspeed for r in runs])) / spans.sum())
    p = FixedWingParams()
    trim = trim_level(p, airspeed=airspeed, altitude=100.0)
    lm = linearize(AIRFRAME, p, trim.state, trim.command).select(
        ["u", "w", "pitch", "q", "pd", "delta_e", "delta_t"], ["elevator"])
    c = np.zeros(len(lm.state_names))
    c[lm.state_names.index("q")] = 1.0
    dt = 0.01

    def response(omega):
        omega = np.asarray(omega, float)
        h = np.array([c @ np.linalg.solve(1j * w * np.eye(c.size) - lm.A, lm.B[:, 0]) for w in omega])
        zoh = (1 - np.exp(-1j * omega * dt)) / (1j * omega * dt)
        return h * (-p.max_elevator) / 500.0 * zoh

    return response, airspeed


@pytest.fixture(scope="session")
def plane_cli(plane_flight, tmp_path_factory):
    out_dir = tmp_path_factory.mktemp("plane_ident")
    out, rep = out_dir / "plane.json", out_dir / "report"
    code = _run_cli([str(plane_flight.log), "--input", "RCOU.C2", "--output", "IMU.GyrY", "--instrument", "SIDD.Targ",
                     "--band", f"{PLANE_BAND_HZ[0]}:{PLANE_BAND_HZ[1]}", "--orders", "3,4", "--nominal-orders", "3,5",
                     "--windows", "band", "--out", str(out), "--report", str(rep)])
    return code, out, rep


@pytest.fixture(scope="session")
def plane_truth(plane_flight):
    return _plane_truth(plane_flight.runs)


@pytest.mark.timeout(300)
def test_plane_family_gives_nominal_and_w2hat_in_the_model_file(plane_flight, plane_cli):
    assert [r.result for r in plane_flight.runs] == ["finished"] * len(PLANE_CHIRPS)
    code, out, rep = plane_cli
    assert code == 0
    doc = json.loads(out.read_text())
    unc = doc["uncertainty"]
    assert unc is not None and len(unc["members"]) == len(PLANE_CHIRPS)
    assert unc["estimate"] == "joint input-output"
    assert unc["stable"] and unc["minimum_phase"] and unc["margin"] >= 1.0
    # every member is used only where its measured response is coherent, inside its chirp's band
    for m, (_, sid) in zip(unc["members"], PLANE_CHIRPS):
        lo, hi = (w / (2 * math.pi) for w in m["band_rad_s"])
        assert sid["f_start_hz"] < lo < hi < sid["f_stop_hz"]
    assert unc["nominal"]["delay"] == 0.0 and unc["nominal"]["dt"] is None
    # gcs synth reads the nominal plant and the weight from it
    from gcs.synth.model import read_model as synth_read
    sm = synth_read(out)
    assert sm.w2hat is not None and np.all(np.real(sm.plant.poles()) < 0)
    assert (rep / "uncertainty.png").exists()


def _truth_vs_w2hat(plane_truth, plane_cli, lo_hz, hi_hz):
    code, out, _ = plane_cli
    assert code == 0
    import control
    unc = json.loads(out.read_text())["uncertainty"]
    truth, airspeed = plane_truth
    omega = np.geomspace(2 * math.pi * lo_hz, 2 * math.pi * hi_hz, 200)
    p0 = control.tf(unc["nominal"]["num"], unc["nominal"]["den"])
    w2 = control.tf(unc["weight"]["num"], unc["weight"]["den"])
    rel = np.abs(truth(omega) / control.frequency_response(p0, omega).complex.ravel() - 1)
    bound = np.abs(control.frequency_response(w2, omega).complex.ravel())
    margin = bound / rel
    k = int(np.argmin(margin))
    print(f"\nplane at {airspeed:.2f} m/s: |P_true/P0 - 1| max {rel.max():.3f}, |W2hat| {bound.min():.3f}..{bound.max():.3f}; "
          f"smallest |W2hat|/|P_true/P0 - 1| = {margin[k]:.2f} at {omega[k] / (2 * math.pi):.2f} Hz")
    for f in (0.1, 0.12, 0.15, 0.2, 0.5, 1.0, 2.0, 5.0):
        if lo_hz <= f <= hi_hz:
            i = int(np.argmin(np.abs(omega - 2 * math.pi * f)))
            print(f"  {f:4.2f} Hz: |P_true/P0 - 1| {rel[i]:.3f}  |W2hat| {bound[i]:.3f}")
    return rel, bound


@pytest.mark.timeout(300)
def test_plane_nominal_within_w2hat_of_the_linearisation_across_the_whole_band(plane_truth, plane_cli):
    rel, bound = _truth_vs_w2hat(plane_truth, plane_cli, *PLANE_BAND_HZ)
    assert np.all(rel <= bound)
    # and the bound says something: below 1 the sign and size of the plant are known everywhere
    assert bound.max() < 1.0


# ------------------------------------------------------------------ bad input from real logs
def test_log_with_no_excitation_is_diagnosed(hover_table):
    with pytest.raises(NoExcitationError, match="no excitation"):
        identify(hover_table, IdentRequest(inputs=("RATE.ROut",), outputs=("IMU.GyrX",)))


def test_segment_too_short_for_the_band(heli_flight, heli_table):
    run = heli_flight.run("roll doublet")
    with pytest.raises(RecordTooShortError, match="too short"):
        identify(heli_table, IdentRequest(inputs=("RATE.ROut",), outputs=("IMU.GyrX",),
                                          segment=(run.t0, run.t1), band=(2 * math.pi * 0.2, 2 * math.pi * 5)))


def test_missing_field_is_named(plane_flight):
    table = read_log(plane_flight.log)  # the plane logs no RATE
    with pytest.raises(MissingFieldError, match="'RATE.ROut' is not in the log"):
        identify(table, IdentRequest(inputs=("RATE.ROut",), outputs=("IMU.GyrY",)))


def _damaged(table, name, how):
    s = table[name]
    t, v = s.time.copy(), s.values.copy()
    k = t.size // 3
    if how == "nan":
        v[k] = np.nan
    else:
        t[k:] += 2.0
    series = dict(table.series)
    series[name] = Series(t, v, s.unit)
    return LogTable(series, table.events, table.source, table.format)


@pytest.mark.parametrize("how, words", [("nan", "NaN"), ("jump", "time jump")])
def test_nans_and_time_jumps_are_diagnosed(heli_flight, heli_table, how, words):
    run = heli_flight.run("roll sweep")
    table = _damaged(heli_table, "IMU.GyrX", how)
    with pytest.raises((BadSamplesError, IdentError), match=words):
        identify(table, IdentRequest(inputs=("RATE.ROut",), outputs=("IMU.GyrX",), segment=(run.t0, run.t1),
                                     band=(2 * math.pi * 0.3, 2 * math.pi * 5)))
