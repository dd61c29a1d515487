"""The forecast plant chosen by a shot that missed its forecast: two development cases.

``hrt bench machines`` on development machines only (never a held-out one), three
iterations, no scatter, models identified from the machines' simulated records.

Reference (sensor-noise seed 0, 2026-12-17; docs/beyond-the-paper.md §6): compact25
"90%-short" (0.89 of the stall force) reads 46 / 41 / 37 % of the initial run after
iterations 1/2/3 with the nonlinear forecast plant throughout, whose forecasts promised
18 / 6 / 6 %; after the first shot missed its forecast by more than two times and the
linear plant foresaw it closer, the later updates forecast with the linear plant: 46 / 17
/ 5 %. Asserted: the first shot misses and the linear plant is chosen; the second and
third shots are at most half of those without the choice.

figure2 "90%-long" (0.92 of the stall force, models of seed 1) missed its forecast as
well, but there the nonlinear plant foresaw the shot closer: it keeps the nonlinear
plant (with the linear one its third shot read 80 % instead of 66 %). Asserted, with the
model as identified before the valve's spool rate limit was read from the calibration
runs (``spool_rate_per_s = inf``): with the limit (figure2's valve slews at 80 /s, the
fit reads 89 /s) its forecasts come true within a factor of two and nothing is chosen.
"""

from __future__ import annotations

import math

import pytest

from hrt_gui.experiments import family_bench, series_run
from hrt_gui.experiments.identified import family_identified_model
from hrt_gui.learning.model_based import plant_choice
from hrt_gui.learning.settings import DEFAULT_METHOD
from tests.experiments.helpers import default_method_figures


def _run(monkeypatch, machine, case, seed=0, *, choose=True, model=None):
    monkeypatch.setattr(family_bench, "METHODS", (DEFAULT_METHOD,))
    if not choose:
        monkeypatch.setattr(plant_choice, "MISS_RATIO", math.inf)
    asked = []
    original = series_run.plant_after_shot

    def recorded(*args, **kwargs):
        out = original(*args, **kwargs)
        asked.append(out)
        return out

    monkeypatch.setattr(series_run, "plant_after_shot", recorded)
    return default_method_figures(machine, case, seed, model), asked


def test_near_stall_a_shot_the_linear_plant_foresaw_better_switches_the_plant(
    monkeypatch,
) -> None:
    figures, asked = _run(monkeypatch, "compact25", "90%-short")
    plant, seen = asked[0]
    assert plant == "linear" and seen.linear_rms_m_s < seen.nonlinear_rms_m_s, asked
    with pytest.MonkeyPatch.context() as other:
        without, _ = _run(other, "compact25", "90%-short", choose=False)
    assert figures[0] == pytest.approx(without[0])  # the first update is the same
    for k in (1, 2):
        assert figures[k] <= 0.5 * without[k], (figures, without)


def test_a_shot_the_nonlinear_plant_foresaw_better_keeps_it(monkeypatch) -> None:
    model = family_identified_model("figure2", 1).with_updates(spool_rate_per_s=math.inf)
    _, asked = _run(monkeypatch, "figure2", "90%-long", seed=1, model=model)
    missed = [seen for _, seen in asked if seen is not None]
    assert missed, "the case's shots missed their forecasts by more than two times"
    assert all(plant == "auto" for plant, _ in asked), asked
    assert all(seen.closer == "nonlinear" for seen in missed), missed
