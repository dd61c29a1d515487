"""The forecast plant chosen by a shot that missed its forecast: two development cases.

``hrt bench machines`` on development machines only (never a held-out one), three
iterations, no scatter, models identified from the machines' simulated records.

Reference (sensor-noise seed 0, 2026-12-18; docs/beyond-the-paper.md §6): figure2
"90%-short" (near stall) misses its first forecast by more than two times, and the linear
plant foresaw the shot closer (RMS 0.24 m/s against the nonlinear plant's 1.02): the
later updates forecast with the linear plant. That case reads 55 / 17 / 12 % of the
initial run after iterations 1/2/3 with the choice, 55 / 14 / 12 % without it. Until the
nonlinear plant's mass was re-fitted to the last test (2026-12-18) the case here was
compact25 "90%-short", 46 / 17 / 5 % with the choice and 46 / 41 / 37 % without; with the
re-fitted mass its first shot no longer misses (8 %), and no development case now shows
the choice's gain. Asserted: the miss, the switch, and the first update unchanged.

compact25 "90%-short" (0.89 of the stall force) missed a forecast as well, but there the
nonlinear plant foresaw the shot closer: it keeps the nonlinear plant ("auto" throughout).
"""

from __future__ import annotations

import math

import pytest

from hrt_gui.experiments import family_bench, series_run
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
    figures, asked = _run(monkeypatch, "figure2", "90%-short")
    plant, seen = asked[0]
    assert plant == "linear" and seen.linear_rms_m_s < seen.nonlinear_rms_m_s, asked
    with pytest.MonkeyPatch.context() as other:
        without, _ = _run(other, "figure2", "90%-short", choose=False)
    assert figures[0] == pytest.approx(without[0])  # the first update is the same
    assert figures[1:] != pytest.approx(without[1:])  # the later ones are not


def test_a_shot_the_nonlinear_plant_foresaw_better_keeps_it(monkeypatch) -> None:
    _, asked = _run(monkeypatch, "compact25", "90%-short")
    missed = [seen for _, seen in asked if seen is not None]
    assert missed, "the case's shots missed their forecasts by more than two times"
    assert all(plant == "auto" for plant, _ in asked), asked
    assert all(seen.closer == "nonlinear" for seen in missed), missed
