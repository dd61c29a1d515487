"""Import options and profiles: JSON round trip, checks, merging, the store, previews."""

from __future__ import annotations

import json

import pytest

from hrt_gui.errors import InputError
from hrt_gui.io.csv_import import CsvImportOptions, preview
from hrt_gui.io.import_options import (
    ImportOptions,
    ImportProfile,
    ProfileStore,
    needs_import_choices,
    read_imported,
    user_profile_path,
)
from tests.conftest import REPO_ROOT
from tests.io.german_export import HEADER, write_german_export

RECORD = REPO_ROOT / "sample_data" / "table1" / "initial_2.5m_s_50kN.csv"
GERMAN = ImportOptions(
    CsvImportOptions(
        delimiter="semicolon",
        decimal=",",
        skip_rows=2,
        encoding="latin-1",
        columns={"force_N": "Kraft", "time_s": 0},
        units={"Weg [mm]": "mm"},
        flip=("force_N",),
    ),
    group="Gruppe 1",
)


def test_options_round_trip_through_json() -> None:
    text = json.dumps(GERMAN.to_dict())
    assert ImportOptions.from_dict(json.loads(text)) == GERMAN
    assert ImportOptions().to_dict() == {}  # only what differs from auto-detection
    assert ImportOptions().is_default() and not GERMAN.is_default()


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        ([], "JSON object"),
        ({"delimeter": ";"}, "key 'delimeter'"),
        ({"skip_rows": "2"}, "key 'skip_rows'"),
        ({"skip_rows": True}, "key 'skip_rows'"),
        ({"flip": "force_N"}, "key 'flip'"),
        ({"columns": {"force_N": 1.5}}, "key 'columns.force_N'"),
        ({"delimiter": "|"}, "delimiter must be"),
        ({"group": 3}, "key 'group'"),
    ],
)
def test_bad_options_name_the_key(data, fragment) -> None:
    with pytest.raises(InputError, match=fragment.replace(".", r"\.")):
        ImportOptions.from_dict(data, "profiles.json")


def test_explicit_options_override_a_profile_key_by_key() -> None:
    explicit = ImportOptions(CsvImportOptions(columns={"drive_V": "Soll"}, encoding="cp1252"))
    merged = GERMAN.merged(explicit)
    assert merged.csv.columns == {"force_N": "Kraft", "time_s": 0, "drive_V": "Soll"}
    assert merged.csv.encoding == "cp1252" and merged.csv.skip_rows == 2
    assert merged.csv.flip == ("force_N",) and merged.group == "Gruppe 1"


def test_store_user_file_project_precedence_and_match(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "cfg"))
    assert user_profile_path() == tmp_path / "cfg" / "hrt_gui" / "import_profiles.json"
    store = ProfileStore()
    assert store.names() == []
    options = ImportOptions(CsvImportOptions(encoding="latin-1", skip_rows=2))
    store.save(ImportProfile("HRT", options, tuple(HEADER.split(";"))))
    assert ProfileStore().get("HRT").options == options  # read back from the file
    project = ProfileStore(project={"HRT": {"options": {"encoding": "cp1252"}}})
    assert project.get("HRT").options.csv.encoding == "cp1252"  # the project's wins
    export = write_german_export(tmp_path / "a.csv", read_imported(RECORD))
    assert ProfileStore().match(export).name == "HRT"
    assert ProfileStore().match(RECORD) is None
    with pytest.raises(InputError, match=r"no import profile named 'MTS'.*HRT"):
        store.get("MTS")


def test_broken_profile_file_is_one_error(tmp_path) -> None:
    path = tmp_path / "import_profiles.json"
    path.write_text('{"profiles": {"x": {"options": {"skip_rows": -1}}}}', encoding="utf-8")
    with pytest.raises(InputError, match="skip_rows") as info:
        ProfileStore(path).names()
    assert str(path) in str(info.value)
    path.write_text("{", encoding="utf-8")
    with pytest.raises(InputError, match="malformed JSON"):
        ProfileStore(path).names()


def test_needs_choices_only_for_foreign_csv(tmp_path) -> None:
    export = write_german_export(tmp_path / "a.csv", read_imported(RECORD))
    assert needs_import_choices(export)
    assert not needs_import_choices(RECORD)
    assert not needs_import_choices(tmp_path / "r.h5")


def test_preview_reads_only_the_head(tmp_path) -> None:
    # A broken row far down the file does not disturb the preview of its first rows.
    export = write_german_export(tmp_path / "a.csv", read_imported(RECORD))
    with open(export, "ab") as handle:
        handle.write(b"kaputt;;\r\n")
    options = CsvImportOptions(encoding="latin-1", skip_rows=2)
    head = preview(export, options, n_rows=5, max_bytes=4096)
    assert head.problems == [] and len(head.rows) == 5
    assert head.rows[0] == ["0", "-180,0049", "-0,0184", "1,323744"]
