"""Models between GUI and CLI: File → Export model… feeds ``--model``; a project works too."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.errors import InputError
from hrt_gui.gui import model_files
from hrt_gui.io.csv_records import read_drive_csv
from hrt_gui.io.model_file import read_model
from tests.conftest import REPO_ROOT

RECORD = REPO_ROOT / "sample_data" / "table1" / "initial_2.5m_s_50kN.csv"


def _iterate(model_path, out) -> np.ndarray:
    args = ["iterate", "--model", str(model_path), "--drive", str(RECORD), "--record",
            str(RECORD), "--velocity", "2.5", "-o", str(out)]  # fmt: skip
    assert main(args) == 0
    return read_drive_csv(out).drive_V


def test_gui_export_is_the_cli_model_and_a_project_is_too(window, tmp_path, capsys):
    session = window.session
    exported = tmp_path / "model.json"
    model_files.export_model(session, exported)
    assert read_model(exported).parameters() == session.model.parameters()
    by_json = _iterate(exported, tmp_path / "a.csv")
    assert window.projects.save_to(tmp_path / "project.h5")
    by_project = _iterate(tmp_path / "project.h5", tmp_path / "b.csv")
    np.testing.assert_array_equal(by_json, by_project)
    capsys.readouterr()


def test_import_model_replaces_it_undoably(window, tmp_path):
    session = window.session
    before = session.model
    changed = before.with_updates(omega1=before.omega1 * 1.25)
    from hrt_gui.io.model_file import write_model

    write_model(tmp_path / "other.json", changed)
    model_files.import_model(window.undo_stack, session, tmp_path / "other.json")
    assert session.model.omega1 == pytest.approx(changed.omega1)
    window.undo_stack.undo()
    assert session.model.omega1 == pytest.approx(before.omega1)


def test_bad_model_files_are_refused_with_one_message(window, tmp_path, capsys):
    (tmp_path / "m.json").write_text("{", encoding="utf-8")
    with pytest.raises(InputError, match="malformed JSON"):
        model_files.import_model(window.undo_stack, window.session, tmp_path / "m.json")
    record_file = tmp_path / "record.h5"
    assert main(["convert", str(RECORD), "-o", str(record_file)]) == 0
    args = ["iterate", "--model", str(record_file), "--drive", str(RECORD), "--record",
            str(RECORD), "--velocity", "2.5", "-o", str(tmp_path / "x.csv")]  # fmt: skip
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "record.h5" in err and "Traceback" not in err
