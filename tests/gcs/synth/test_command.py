import argparse
import json
import re

import numpy as np

import pytest

from gcs.files.param_file import read_param_file
from gcs.synth import command

W2HAT = {"num": [0.25, 0.7033 - 5.0, 0.4688 - 14.066, -9.376],
         "den": [0.002, 0.09 + 0.04, 1 + 1.8, 20]}


def _parse(argv):
    parser = argparse.ArgumentParser()
    command.add_parser(parser.add_subparsers(dest="cmd"))
    return parser.parse_args(["synth", *argv])


def _model(tmp_path, **extra):
    doc = {"plant": {"num": [8, 22.16], "den": [2, 51.2, 34.5, 112.5]}, "w2hat": W2HAT, "dt": 0.01}
    doc.update(extra)
    path = tmp_path / "model.json"
    path.write_text(json.dumps(doc))
    return path


def test_cli_hinf_exports(tmp_path, capsys):
    out = tmp_path / "k.param"
    args = _parse([str(_model(tmp_path)), "--method", "hinf", "--delta", "0.03", "--hbar",
                   "0.01", "--out", str(out)])
    assert command.run(args) == 0, capsys.readouterr()
    p = read_param_file(out)
    assert "SSC_CRC" in p and p["SSC_ORDER"] >= 1


def test_cli_pid_and_preview(tmp_path, capsys):
    out = tmp_path / "pid.param"
    args = _parse([str(_model(tmp_path)), "--method", "pid", "--crossover", "0.5", "--out", str(out)])
    assert command.run(args) == 0, capsys.readouterr()
    assert set(read_param_file(out)) == {"PID_P", "PID_I", "PID_D", "PID_FLTD"}
    out2 = tmp_path / "prv.param"
    args = _parse([str(_model(tmp_path)), "--method", "preview", "--np", "100", "--out", str(out2)])
    assert command.run(args) == 0, capsys.readouterr()
    assert read_param_file(out2)["PRV_N"] <= 100


@pytest.mark.parametrize("doc, word", [
    ({"plant": {"num": [1, 2, 3], "den": [1, 1]}}, "improper"),
    ({"plant": {"num": [[1], [2]], "den": [1, 1]}}, "1-D"),
    ({"model": {}}, "plant"),
])
def test_cli_bad_model_writes_nothing(tmp_path, capsys, doc, word):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    out = tmp_path / "k.param"
    assert command.run(_parse([str(path), "--method", "pid", "--crossover", "1", "--out", str(out)])) == 2
    assert word in capsys.readouterr().err
    assert not out.exists()


def test_cli_unmeetable_spec_writes_nothing(tmp_path, capsys):
    out = tmp_path / "k.param"
    args = _parse([str(_model(tmp_path)), "--method", "mixed", "--delta", "0.03", "--hbar",
                   "0.01", "--region", "halfplane:0.5", "--out", str(out)])
    assert command.run(args) == 2
    assert "region" in capsys.readouterr().err
    assert not out.exists()


# ------------------------------------------------------------------ slots, nonlinear check, feed-forward
def _altitude_model(tmp_path):
    """The identified pitch-demand -> height model of gcs.verify's cached design, as a model file."""
    from gcs.verify.design import read_design

    pd = read_design()
    doc = {"loop": "plane-altitude", "plant": {"num": list(pd.plant_num), "den": list(pd.plant_den)},
           "w2hat": {"num": list(pd.w2hat_num), "den": list(pd.w2hat_den)},
           "g_r": {"num": [1.0], "den": [1.5, 3.5, 1.0]}, "dt": 0.01}      # TECS-like 3 s + 0.5 s lag
    path = tmp_path / "altitude.json"
    path.write_text(json.dumps(doc))
    return path, pd


# the seed paper's altitude specification in metres (gcs.verify.design.PAPER_DESIGN)
ALT = ["--kappa", "0.26", "--delta", "10", "--hbar", "20", "--boost", "10", "--boost-corner", "0.3",
       "--scale", "0.03", "--gamma-factor", "2", "--w3-corner", "0.2", "--w3-rise", "200",
       "--franchek", "report", "--feedforward"]


