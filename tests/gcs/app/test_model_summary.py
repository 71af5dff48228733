"""The Tune screen's identified-model summary: a `gcs ident --out` file loaded and
summarised (order, poles/zeros, DC gain, bandwidth, fit, W2hat), bad files inline."""

import asyncio
import json

import control as ct
import numpy as np
import pytest
from textual.widgets import Input, Label, Static

from gcs.app import GroundStationApp
from gcs.app.model_summary import format_roots, model_summary, tf_figures
from gcs.app.screens.tune import NO_MODEL
from gcs.app.session import Session
from gcs.ident.model_file import ModelFile, TransferFunctionEntry, read_model, write_model
from tests.gcs.app.conftest import APP_SIZE, click, wait_for

pytestmark = pytest.mark.timeout(60)

# the seed paper's altitude plant, as a nominal model would carry it
NUM, DEN = [8.0, 22.16], [2.0, 51.2, 34.5, 112.5]
W2HAT = {"num": [0.25, -4.2967, -13.5972, -9.376], "den": [0.002, 0.13, 2.8, 20.0],
         "delay": 0.0, "dt": None}


def family_model():
    """A model file as ``gcs ident`` writes it for several segments (nominal + W2hat)."""
    entry = {"num": NUM, "den": DEN, "delay": 0.0, "dt": None}
    return ModelFile(inputs=[{"name": "SIDD.Targ", "unit": "m"}],
                     outputs=[{"name": "CTUN.Alt", "unit": "m"}],
                     transfer_functions=[TransferFunctionEntry("SIDD.Targ", "CTUN.Alt", NUM, DEN)],
                     uncertainty={"nominal": entry, "weight": W2HAT, "input": "SIDD.Targ",
                                  "output": "CTUN.Alt", "margin": 1.05, "stable": True},
                     figures={"J": {"CTUN.Alt/SIDD.Targ": 12.5}, "J_avg": 12.5,
                              "W2hat_margin": 1.05, "warnings": ["low coherence below 0.3 rad/s"]},
                     provenance={"log": "flight.bin", "method": "freq",
                                 "segments": [[10, 70, "sids"], [80, 140, "sids"]]})


def test_summary_figures_match_the_transfer_function():
    order, poles, zeros, dc, bw = tf_figures(NUM, DEN)
    plant = ct.tf(NUM, DEN)
    assert order == 3
    assert np.allclose(sorted(poles, key=abs), sorted(np.roots(DEN), key=abs))
    assert np.allclose(zeros, [-22.16 / 8.0])
    assert dc == pytest.approx(22.16 / 112.5)
    gain = abs(plant(1j * bw))
    assert gain == pytest.approx(dc * 10 ** (-3 / 20), rel=1e-4)  # 3 dB below the DC gain
    text = model_summary(family_model(), "m.json")
    assert "nominal CTUN.Alt/SIDD.Targ: order 3 (s), DC gain 0.197" in text
    assert f"bandwidth {bw:.3g} rad/s" in text
    assert "zeros -2.77" in text and format_roots(poles) in text
    assert "W2hat: present, order 3, margin 1.05" in text
    assert "J_avg 12.5" in text and "2 segments" in text
    assert "warning: low coherence" in text


def test_summary_of_single_fits_greybox_and_integrators():
    integrator = TransferFunctionEntry("u", "y", [2.0], [1.0, 0.0], 0.02)
    single = ModelFile(inputs=[{"name": "u"}], outputs=[{"name": "y"}],
                       transfer_functions=[integrator],
                       figures={"J": {"y/u": 3.0}, "J_avg": 3.0})
    text = model_summary(single)
    assert "y/u: order 1 (s), DC gain inf (integrator), bandwidth -, delay 20.0 ms" in text
    assert "W2hat: none" in text
    discrete = TransferFunctionEntry("u", "y", [0.1], [1.0, -0.9], 0.0, 0.01)
    bj = ModelFile(inputs=[{"name": "u"}], outputs=[{"name": "y"}], transfer_functions=[discrete],
                   figures={"validation": {"y/u": {"fit_percent": 91.25, "theil_u": 0.04}}})
    text = model_summary(bj)
    assert "order 1 (z, dt 0.01 s), DC gain 1" in text and "poles 0.9" in text
    assert "fit y/u: 91.2 % of the validation data, Theil U 0.040" in text
    a = np.diag([-1.0, -2.0, 0.5])
    grey = ModelFile(inputs=[{"name": "lat"}], outputs=[{"name": "p"}],
                     state_space={"A": a.tolist(), "B": [[1], [0], [0]], "C": [[1, 0, 0]],
                                  "D": [[0]], "states": ["a", "b", "c"], "dt": None, "delay": 0.01},
                     parameters={"Lb": {"value": 1.0, "cramer_rao_percent": 4.0},
                                 "Lu": {"value": 0.1, "cramer_rao_percent": 18.5}})
    text = model_summary(grey)
    assert "state space: 3 states, 1 unstable pole, delay 10.0 ms" in text
    assert "grey-box: 2 parameters, worst Cramér-Rao bound 18.5 % (Lu)" in text
    assert "fit: no figures" in text


def test_tune_screen_loads_a_model_file_and_rejects_bad_ones(tmp_path):
    good = write_model(tmp_path / "alt.json", family_model())
    assert read_model(good).uncertainty is not None  # the ident writer's own format
    garbage = tmp_path / "garbage.json"
    garbage.write_text("{ not json")
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"format": "something-else", "version": 1}))

    async def scenario():
        app = GroundStationApp(Session([]))  # no vehicle needed: a file on this machine
        async with app.run_test(size=APP_SIZE) as pilot:
            await pilot.press("f4")
            await wait_for(pilot, lambda: app.current_mode == "tune", 5, "tune section")
            screen = app.screen
            field = screen.query_one("#model-file", Input)
            error = screen.query_one("#model-error", Label)
            summary = screen.query_one("#model-summary", Static)
            assert str(summary.render()) == NO_MODEL
            for path, words in (("", "enter a model file name"),
                                (tmp_path / "missing.json", "No such file"),
                                (garbage, "not a readable model file"),
                                (other, "expected 'skyloop-model'")):
                field.value = str(path)
                await click(pilot, "#model-load")
                await wait_for(pilot, lambda: words in str(error.render()), 5, f"error for {path}")
                assert field.has_class("-invalid")
                assert str(summary.render()) == NO_MODEL
            field.value = str(good)
            await pilot.pause()
            assert str(error.render()) == "" and not field.has_class("-invalid")  # typing clears
            field.focus()
            await pilot.press("enter")  # Enter in the field loads too
            await wait_for(pilot, lambda: "W2hat: present" in str(summary.render()), 5, "summary")
            shown = str(summary.render())
            assert "order 3" in shown and "DC gain 0.197" in shown and "bandwidth" in shown
            assert screen.model is not None and not field.has_class("-invalid")
            # a bad file afterwards: inline error, the loaded model stays shown
            field.value = str(garbage)
            await click(pilot, "#model-load")
            await wait_for(pilot, lambda: "not a readable" in str(error.render()), 5, "error")
            assert str(summary.render()) == shown
        await app.session.close()

    asyncio.run(scenario())
