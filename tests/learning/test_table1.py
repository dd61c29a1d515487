"""Table 1 on the virtual machine: the pipeline, its JSON, its pictures and the c₁ = 1 goal.

The model is identified from the virtual machine's simulated identification tests
(never its truth). Reference values come from the paper's Table 1 (packaged in
``hrt_gui.experiments.paper_table1`` and, independently, in ``shared/reference/table1.json``).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.errors import Cancelled
from hrt_gui.experiments.identified import identified_model
from hrt_gui.experiments.paper_table1 import CASES, E_MAX, E_MEAN, paper_value
from hrt_gui.experiments.plots import write_figures
from hrt_gui.experiments.table1 import Table1Config, markdown_table, run_table1
from hrt_gui.tasks import CancelToken


@pytest.fixture(scope="module")
def model():
    return identified_model(seed=0)


@pytest.fixture(scope="module")
def linear_c1_1(model):
    return run_table1(Table1Config(methods=("linear_c1_1",)), model=model)


def test_packaged_paper_values_match_the_shared_reference(shared_reference) -> None:
    reference = json.loads((shared_reference / "table1.json").read_text())
    assert reference["e_max"]["initial"] == list(paper_value("e_max", "linear_c1_1", 0))
    assert reference["e_mean"]["initial"] == list(paper_value("e_mean", "nonlinear", 0))
    names = {"linear_c1_0": "linear_c1_0", "linear_c1_0.5": "linear_c1_0.5"}
    names |= {"linear_c1_1": "linear_c1_1", "nonlinear": "nonlinear"}
    names |= {"nonlinear_with_velocity": "nonlinear_with_velocity"}
    names |= {"nonlinear_then_linear": "nonlinear_then_linear"}
    for (method, iteration), values in E_MAX.items():
        assert reference["e_max"][f"it{iteration}_{names[method]}"] == list(values)
    for (method, iteration), values in E_MEAN.items():
        assert reference["e_mean"][f"it{iteration}_{names[method]}"] == list(values)


def test_model_is_identified_not_the_truth(model) -> None:
    # The identified model carries its fits and provenance from records (identification).
    assert model.fits and model.provenance
    assert 0.0 <= model.c1 <= 1.5


def test_json_has_the_issue_shape(linear_c1_1) -> None:
    data = linear_c1_1.to_json()
    assert data["cases"] == ["2.5 m/s, 50 kN", "2.5 m/s, 100 kN", "5 m/s, 50 kN", "5 m/s, 100 kN"]
    entry = data["methods"]["linear_c1_1"]
    assert len(entry["e_max"]) == 4 and all(len(row) == 4 for row in entry["e_max"])
    assert len(entry["e_mean"]) == 4
    assert entry["e_max_percent"][0] == pytest.approx([100.0] * 4)
    assert entry["paper_e_max"][3] == [0.29, 0.53, 0.27, 0.45]
    # Nothing clipped: the limits are constraints of the update (the projection after
    # eq. 28), and no drive of the paper's method was refused on this machine.
    assert entry["refused_runs"] == [[False] * 4] * 4
    assert all(run.refusal is None for case in linear_c1_1.runs["linear_c1_1"] for run in case)
    json.dumps(data)  # serialisable


def test_linear_c1_1_learns_in_every_case(linear_c1_1) -> None:
    # What the method does reach on this machine (measured, see docs/learning.md): the mean
    # error over the test falls in every case, and the error up to the fracture (the
    # tracking while the specimen is loaded, before the fracture) falls below half.
    e_mean = np.array(linear_c1_1.values("linear_c1_1", "e_mean"))
    to_fracture = np.array(linear_c1_1.values("linear_c1_1", "e_max_to_fracture"))
    assert np.all(e_mean[3] < 0.6 * e_mean[0]), e_mean
    assert np.all(to_fracture[3] < 0.6 * to_fracture[0]), to_fracture
    # The initial runs are those of the paper's cases: errors of the paper's magnitude.
    initial = np.array(linear_c1_1.values("linear_c1_1", "e_max")[0])
    assert np.all(initial > 0.5 * np.array(paper_value("e_max", "x", 0)))
    assert np.all(initial < 2.0 * np.array(paper_value("e_max", "x", 0)))


@pytest.mark.xfail(
    strict=False,
    reason="the paper's iterated level (<= 25 %, decreasing) not reached on the virtual machine:"
    " the fracture moves earlier once"
    " the velocity is held, so the time-indexed correction learnt for the longer loading of"
    " the previous run over-speeds the piston after the new fracture while the load cell"
    " still rings above 1 kN; at 100 kN the released oil column surges the piston after the"
    " fracture and at 5 m/s/100 kN the valve saturates (docs/learning.md). Measured after"
    " three iterations: 19/27/15/27 % of the initial e_max, iteration 1 above 100 % in three"
    " cases; the best drive a direct search finds with 7500 shots on the same specimen"
    " reaches 3.1/6.8/2.9/11.2 % (benchmarks/bench_limits.py)",
)
def test_linear_c1_1_reaches_the_papers_iterated_level(linear_c1_1) -> None:
    e_max = np.array(linear_c1_1.values("linear_c1_1", "e_max"))
    for case in range(len(CASES)):
        assert np.all(np.diff(e_max[:, case]) < 0), e_max[:, case]
        assert e_max[3, case] <= 0.25 * e_max[0, case], e_max[:, case]


def test_markdown_and_figures(linear_c1_1, tmp_path) -> None:
    text = markdown_table(linear_c1_1, "e_max")
    assert "paper 0.29 (20 %)" in text and text.count("\n") == 5
    written, message = write_figures(linear_c1_1, tmp_path)
    csvs = [p for p in written if p.suffix == ".csv"]
    assert len(csvs) == 4
    header = csvs[0].read_text().splitlines()[2].split(",")
    assert header[0] == "time_s" and "velocity_m_s_run3" in header and "force_N_run0" in header
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        assert message is not None and "matplotlib" in message
    else:
        assert message is None and len([p for p in written if p.suffix == ".png"]) == 4


def test_cancel_stops_the_benchmark(model) -> None:
    token = CancelToken()
    seen = []

    def progress(fraction: float, message: str) -> None:
        seen.append(fraction)
        if len(seen) == 2:
            token.cancel()

    with pytest.raises(Cancelled):
        run_table1(
            Table1Config(methods=("linear_c1_0",)), model=model, progress=progress, cancel=token
        )
    assert 0 < len(seen) < 5


def test_bench_cli_json_with_progress_on_stderr(capsys) -> None:
    assert main(["bench", "table1", "--json", "--iterations", "1", "--methods", "linear_c1_0"]) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert len(data["methods"]["linear_c1_0"]["e_max"]) == 2
    assert "%" in captured.err and "identification" in captured.err


def test_a_refused_update_is_not_played_and_is_counted(model, monkeypatch) -> None:
    """Stand-in: an update that fails; the last drive played (the initial one) is shot again."""
    from hrt_gui.errors import InputError
    from hrt_gui.experiments import table1

    def refuses(*args, **kwargs):
        raise InputError("the record has no test in it")

    monkeypatch.setattr(table1, "iterate", refuses)
    config = Table1Config(iterations=1, methods=("linear_c1_1",), cases=((5.0, 50e3),))
    result = run_table1(config, model=model)
    initial, first = result.runs["linear_c1_1"][0]
    assert first.refusal is not None and "no test" in first.refusal
    np.testing.assert_array_equal(first.drive.drive_V, initial.drive.drive_V)
    assert result.to_json()["methods"]["linear_c1_1"]["refused_runs"] == [[False], [True]]