@pytest.mark.timeout(120)
def test_altitude_design_passes_the_nonlinear_check_and_exports_the_feed_forward(tmp_path, capsys):
    model, pd = _altitude_model(tmp_path)
    out = tmp_path / "alt.param"
    args = _parse([str(model), "--method", "mixed", "--region", "halfplane:0.002,disc:50", *ALT,
                   "--out", str(out)])
    code = command.run(args)
    text = capsys.readouterr().out
    assert code == 0, text
    line = next(ln for ln in text.splitlines() if " nonlinear = " in ln)
    assert line.startswith("PASS") and "gust" in line and "noise 0.9" in line, line
    p = read_param_file(out)
    assert p["SSC_FF"] == pytest.approx(pd.K_FF, rel=1e-4)       # the same chain as gcs.verify's design
    assert set(p) >= {"SSC_ORDER", "SSC_CRC", "SSC_UMIN", "SSC_UMAX"} and p["SSC_UMAX"] == pytest.approx(0.26)
    from gcs.tune_command import read_controller_file
    assert read_controller_file(out).crc == p["SSC_CRC"]        # SSC_FF is inside the checksum


@pytest.mark.timeout(120)
@pytest.mark.parametrize("extra, why", [
    (["--umin", "-0.03", "--umax", "0.03"], "max |e|"),            # output limits too tight to climb
    (["--nl-gust", "25"], "elevator beyond its limit"),            # a gust stronger than the paper's
])
def test_linear_stable_design_failing_nonlinearly_is_refused(tmp_path, capsys, extra, why):
    model, _pd = _altitude_model(tmp_path)
    out = tmp_path / "alt.param"
    code = command.run(_parse([str(model), "--method", "hinf", *ALT, *extra, "--out", str(out)]))
    cap = capsys.readouterr()
    assert code == 1 and not out.exists()
    fails = [ln for ln in cap.out.splitlines() if ln.startswith("FAIL")]
    assert [f.split()[1] for f in fails] == ["nonlinear"], fails      # linearly it passes
    err = cap.err.strip()
    assert "\n" not in err and "nonlinear" in err and why in err, err


def _heli_roll_model(tmp_path, loop="heli-roll"):
    # roll angle from the roll-rate demand: the closed rate loop (~12 rad/s) and an integrator
    # (its stand-in pole at -0.05 rad/s); 10 % uncertainty rising to 100 % at ~10 rad/s
    doc = {"plant": {"num": [12.0], "den": [1.0, 12.05, 0.6]},
           "w2hat": {"num": [0.05, 0.1], "den": [0.01, 1.0]},
           "g_r": {"num": [1.0], "den": [0.25, 1.0, 1.0]}, "dt": 0.01}
    if loop:
        doc["loop"] = loop
    path = tmp_path / "heli.json"
    path.write_text(json.dumps(doc))
    return path


HELI = ["--method", "hinf", "--kappa", "3", "--delta", "0.1", "--hbar", "0.3", "--boost", "10",
        "--boost-corner", "0.3"]


def _commit_on_the_store(vehicle, p, prefix):
    """The exported set staged and committed on an in-process autopilot's parameter store, as
    ``gcs tune upload`` writes it; returns (store, the slot, the autopilot's messages)."""
    from autopilot.flight import FlightController, flight_param_groups
    from autopilot.params import ParamStore

    store = ParamStore(flight_param_groups(vehicle))
    texts = []
    fc = FlightController(vehicle, store, on_message=lambda s, t: texts.append(t))
    for name, value in p.items():
        store.set(name, value, persist=False)
    store.set(f"{prefix}_COMMIT", p[f"{prefix}_CRC"], persist=False)
    return store, fc.pilot.ssc, texts


