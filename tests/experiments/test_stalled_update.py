"""The default method where its least squares take no step: a development case.

``hrt bench machines`` on the development machine "longhose" (never a held-out one), case
"90%-short", three iterations, no scatter, the model identified from the machine's
simulated records.

Reference (this case, sensor-noise seed 0, 2026-12-18): e_max hit → break after
iterations 1/2/3 is 23.5 / 23.5 / 23.5 % of the initial run with ``stall_minimax = 0``:
the second update finds no step that lowers its least-squares objective and replays the
first drive (the same shot again), and so does the third. With the re-solve towards the
test's largest error (the default, :func:`hrt_gui.learning.model_based.solver.solve_update`;
its break split between samples, since the test is short) the second shot reads 12.1 %.
Asserted: without it the second shot repeats the first (within 0.5 points); with it the
second shot is at most two thirds of the first. (Until the forecast read the last test's
post-break error from its break, 2026-12-18, the case was table1 "45%-short", whose third
update stalled; it no longer does.)
"""

from __future__ import annotations

import pytest

from hrt_gui.experiments import family_bench
from hrt_gui.experiments.family_bench import MachinesConfig
from hrt_gui.learning import methods
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.settings import DEFAULT_METHOD
from tests.experiments.helpers import default_method_figures


def _figures(monkeypatch: pytest.MonkeyPatch, options: ModelBasedOptions | None) -> list[float]:
    monkeypatch.setattr(family_bench, "METHODS", (DEFAULT_METHOD,))
    if options is not None:
        default = methods.REGISTRY[DEFAULT_METHOD]
        method = methods.ModelBasedMethod(default.name, default.description, options=options)
        monkeypatch.setitem(methods.REGISTRY, DEFAULT_METHOD, method)
    return default_method_figures("longhose", "90%-short")


def test_without_the_re_solve_the_second_update_replays_the_first_drive(monkeypatch) -> None:
    figures = _figures(monkeypatch, ModelBasedOptions(stall_minimax=0.0))
    assert abs(figures[1] - figures[0]) <= 0.5, figures


def test_the_re_solve_towards_the_largest_error_lowers_the_second_shot(monkeypatch) -> None:
    figures = _figures(monkeypatch, None)
    assert figures[1] <= 2.0 / 3.0 * figures[0], figures


def test_hrt_iterate_says_that_the_stalled_update_was_solved_again(tmp_path, capsys) -> None:
    """The second update of the same case through ``hrt iterate`` (its default settings),
    from the files an operator would have: the model, the first drive and its record."""
    from hrt_gui.cli import main
    from hrt_gui.experiments.family_bench import CaseTask, run_case
    from hrt_gui.experiments.identified import family_identified_model
    from hrt_gui.io.csv_records import drive_to_csv_text
    from hrt_gui.io.model_file import write_model
    from hrt_gui.io.records import write_record
    from hrt_gui.machine import family

    config = MachinesConfig(machines=("longhose",), iterations=1, jobs=1)
    index = [m.name for m in family.members()].index("longhose")
    case_index, case = next(
        (i, c) for i, c in enumerate(family.member("longhose").cases) if c.name == "90%-short"
    )
    model = family_identified_model("longhose", config.seed)
    records, drives = {}, {}
    run_case(
        CaseTask("longhose", index, False, case, case_index, None, model, config),
        on_shot=lambda m, k, r: records.update({(m, k): r}),
        on_drive=lambda m, k, d: drives.update({(m, k): d}),
    )
    key = (DEFAULT_METHOD, 1)
    write_model(tmp_path / "model.json", model)
    write_record(tmp_path / "record.csv", records[key])
    (tmp_path / "drive.csv").write_text(drive_to_csv_text(drives[key]))
    argv = [
        "iterate", "--model", str(tmp_path / "model.json"), "--drive", str(tmp_path / "drive.csv"),
        "--record", str(tmp_path / "record.csv"), "--velocity", str(case.velocity_m_s),
        "-o", str(tmp_path / "next.csv"),
    ]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("update "))
    assert "the least squares took no step; solved again towards the test's largest" in line
    # The check before the shot forecasts the drive as the update did (the break split
    # between samples): the same figure.
    forecast = float(line.split("forecasts e_max over the test ")[1].split(" m/s")[0])
    expected = f"forecast next run (model): e_max over the test (hit to break) {forecast:.3f} m/s"
    assert expected in out
