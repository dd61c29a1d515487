"""``hrt iterate`` / ``hrt warm-start``: the record must belong to the drive; the history
is validated first, stores the drive before it is published, and is all-or-nothing.

The sample records of the virtual machine's Table 1 initial runs carry their drive
channel, so each serves as its own drive too; the 5 m/s and 2.5 m/s ones are the
mismatched pair (constant levels 2.62 V and 1.32 V of the calibration table).
"""

from __future__ import annotations

import json

import numpy as np

from hrt_gui.cli import main
from hrt_gui.errors import InputError
from hrt_gui.io.csv_records import read_drive_csv, read_record_csv, write_record_csv
from hrt_gui.learning.history import INDEX_FILE, IterationHistory
from hrt_gui.record import Record
from tests.conftest import REPO_ROOT

MODEL = REPO_ROOT / "hrt_gui" / "data" / "demo_model.json"
R50 = REPO_ROOT / "sample_data" / "table1" / "initial_5.0m_s_50kN.csv"
R25 = REPO_ROOT / "sample_data" / "table1" / "initial_2.5m_s_50kN.csv"


def _iterate(drive, record, out, *extra: str) -> list[str]:
    return [
        "iterate", "--model", str(MODEL), "--drive", str(drive), "--record", str(record),
        "--velocity", "5", "-o", str(out), *extra,
    ]  # fmt: skip


def test_iterate_refuses_a_record_of_another_test(tmp_path, capsys) -> None:
    out = tmp_path / "d1.csv"
    assert main(_iterate(R50, R25, out, "--history", str(tmp_path / "h"))) == 2
    err = capsys.readouterr().err
    assert f"record {R25} was not made with drive {R50}" in err
    assert "drive channel differs by 1.3 V" in err and "target velocity 2.5 m/s" in err
    assert "Traceback" not in err
    assert not out.exists()
    assert not (tmp_path / "h").exists()  # nothing stored either, not even the folder


def test_warm_start_refuses_a_record_of_another_test(tmp_path, capsys) -> None:
    out = tmp_path / "w.csv"
    args = [
        "warm-start", "--model", str(MODEL), "--drive", str(R50), "--record", str(R25),
        "--velocity", "5", "--breaking-force", "70e3", "-o", str(out),
    ]  # fmt: skip
    assert main(args) == 2
    err = capsys.readouterr().err
    assert f"record {R25} was not made with drive {R50}" in err
    assert not out.exists()


def test_iterate_warns_without_drive_channel(tmp_path, capsys) -> None:
    full = read_record_csv(R50)
    blind = Record(
        full.time_s, np.zeros(full.n_samples), full.position_m, full.force_N, full.velocity_m_s
    )
    path = tmp_path / "no_drive_channel.csv"
    write_record_csv(path, blind)
    out = tmp_path / "d1.csv"
    assert main([*_iterate(R50, path, out), "--json"]) == 0
    captured = capsys.readouterr()
    assert "warning:" in captured.err and "no drive channel" in captured.err
    assert json.loads(captured.out)["drive_record_check"]["status"] == "warning"
    assert out.exists()


def test_the_history_stores_the_drive_that_is_published(tmp_path, capsys) -> None:
    out = tmp_path / "d1.csv"
    history_dir = tmp_path / "h"
    assert main(_iterate(R50, R50, out, "--history", str(history_dir))) == 0
    assert "drive/record    ok" in capsys.readouterr().out
    history = IterationHistory(history_dir)
    assert [e.parent for e in history.entries] == [None, 0]
    published = read_drive_csv(out)
    np.testing.assert_array_equal(history.drive(1).drive_V, published.drive_V)


def test_a_corrupt_history_is_an_error_before_anything_is_written(tmp_path, capsys) -> None:
    history_dir = tmp_path / "h"
    history_dir.mkdir()
    (history_dir / INDEX_FILE).write_text('{"schema_version": 1, "entries": [', encoding="utf-8")
    out = tmp_path / "d1.csv"
    assert main(_iterate(R50, R50, out, "--history", str(history_dir))) == 2
    err = capsys.readouterr().err
    assert str(history_dir / INDEX_FILE) in err and "malformed JSON" in err
    assert not out.exists()
    assert sorted(p.name for p in history_dir.iterdir()) == [INDEX_FILE]


def test_a_history_with_a_missing_drive_file_is_an_error_first(tmp_path, capsys) -> None:
    history_dir = tmp_path / "h"
    assert main(_iterate(R50, R50, tmp_path / "d1.csv", "--history", str(history_dir))) == 0
    (history_dir / "drive_001.csv").unlink()
    index = (history_dir / INDEX_FILE).read_bytes()
    out = tmp_path / "d2.csv"
    assert main(_iterate(R50, R50, out, "--history", str(history_dir))) == 2
    assert "drive_001.csv" in capsys.readouterr().err
    assert not out.exists()
    assert (history_dir / INDEX_FILE).read_bytes() == index


def test_a_failed_publish_leaves_the_history_as_it_was(tmp_path, capsys, monkeypatch) -> None:
    history_dir = tmp_path / "h"
    assert main(_iterate(R50, R50, tmp_path / "d1.csv", "--history", str(history_dir))) == 0
    before = {p.name: p.read_bytes() for p in history_dir.iterdir()}

    def failing_publish(path, *args, **kwargs):
        raise InputError("disk full", path)

    monkeypatch.setattr("hrt_gui.learning.safety.gate.write_checked_drive", failing_publish)
    out = tmp_path / "d2.csv"
    assert main(_iterate(R50, R50, out, "--history", str(history_dir))) == 2
    assert "disk full" in capsys.readouterr().err
    assert not out.exists()
    after = {p.name: p.read_bytes() for p in history_dir.iterdir()}
    assert after == before  # the entry, its drive and the record attached were taken back


def test_an_existing_output_is_refused_before_the_history_changes(tmp_path, capsys) -> None:
    out = tmp_path / "d1.csv"
    out.write_text("keep", encoding="utf-8")
    history_dir = tmp_path / "h"
    assert main(_iterate(R50, R50, out, "--history", str(history_dir))) == 2
    assert "--force" in capsys.readouterr().err
    assert out.read_text(encoding="utf-8") == "keep"
    assert not history_dir.exists()