@pytest.mark.timeout(60)
def test_rate_loop_exports_the_cascade_law_that_commits_on_the_plane(tmp_path, capsys):
    from gcs.synth.cascade import rate_loop_gain
    from gcs.tune_command import read_controller_file
    from gcs.verify.design import CASCADE_FILE, EPS, read_design

    model, pd = _altitude_model(tmp_path)
    out = tmp_path / "cascade.param"
    code = command.run(_parse([str(model), "--method", "mixed", "--region", "halfplane:0.002,disc:50", *ALT,
                               "--rate-loop", "--out", str(out)]))
    text = capsys.readouterr().out
    assert code == 0, text
    rl = rate_loop_gain(pd.plant(), pd.w2hat(), integrator=EPS)
    assert re.search(rf"rate loop SSC_KV {rl.kv:.4g} .*inner crossover {rl.crossover:.4g} rad/s.*"
                     rf"phase margin {rl.phase_margin:.1f} deg, \|\|W2hat T_in\|\|inf {rl.robust:.3g}", text), text
    for check in ("rate_loop_crossover", "rate_loop_phase_margin", "rate_loop_robust"):
        assert f"PASS {check} = " in text, text
    line = next(ln for ln in text.splitlines() if " nonlinear = " in ln)
    assert line.startswith("PASS") and f"KV {rl.kv:.4g} rad per m/s" in line, line   # the whole law flown
    p = read_param_file(out)
    pc = read_design(packaged=CASCADE_FILE)      # the same chain as gcs.verify's cascade design
    assert p["SSC_KV"] > 0 and p["SSC_KV"] == pytest.approx(pc.K_KV, rel=1e-6)
    assert p["SSC_FF"] == pytest.approx(pc.K_FF, rel=1e-3) and p["SSC_FF"] > 0
    assert read_controller_file(out).crc == p["SSC_CRC"]        # SSC_KV is inside the checksum
    store, slot, texts = _commit_on_the_store("plane", p, "SSC")
    active = slot.active
    assert active is not None and active.order == p["SSC_ORDER"], texts
    assert active.kv == pytest.approx(p["SSC_KV"]) and active.ff == pytest.approx(p["SSC_FF"])
    assert store.get("SSC_ACTIVE") == float(np.float32(p["SSC_CRC"]))


@pytest.mark.timeout(60)
@pytest.mark.parametrize("make, argv, words", [
    (_heli_roll_model, ["--slot", "heli-roll", *HELI],
     "--rate-loop is for the plane-altitude slot (SSC_KV), not heli-roll"),
    (_heli_roll_model, ["--method", "pid", "--crossover", "1"],
     "--rate-loop needs --method hinf, h2 or mixed, not pid"),
    (_model, ["--method", "hinf", "--delta", "0.03", "--hbar", "0.01"],     # unlabelled: units unknown
     "--rate-loop needs a model known to be the plane's altitude loop"),
])
def test_rate_loop_outside_the_plane_altitude_robust_designs_is_refused(tmp_path, capsys, make, argv, words):
    out = tmp_path / "k.param"
    code = command.run(_parse([str(make(tmp_path)), *argv, "--rate-loop", "--out", str(out)]))
    err = capsys.readouterr().err.strip()
    assert code == 2 and not out.exists()
    assert err.startswith("gcs synth: ") and "\n" not in err and words in err, err


@pytest.mark.timeout(60)
@pytest.mark.parametrize("slot, enable", [("heli-roll", 1), ("heli-pitch", 2)])
def test_heli_slot_export_commits_on_the_autopilot_parameter_store(tmp_path, capsys, slot, enable):
    out = tmp_path / "ssh.param"
    code = command.run(_parse([str(_heli_roll_model(tmp_path, loop=None)), *HELI, "--slot", slot,
                               "--out", str(out)]))
    text = capsys.readouterr().out
    assert code == 0, text
    assert "nonlinear check: not applicable (heli attitude" in text
    p = read_param_file(out)
    assert p["SSH_ENABLE"] == enable and not any(n.startswith("SSC_") for n in p) and "SSH_FF" not in p
    store, slot_, texts = _commit_on_the_store("heli", p, "SSH")
    assert slot_.active is not None and slot_.active.order == p["SSH_ORDER"], texts
    assert store.get("SSH_ACTIVE") == float(np.float32(p["SSH_CRC"]))
    axis = slot.split("-")[1]
    assert slot_.enabled(axis) and not slot_.enabled({"roll": "pitch", "pitch": "roll"}[axis])


@pytest.mark.timeout(60)
def test_slot_mismatch_and_limits_beyond_the_slot_are_refused(tmp_path, capsys):
    out = tmp_path / "k.param"
    assert command.run(_parse([str(_heli_roll_model(tmp_path)), *HELI, "--slot", "plane-altitude",
                               "--out", str(out)])) == 2
    assert "--slot plane-altitude but the model file is the heli-roll loop" in capsys.readouterr().err
    assert command.run(_parse([str(_heli_roll_model(tmp_path)), *HELI, "--umax", "12",
                               "--out", str(out)])) == 2
    assert "exceed the SSH slot's range +-10" in capsys.readouterr().err
    assert command.run(_parse([str(_heli_roll_model(tmp_path)), *HELI, "--feedforward",
                               "--out", str(out)])) == 2
    assert "the SSH slot has no feed-forward" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.timeout(60)
def test_unlabelled_model_says_the_nonlinear_check_is_not_applicable(tmp_path, capsys):
    out = tmp_path / "k.param"
    assert command.run(_parse([str(_model(tmp_path)), "--method", "hinf", "--delta", "0.03", "--hbar",
                               "0.01", "--out", str(out)])) == 0
    text = capsys.readouterr().out
    assert "nonlinear check: not applicable (the model file does not say" in text
    assert " nonlinear = " not in text


