"""The iteration run and its shot log: JSON and project-file round trips, old files, CSV."""

from __future__ import annotations

import csv
import math

import h5py
import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.io.hdf5 import set_text
from hrt_gui.io.project import Project, load_project, save_project
from hrt_gui.io.runs import (
    CSV_COLUMNS,
    IterationRun,
    ShotLog,
    run_meta_from_dict,
    run_meta_to_dict,
    shot_log_csv,
    write_shot_log_csv,
)
from tests.io.conftest import make_drive, make_record


def _shot(n: int) -> ShotLog:
    return ShotLog(
        specimen_id=f"S-{n:03d}",
        material="AA6082-T6, 2 mm",
        nominal_strength_N=12_500.0 + n,
        notes="grip re-torqued\nsecond line, with a comma",
        operator="M. Weber",
        date_utc="2026-12-17T06:00:00+00:00",
        model_sha256="ab" * 32,
        record_source=f"shot_{n}.csv",
        check={"status": "warning", "reasons": ["lag 0.2 ms"], "lag_s": 2e-4},
    )


def _runs() -> list[IterationRun]:
    first = IterationRun(
        0, make_drive(n=64), make_record(n=64), method="initial", e_max_m_s=0.4, e_mean_m_s=0.1
    )
    first.shot = _shot(0)
    second = IterationRun(
        1,
        make_drive(n=64, peak_V=2.0),
        make_record(n=64),
        settings={"learned_from": 0, "p": 0.7},
        method="linear",
        e_max_m_s=0.2,
        e_mean_m_s=0.05,
        e_max_to_fracture_m_s=0.15,
        e_mean_to_fracture_m_s=0.04,
        window=(0.01, 0.05),
        created_utc="2026-12-17T06:01:00+00:00",
        note="from run 0",
        shot=_shot(1),
    )
    return [first, second, IterationRun(2, make_drive(n=64, peak_V=1.0), method="nonlinear")]


def test_run_meta_round_trip() -> None:
    run = _runs()[1]
    back = IterationRun(1, run.drive, **run_meta_from_dict(run_meta_to_dict(run)))
    assert back.shot == run.shot
    assert (back.parent, back.window, back.method) == (0, (0.01, 0.05), "linear")
    assert back.note == run.note


def test_legacy_keywords_move_into_the_fields() -> None:
    # Earlier callers kept the method among the settings and e_max among the metrics.
    run = IterationRun(0, make_drive(n=16), None, {"method": "linear", "p": 1}, {"e_max_m_s": 0.3})
    assert (run.method, run.settings, run.e_max_m_s, run.metrics) == ("linear", {"p": 1}, 0.3, {})


def test_shot_log_in_the_project_round_trip(tmp_path) -> None:
    runs = _runs()
    save_project(tmp_path / "p.h5", Project(iterations=runs))
    back = load_project(tmp_path / "p.h5").iterations
    assert [r.shot for r in back] == [r.shot for r in runs]
    assert [r.method for r in back] == ["initial", "linear", "nonlinear"]
    assert back[1].parent == 0 and back[1].window == (0.01, 0.05)
    assert back[1].e_mean_to_fracture_m_s == 0.04 and back[1].e_max_m_s == 0.2
    assert math.isnan(back[2].e_max_m_s) and back[2].record is None
    assert back[1].settings == {"learned_from": 0, "p": 0.7}


def test_project_file_without_run_json_still_reads(tmp_path) -> None:
    """A file written before the shot log (no run_json, method among the settings)."""
    path = tmp_path / "old.h5"
    save_project(path, Project(iterations=_runs()[:2]))
    with h5py.File(path, "r+") as handle:
        for name in handle["iterations"]:
            del handle["iterations"][name].attrs["run_json"]
        set_text(handle["iterations/0001"], "metrics_json", '{"e_max_m_s": 0.2}')
    back = load_project(path).iterations
    assert [r.method for r in back] == ["initial", "linear"]
    assert back[1].shot == ShotLog() and back[1].e_max_m_s == 0.2
    assert back[1].parent == 0  # from learned_from among the settings


@pytest.mark.parametrize(
    ("meta", "where"),
    [
        ({"shot": {"nominal_strength_N": "strong"}}, "shot.nominal_strength_N"),
        ({"shot": {"nominal_strength_N": -5.0}}, "shot.nominal_strength_N"),
        ({"shot": {"operator": 3}}, "shot.operator"),
        ({"shot": []}, "shot"),
        ({"window": [0.05, 0.01]}, "window"),
        ({"parent": True}, "parent"),
    ],
)
def test_bad_run_meta_names_the_field(meta, where) -> None:
    with pytest.raises(InputError) as info:
        run_meta_from_dict(meta, "p.h5", "run")
    assert info.value.location == f"run.{where}"


def test_bad_shot_log_in_a_project_names_the_iteration(tmp_path) -> None:
    path = tmp_path / "p.h5"
    save_project(path, Project(iterations=_runs()[:1]))
    with h5py.File(path, "r+") as handle:
        set_text(handle["iterations/0000"], "run_json", '{"shot": {"material": 7}}')
    with pytest.raises(InputError, match=r"iterations/0000@run_json.shot.material"):
        load_project(path)


def test_shot_log_csv_export(tmp_path) -> None:
    runs = _runs()
    runs[1].exports["/m/drive_1.drv"] = "cd" * 32
    path = write_shot_log_csv(tmp_path / "log.csv", runs)
    with open(path, newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert [r["specimen_id"] for r in rows] == ["S-000", "S-001", ""]
    assert rows[1]["notes"] == runs[1].shot.notes  # the newline and comma survive quoting
    assert float(rows[1]["nominal_strength_N"]) == 12_501.0
    assert float(rows[1]["e_max_to_fracture_m_s"]) == 0.15
    assert rows[0]["e_max_to_fracture_m_s"] == ""
    assert rows[1]["check_status"] == "warning" and rows[1]["drive_sha256"] == "cd" * 32
    assert rows[2]["date_utc"] == "" and rows[2]["method"] == "nonlinear"
    assert shot_log_csv([]).strip() == ",".join(CSV_COLUMNS)


def test_drive_of_a_run_survives_the_project(tmp_path) -> None:
    runs = _runs()
    save_project(tmp_path / "p.h5", Project(iterations=runs))
    back = load_project(tmp_path / "p.h5").iterations
    np.testing.assert_array_equal(back[1].drive.drive_V, runs[1].drive.drive_V)
