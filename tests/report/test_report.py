"""The project report: content, HTML and CSV, and the ``hrt report`` command."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.io.project import Project, save_project
from hrt_gui.report import build_report, csv_files, render_html
from hrt_gui.report.svg import decimate, nice_ticks
from hrt_gui.signals.filters import velocity_from_position
from hrt_gui.signals.metrics import velocity_errors
from tests.report.conftest import TARGET_M_S


def test_shot_rows_carry_both_metrics_computed_from_the_records(project: Project) -> None:
    content = build_report(project)
    assert [s.index for s in content.shots] == [0, 1]
    for shot, entry in zip(content.shots, project.iterations, strict=True):
        record = entry.record
        velocity = velocity_from_position(record.position_m, record.sample_rate_Hz, 500.0)
        # Independent recomputation with the metric functions (eq. 35 as written).
        eq35 = velocity_errors(record.time_s, velocity, TARGET_M_S, record.force_N)
        assert shot.e_max_eq35_m_s == pytest.approx(eq35.e_max_m_s, rel=1e-12)
        # The test (hit to break) is a subset of eq. 35's samples: never a larger maximum.
        assert shot.e_max_test_m_s <= shot.e_max_eq35_m_s + 1e-12
        assert shot.hit_s < shot.break_s
    model_keys = {q.key for q in content.model}
    assert {"omega2", "zeta20", "c1"} <= model_keys
    omega2 = next(q for q in content.model if q.key == "omega2")
    # Displayed in Hz: ω₂ / 2π (closed form).
    assert omega2.value == pytest.approx(project.model.omega2 / (2 * math.pi))
    assert omega2.unit == "Hz"
    # The demo model's valve has a spool rate limit (identified from the calibration runs).
    rate = next(q for q in content.model if q.key == "spool_rate_per_s")
    assert rate.value == project.model.spool_rate_per_s and rate.unit == "1/s"


def test_html_is_self_contained_with_charts_and_units(project: Project) -> None:
    html = render_html(build_report(project, title="demo"))
    assert html.startswith("<!DOCTYPE html>")
    assert html.count("<svg") == 6  # velocity, force, drive per shot
    for label in ("time (ms)", "velocity (m/s)", "force (kN)", "drive (V)", "eq. 35"):
        assert label in html
    assert "<script" not in html and "http://" not in html.replace(
        'xmlns="http://www.w3.org/2000/svg"', ""
    )


def test_csv_files_round_trip_the_shot_table(project: Project) -> None:
    content = build_report(project)
    files = csv_files(content)
    assert {"shots.csv", "model.csv", "shot_000_drive.csv", "shot_001_record.csv"} <= set(files)
    rows = list(csv.DictReader(files["shots.csv"].splitlines()))
    assert float(rows[1]["e_max_test_m_s"]) == content.shots[1].e_max_test_m_s
    drive_rows = list(csv.reader(files["shot_001_drive.csv"].splitlines()))[1:]
    drive = np.array([float(r[1]) for r in drive_rows])
    np.testing.assert_array_equal(drive, project.iterations[1].drive.drive_V)


def test_report_command_writes_html_and_csv_and_refuses_to_overwrite(
    project: Project, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "p.h5"
    save_project(path, project)
    out = tmp_path / "report.html"
    assert main(["report", str(path), "-o", str(out), "--csv", str(tmp_path / "csv")]) == 0
    assert out.read_text(encoding="utf-8").count("<svg") == 6
    assert (tmp_path / "csv" / "shots.csv").is_file()
    assert main(["report", str(path), "-o", str(out)]) == 2
    assert "exists" in capsys.readouterr().err


def test_empty_project_reports_what_is_missing() -> None:
    content = build_report(Project())
    assert content.shots == []
    assert any("no identified model" in note for note in content.notes)
    assert "<svg" not in render_html(content)


def test_nice_ticks_and_peak_preserving_decimation() -> None:
    assert nice_ticks(0.0, 9.3) == [0.0, 2.0, 4.0, 6.0, 8.0]
    x = np.arange(100_000, dtype=float)
    y = np.sin(x / 1000.0)
    y[54_321] = 7.0  # one spike must survive the thinning
    xd, yd = decimate(x, y, 1000)
    assert xd.size <= 1000
    assert yd.max() == 7.0 and yd.min() == pytest.approx(y.min())


def test_shot_table_carries_the_shot_log(project: Project) -> None:
    from dataclasses import replace

    from hrt_gui.io.runs import ShotLog

    logged = replace(
        project,
        iterations=[
            replace(
                entry,
                shot=ShotLog(
                    specimen_id=f"S-{entry.index}<b>",
                    material="AA6082",
                    operator="M. Weber",
                    date_utc=f"2026-12-17T06:0{entry.index}:00+00:00",
                ),
            )
            for entry in project.iterations
        ],
    )
    content = build_report(logged)
    assert [s.method for s in content.shots] == ["initial", "linear"]
    assert [s.specimen_id for s in content.shots] == ["S-0<b>", "S-1<b>"]
    html = render_html(content)
    assert "S-1&lt;b&gt;" in html and '<th class="text">operator</th>' in html
    rows = list(csv.DictReader(csv_files(content)["shots.csv"].splitlines()))
    assert [r["date_utc"] for r in rows] == [
        "2026-12-17T06:00:00+00:00",
        "2026-12-17T06:01:00+00:00",
    ]
    assert rows[0]["material"] == "AA6082" and rows[1]["operator"] == "M. Weber"