# ------------------------------------------------------------------ bad input through the CLI
def _unstable_w2hat(tmp_path):
    return _model(tmp_path, w2hat={"num": [1.0], "den": [1.0, -2.0]})


@pytest.mark.timeout(60)
@pytest.mark.parametrize("make, argv, words", [
    (_model, ["--method", "hinf", "--gamma", "0.1"], "gamma = 0.1 cannot be met: the optimal gamma"),
    (_model, ["--method", "mixed", "--gamma", "0.1"], "gamma = 0.1 cannot be met"),
    (_unstable_w2hat, ["--method", "hinf"], "W2hat is unstable"),
    (lambda p: _model(p, w2hat={"num": [1.0, 0.0, 0.0], "den": [1.0, 1.0]}), ["--method", "hinf"],
     "w2hat is improper"),
    (lambda p: _model(p, g_r={"num": [1.0, 1.0], "den": [1.0, 2.0]}), ["--method", "hinf"],
     "G_R must be strictly proper"),
    (_model, ["--method", "hinf", "--w3-corner", "-1", "--w3-rise", "10"], "must be positive"),
])
def test_cli_impossible_specs_and_bad_weights_exit_2_with_one_line(tmp_path, capsys, make, argv, words):
    out = tmp_path / "k.param"
    code = command.run(_parse([str(make(tmp_path)), *argv, "--delta", "0.03", "--hbar", "0.01",
                               "--out", str(out)]))
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert err.startswith("gcs synth: ") and "\n" not in err and words in err, err
    assert not out.exists()


# ------------------------------------------------------------------ cascade
def _linearised_rate_model(tmp_path, vehicle):
    """The innermost loop's model from sim.linearize, written as a gcs.ident skyloop-model file.

    heli: lateral cyclic (stick) -> roll rate p at hover (roll states, flapping, servo);
    plane: nose-up elevator (rad) -> pitch rate q at 25 m/s level trim (longitudinal states).
    """
    import control as ct

    from gcs.ident.model_file import ModelFile, TransferFunctionEntry, write_model
    from sim.linearize import linearize

    if vehicle == "heli":
        from sim.helicopter import AIRFRAME, HelicopterParams, trim_hover
        p = HelicopterParams()
        tr = trim_hover(p)
        states, inp, out, sign = ["p", "b_s", "a_s", "q", "servo_lat", "servo_lat_rate"], "lat", "p", 1.0
    else:
        from sim.fixedwing import AIRFRAME, FixedWingParams, trim_level
        p = FixedWingParams()
        tr = trim_level(p, airspeed=25.0, altitude=100.0)
        # the airframe's + elevator is nose down (Beard & McLain); the rate loop's output is nose up
        states, inp, out, sign = ["u", "w", "pitch", "q", "delta_e"], "elevator", "q", -1.0
    lm = linearize(AIRFRAME, p, tr.state, tr.command).select(states, [inp])
    c = np.zeros((1, len(states)))
    c[0, states.index(out)] = 1.0
    G = ct.minreal(ct.tf(ct.ss(lm.A, sign * lm.B, c, 0.0)), verbose=False)
    num = np.trim_zeros(np.where(np.abs(G.num[0][0]) < 1e-9 * np.max(np.abs(G.num[0][0])), 0.0,
                                 G.num[0][0]), "f")
    mf = ModelFile(inputs=[{"name": inp, "unit": "stick" if vehicle == "heli" else "rad"}],
                   outputs=[{"name": out, "unit": "rad/s"}],
                   transfer_functions=[TransferFunctionEntry(inp, out, list(num), list(G.den[0][0]))],
                   provenance={"method": "sim.linearize"})
    return write_model(tmp_path / f"{vehicle}_rate.json", mf)


