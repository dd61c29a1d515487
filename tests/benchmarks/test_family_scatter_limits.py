"""The scatter-robust search of the family: bench setup, scattered draws, safe drives."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.bench_family_limits import case_setup, search_case
from benchmarks.bench_family_scatter_limits import (
    ScatterShooter,
    draw_seed,
    main,
    scatter_search_case,
    with_scatter_bounds,
)
from hrt_gui.experiments.family_bounds import SCATTER_BOUND_KEY


def test_training_and_held_out_draws_are_other_specimens_of_the_bench_scatter() -> None:
    setup = case_setup("compact25", "45%-short", 0)
    # Held-out draw 0 is the bench's own draw 0 at iteration 1; training draws are others.
    assert draw_seed(setup, 0) != draw_seed(setup, 500)
    assert draw_seed(setup, 0) == draw_seed(setup, 0)
    shooter = ScatterShooter(setup, [draw_seed(setup, k) for k in (0, 1)])
    rows, maxima = shooter.play(setup.initial)
    assert shooter.shots == 2 and rows.shape[0] == 2
    # Two scattered specimens under the same drive: different errors, neither nominal.
    assert maxima[0] != pytest.approx(maxima[1], rel=1e-6)
    assert np.all(np.isfinite(rows)) and np.all(maxima > 0.0)


def test_the_scatter_search_reports_held_out_draws_of_a_safe_drive() -> None:
    row = scatter_search_case(("compact25", "45%-short", 60, 0, 2, 5))
    nominal = search_case(("compact25", "45%-short", 2, 0, "initial"))
    assert row["machine"] == "compact25" and row["case"] == "45%-short"
    assert row["safety_ok"], row["safety"]
    held = row["held_out_percent_of_initial_test"]
    assert len(held) == 5 and row["held_out_draws"] == [0, 1, 2, 3, 4]
    assert not set(row["held_out_draws"]) & set(row["training_draws"])
    assert row["percent_of_initial_test"] == pytest.approx(float(np.median(held)))
    assert row["worst_draw_percent_of_initial_test"] == pytest.approx(max(held))
    assert row["shots"] >= 60
    # The start is one of the nominal bound search's starts.
    assert row["start"] == "initial drive" or "iteration" in row["start"]
    # The same initial run (100 %) as the nominal bound and the bench.
    assert nominal["initial_e_max_test_m_s"] > 0.0


def test_the_scatter_bounds_are_added_to_the_searched_rows_only() -> None:
    content = {
        "format": "hrt-family-bounds-1",
        "rows": [{"machine": "a", "case": "c1"}, {"machine": "a", "case": "c2"}],
    }
    found = [{"machine": "a", "case": "c1", "percent_of_initial_test": 12.0}]
    out = with_scatter_bounds(content, found, "cmd")
    assert out["rows"][0][SCATTER_BOUND_KEY]["percent_of_initial_test"] == 12.0
    assert out["rows"][0][SCATTER_BOUND_KEY]["command"] == "cmd"
    assert SCATTER_BOUND_KEY not in out["rows"][1]
    assert out["format"] == "hrt-family-bounds-1"  # not every row has one yet
    every = with_scatter_bounds(out, [{"machine": "a", "case": "c2"}], "cmd")
    assert every["format"] == "hrt-family-bounds-2"


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--budget", "0"], "the shot budget must be at least 1"),
        (["--held-out", "4"], "held-out draws must be at least 5"),
        (["--training", "0"], "training draws must be at least 1"),
        (["--machines", "nope"], "no shipped machine 'nope'"),
        (["--out", "/nonexistent/bounds.json"], "no bound file"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(argv, needle, capsys) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
