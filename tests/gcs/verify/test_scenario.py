"""Scenario files: the shipped ones read, and bad input refused before anything runs."""

import copy
import json

import pytest

from gcs.cli import main as gcs_main
from gcs.verify.build import build_setup, draws
from gcs.verify.errors import ScenarioError
from gcs.verify.scenario import load_scenario, parse_scenario, route_from, scenario_names

pytestmark = pytest.mark.timeout(60)


@pytest.fixture(scope="module")
def staircase_doc():
    from importlib import resources

    return json.loads(resources.files("gcs.verify").joinpath("scenarios").joinpath(
        "paper_staircase.json").read_text())


def test_shipped_scenarios_read():
    assert {"paper_staircase", "terrain_route"} <= set(scenario_names())
    s = load_scenario("paper_staircase")
    # the paper's 120 m at 172 m/s, scaled to 25 m/s: the same 0.70 s build-up
    assert s.gust.length == pytest.approx(120.0 * 25.0 / 172.0)
    assert s.gust.length / s.airspeed == pytest.approx(120.0 / 172.0)
    assert "scaled by 25/172" in s.gust.describe(s.airspeed)
    assert s.noise.std == pytest.approx(0.9 ** 0.5)
    assert "0.009 m^2/Hz" in s.noise.describe()
    assert s.actuators.elevator_limit == 0.6 and s.airframe_params().max_elevator == 0.6
    built = build_setup(s)
    assert built.setup.noise_std == pytest.approx(0.9 ** 0.5) and built.setup.gust.shape == "rise_fall"
    calm = build_setup(s, disturbance=False).setup
    assert calm.noise_std == 0.0 and calm.gust is None


def test_draws_depend_on_the_run_index_only():
    s = load_scenario("paper_staircase")
    a = draws(s, range(6))
    b = draws(s, [4, 5])
    assert a.params[4:] == b.params and list(a.gust_start[4:]) == list(b.gust_start)
    assert len(set(a.gust_amplitude)) == 6 and all(8.0 <= x <= 12.0 for x in a.gust_amplitude)
    assert all(90.0 <= x <= 105.0 for x in a.gust_start)
    nominal = draws(s, range(3), vary=False)
    assert set(nominal.gust_start) == {100.0} and nominal.params[0] == s.airframe_params()


def _refused(doc, field, words=()):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc, "bad.json")
    text = str(info.value)
    assert "\n" not in text and "bad.json" in text and f"'{field}'" in text, text
    for w in words:
        assert w in text, text
    return text


@pytest.mark.parametrize("edit, field, words", [
    (lambda d: d.update(colour="red"), "colour", ["unknown field"]),
    (lambda d: d["gust"].update(lenght=17.0), "gust.lenght", ["unknown field"]),
    (lambda d: d["reference"].update(levels="up"), "reference.levels", ["list of numbers"]),
    (lambda d: d.pop("duration"), "duration", ["missing"]),
    (lambda d: d.update(duration=-5), "duration", ["> 0"]),
    (lambda d: d.update(airframe="heli"), "airframe", ["'plane'"]),
    (lambda d: d["gust"].update(length=17.0), "gust.length", ["either length"]),
    (lambda d: d["gust"].update(axis="north"), "gust.axis", ["'w'"]),
    (lambda d: d["noise"].update(sample_rate=50.0), "noise.sample_rate", ["control_rate"]),
    (lambda d: d.update(physics_rate=250.0), "physics_rate", ["whole multiple"]),
    (lambda d: d["monte_carlo"]["parameters"].update(wingspan=0.1), "monte_carlo.parameters.wingspan",
     ["unknown field"]),
    (lambda d: d["monte_carlo"]["parameters"].update(mass=1.5), "monte_carlo.parameters.mass", ["[0, 1)"]),
    (lambda d: d["reference"].update(route={}), "reference.route", ["terrain_route"]),
    (lambda d: d.update(format="other"), "format", ["skyloop-scenario"]),
])
def test_bad_scenarios_are_refused_naming_the_field(staircase_doc, edit, field, words):
    doc = copy.deepcopy(staircase_doc)
    edit(doc)
    assert field in _refused(doc, field, words)


def _small_route(ceiling):
    return {"format": "skyloop-scenario", "version": 1, "name": "small", "airframe": "plane",
            "duration": 60.0,
            "reference": {"kind": "terrain_route", "terrain": {"seed": 3, "config": {
                "half_extent": 1000.0, "resolution": 20.0, "hill_count": 4, "ridge_count": 1}},
                "points": [[-900.0, 0.0], [900.0, 0.0]],
                "route": {"clearance_m": 60.0, "margin_m": 10.0, "ceiling_m": ceiling}}}


def test_a_route_under_the_terrain_is_refused():
    s = parse_scenario(_small_route(600.0), "small.json")
    terrain, traj, spec = route_from(s)
    assert traj.duration >= 60.0 and spec.clearance_m == 60.0
    low = parse_scenario(_small_route(80.0), "low.json")
    with pytest.raises(ScenarioError) as info:
        route_from(low)
    assert "impossible route" in str(info.value) and "low.json" in str(info.value)
    assert "ceiling" in str(info.value)


def test_unknown_route_and_terrain_fields_are_refused():
    doc = _small_route(600.0)
    doc["reference"]["route"]["clearance"] = 50.0
    assert "clearance" in _refused(doc, "reference.route.clearance", ["unknown field"])
    doc = _small_route(600.0)
    doc["reference"]["terrain"]["config"]["hills"] = 3
    assert "hills" in _refused(doc, "reference.terrain.config.hills", ["unknown field"])


def test_gcs_bench_refuses_a_bad_scenario_with_one_line(tmp_path, staircase_doc, capsys):
    doc = copy.deepcopy(staircase_doc)
    doc["noise"]["power"] = 0.9
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    assert gcs_main(["bench", "paper", "--scenario", str(path), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "noise.power" in err and "unknown field" in err
    assert not list(tmp_path.glob("*.png"))
    assert gcs_main(["bench", "paper", "--scenario", str(tmp_path / "missing.json")]) == 2
    assert "cannot read" in capsys.readouterr().err


@pytest.mark.timeout(300)
def test_gcs_bench_paper_and_montecarlo_run(tmp_path, capsys):
    assert gcs_main(["bench", "paper", "--duration", "4", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "robust (mixed H2/Hinf)" in out and "preview (Np 600)" in out and "gust+noise" in out
    assert "robust 2-DOF (+ climb-rate FF)" in out and "robust 2-DOF (+ climb-rate FF) max |e| < 10 m" in out
    assert "scaled by 25/172" in out and "0.009 m^2/Hz" in out
    assert len(list(tmp_path.glob("*.png"))) == 6
    assert gcs_main(["bench", "montecarlo", "--duration", "3", "--runs", "3", "--controller", "robust-2dof",
                     "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "3 runs of paper_staircase flown by robust 2-DOF (+ climb-rate FF)" in out and "p95" in out
    assert (tmp_path / "montecarlo_paper_staircase.png").exists()
    assert gcs_main(["bench", "paper", "--duration", "9999"]) == 2
    assert "--duration must be in" in capsys.readouterr().err