@pytest.mark.timeout(60)
def test_cascade_plane_exports_ardupilot_names_with_margins_per_stage(tmp_path, capsys):
    out = tmp_path / "plane_pid.param"
    code = command.run(_parse([str(_linearised_rate_model(tmp_path, "plane")), "--method", "cascade",
                               "--vehicle", "plane", "--crossover", "8", "--out", str(out)]))
    text = capsys.readouterr().out
    assert code == 0, text
    for stage in ("rate", "pitch", "altitude"):
        assert f"PASS {stage}_phase_margin" in text and f"PASS {stage}_gain_margin" in text
        assert re.search(rf"stage {stage} .*phase margin \d+\.\d deg, gain margin", text)
    p = read_param_file(out)
    assert set(p) == {"PTCH2SRV_P", "PTCH2SRV_I", "PTCH2SRV_D", "PTCH2SRV_FLTD", "PTCH2SRV_TCONST",
                      "TECS_TIME_CONST", "TECS_INTEG_GAIN"}
    # every name is one the plane holds, and every value inside its range
    from autopilot.flight import flight_param_groups
    from autopilot.params import ParamStore
    store = ParamStore(flight_param_groups("plane"))
    for name, value in p.items():
        store.set(name, value, persist=False)
        assert store.get(name) == pytest.approx(value, rel=1e-6)


@pytest.mark.timeout(60)
def test_cascade_heli_with_an_identified_outer_stage_and_a_refused_crossover(tmp_path, capsys):
    rate = _linearised_rate_model(tmp_path, "heli")
    out = tmp_path / "heli_pid.param"
    vel = tmp_path / "velocity.json"          # an outer stage's own model: tilt -> velocity with drag
    vel.write_text(json.dumps({"plant": {"num": [9.81], "den": [1.0, 0.05]}}))
    code = command.run(_parse([str(rate), "--method", "cascade", "--vehicle", "heli", "--axis", "pitch",
                               "--crossover", "1.5", "--separation", "2.2",
                               "--stage-model", f"velocity={vel}", "--out", str(out)]))
    text = capsys.readouterr().out
    assert code == 0, text
    p = read_param_file(out)
    assert set(p) == {"ATC_RAT_PIT_P", "ATC_RAT_PIT_I", "ATC_RAT_PIT_D", "ATC_RAT_PIT_FLTD",
                      "ATC_ANG_PIT_P", "PSC_VELXY_P", "PSC_VELXY_I", "PSC_POSXY_P"}
    from autopilot.flight import flight_param_groups
    from autopilot.params import ParamStore
    store = ParamStore(flight_param_groups("heli"))
    for name, value in p.items():
        store.set(name, value, persist=False)
    # a fast rate crossover: the lightly damped flapping/servo modes leave no 2x gain margin
    out2 = tmp_path / "fast.param"
    code = command.run(_parse([str(rate), "--method", "cascade", "--vehicle", "heli", "--crossover", "8",
                               "--out", str(out2)]))
    cap = capsys.readouterr()
    assert code == 1 and not out2.exists()
    assert "rate_gain_margin" in cap.err and "\n" not in cap.err.strip()
    code = command.run(_parse([str(rate), "--method", "cascade", "--vehicle", "heli", "--crossover", "1.5",
                               "--stage-model", f"yaw={vel}", "--out", str(out2)]))
    assert code == 2 and "no outer stage 'yaw'" in capsys.readouterr().err


# ------------------------------------------------------------------ the file MAVProxy and QGC read
@pytest.mark.timeout(60)
def test_exported_file_loads_in_mavproxys_parameter_loader_identically(tmp_path, capsys):
    from pymavlink import mavparm      # MAVProxy's "param load" (MAVProxy/modules/mavproxy_param.py)

    from gcs.files.param_file import parse_param_text

    model, _pd = _altitude_model(tmp_path)
    out = tmp_path / "alt.param"
    assert command.run(_parse([str(model), "--method", "hinf", *ALT, "--out", str(out)])) == 0
    capsys.readouterr()
    ours = read_param_file(out)
    theirs = mavparm.MAVParmDict()
    theirs.load(str(out))
    assert "Invalid line" not in capsys.readouterr().out
    assert list(theirs) == list(ours) and "SSC_FF" in theirs
    for name, value in ours.items():
        assert theirs[name] == float(value), name                # identical, not merely close
    # a .params path gets QGC's own style: five tab-separated columns, the slot's types
    qgc = tmp_path / "alt.params"
    assert command.run(_parse([str(model), "--method", "hinf", *ALT, "--out", str(qgc)])) == 0
    rows = {r[2]: r for r in (line.split("\t") for line in qgc.read_text().splitlines()
                              if not line.startswith("#"))}
    assert list(rows) == list(ours) and all(len(r) == 5 for r in rows.values())
    assert rows["SSC_ORDER"][4] == "2" and rows["SSC_CRC"][4] == "6" and rows["SSC_A00"][4] == "9"
    assert parse_param_text(qgc.read_text()) == ours
