"""``hrt iterate --history`` learns from its series as the bench and the panel do.

The development case figure2 "90%-short" of ``hrt bench machines`` (model identified
from the machine's simulated records, seed 0), played by an operator with the CLI: the
constant first drive and its record, then ``hrt iterate --history H`` twice, each drive
played on the same virtual machine in between. Reference: the bench's own drives of
that case (``run_case``), whose second update forecasts with the linear plant after the
first shot missed its forecast (docs/beyond-the-paper.md §6).
"""

from __future__ import annotations

import json

import numpy as np

from hrt_gui.cli import main
from hrt_gui.experiments.family_bench import CaseTask, MachinesConfig, case_rig, run_case
from hrt_gui.experiments.identified import family_identified_model
from hrt_gui.io.csv_records import drive_to_csv_text, read_drive_csv
from hrt_gui.io.model_file import write_model
from hrt_gui.io.records import write_record
from hrt_gui.learning.settings import DEFAULT_METHOD
from hrt_gui.machine import family

MACHINE, CASE = "figure2", "90%-short"


def test_the_cli_series_fixes_the_plant_and_repeats_the_benchs_drives(tmp_path, capsys) -> None:
    config = MachinesConfig(machines=(MACHINE,), iterations=2, jobs=1)
    index = [m.name for m in family.members()].index(MACHINE)
    case_index, case = next(
        (i, c) for i, c in enumerate(family.member(MACHINE).cases) if c.name == CASE
    )
    model = family_identified_model(MACHINE, config.seed)
    task = CaseTask(MACHINE, index, False, case, case_index, None, model, config)
    bench = {}
    run_case(
        task, on_drive=lambda m, k, d: bench.update({(m, k): d}) if m == DEFAULT_METHOD else None
    )
    rig = case_rig(task)
    write_model(tmp_path / "model.json", model)
    history = tmp_path / "history"
    drive = rig.initial_drive
    lines = []
    for k in (1, 2):
        (tmp_path / f"drive_{k - 1}.csv").write_text(drive_to_csv_text(drive))
        write_record(tmp_path / f"record_{k - 1}.csv", rig.shot(drive, k - 1))
        argv = [
            "iterate", "--model", str(tmp_path / "model.json"),
            "--drive", str(tmp_path / f"drive_{k - 1}.csv"),
            "--record", str(tmp_path / f"record_{k - 1}.csv"),
            "--velocity", str(case.velocity_m_s), "--history", str(history),
            "-o", str(tmp_path / f"drive_{k}.csv"),
        ]  # fmt: skip
        assert main(argv) == 0
        lines.append(capsys.readouterr().out)
        drive = read_drive_csv(tmp_path / f"drive_{k}.csv")
        np.testing.assert_allclose(
            drive.drive_V, bench[(DEFAULT_METHOD, k)].drive_V, atol=1e-6, err_msg=f"drive {k}"
        )
    assert not any(x.startswith("series ") for x in lines[0].splitlines())
    series = next(x for x in lines[1].splitlines() if x.startswith("series "))
    assert "forecast with the linear plant (it foresaw the shot of drive 1 better)" in series
    stored = json.loads((history / "history.json").read_text())["entries"]
    assert stored[1]["forecast_e_max_test_m_s"] > 0.0
    # The second call learns from drive 1's record and prints what drive 1's update forecast.
    assert "forecast of it" not in lines[0]
    said = next(x for x in lines[1].splitlines() if "forecast of it" in x)
    assert said.endswith(f"{stored[1]['forecast_e_max_test_m_s']:.4f} m/s")
    assert stored[2]["settings"]["forecast_plant"] == "linear"
