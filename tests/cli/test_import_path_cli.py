"""Every record-reading command reads a controller export the same way: profile or options.

The files are German latin-1 exports (``tests/io/german_export.py``) of the bundled
sample runs; the profile is stored as the GUI's *Save as profile* stores it
(:class:`hrt_gui.io.import_options.ProfileStore`).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.io.csv_import import CsvImportOptions
from hrt_gui.io.csv_records import read_drive_csv
from hrt_gui.io.import_options import ImportOptions, ImportProfile, ProfileStore, read_imported
from hrt_gui.io.model_file import read_model
from hrt_gui.io.records import read_record
from tests.conftest import REPO_ROOT
from tests.io.german_export import HEADER, write_german_export

SAMPLES = REPO_ROOT / "sample_data"
RECORD = SAMPLES / "table1" / "initial_2.5m_s_50kN.csv"
MODEL = REPO_ROOT / "hrt_gui" / "data" / "demo_model.json"
PROFILE = "Prüfstand HRT-100"
#: The same choices as command-line options (what the profile stores).
EXPLICIT = ["--encoding", "latin-1", "--skip-rows", "2", "--delimiter", "semicolon",
            "--decimal", ",", "--units-row", "--flip", "force_N",
            "--map", "time_s=Zeit", "--map", "position_m=Weg", "--map", "force_N=Kraft",
            "--map", "drive_V=Sollwert"]  # fmt: skip


@pytest.fixture
def export(tmp_path, monkeypatch):
    """The 50 kHz export of the sample run, with the profile stored in the user's file."""
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    options = ImportOptions(CsvImportOptions(encoding="latin-1", skip_rows=2, flip=("force_N",)))
    ProfileStore().save(ImportProfile(PROFILE, options, tuple(HEADER.split(";"))))
    return write_german_export(tmp_path / "versuch_1.csv", read_record(RECORD))


def _json(capsys) -> dict:
    return json.loads(capsys.readouterr().out)


def test_metrics_with_profile_options_and_without(export, capsys) -> None:
    base = ["metrics", "--record", str(export), "--velocity", "2.5", "--json"]
    assert main([*base, "--import-profile", PROFILE]) == 0
    by_profile = _json(capsys)
    assert main([*base, *EXPLICIT]) == 0
    assert _json(capsys) == {**by_profile}
    assert by_profile["metric"] == "(eq. 35, 500 Hz)"
    # The same run as the project's own 10 kHz file: the 50 kHz resampling moves the
    # 500 Hz velocity slightly (measured 1.3433 vs 1.3414 m/s), nothing more.
    assert main(["metrics", "--record", str(RECORD), "--velocity", "2.5", "--json"]) == 0
    original = _json(capsys)
    assert by_profile["test"]["e_max_m_s"] == pytest.approx(original["test"]["e_max_m_s"], rel=5e-3)
    # Without the options: one line naming the file and what to give.
    assert main(base[:-1]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "versuch_1.csv" in err and "--encoding" in err


def test_unknown_profile_names_the_known_ones(export, capsys) -> None:
    args = ["metrics", "--record", str(export), "--velocity", "2.5", "--import-profile", "MTS"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "no import profile named 'MTS'" in err and PROFILE in err


def test_convert_with_profile_equals_explicit_options(export, tmp_path, capsys) -> None:
    out = [tmp_path / "a.h5", tmp_path / "b.h5"]
    assert main(["convert", str(export), "-o", str(out[0]), "--import-profile", PROFILE]) == 0
    assert main(["convert", str(export), "-o", str(out[1]), *EXPLICIT]) == 0
    a, b = (read_record(p) for p in out)
    for name, values in a.channels().items():
        np.testing.assert_array_equal(values, b.channels()[name])
    original = read_record(RECORD)
    assert a.sample_rate_Hz == pytest.approx(50_000.0)
    np.testing.assert_allclose(a.force_N[::5], original.force_N, rtol=1e-8, atol=1e-6)
    assert "50000 Hz" in capsys.readouterr().out


def test_iterate_and_warm_start_read_the_export(export, tmp_path, capsys) -> None:
    drives = {}
    for label, extra in (("profile", ["--import-profile", PROFILE]), ("explicit", EXPLICIT)):
        out = tmp_path / f"next_{label}.csv"
        args = ["iterate", "--model", str(MODEL), "--drive", str(RECORD), "--record",
                str(export), "--velocity", "2.5", "-o", str(out), "--json", *extra]  # fmt: skip
        assert main(args) == 0
        summary = _json(capsys)
        assert summary["drive_record_check"]["status"] == "ok"
        assert summary["record_metric"] == "eq. 35, 500 Hz"
        drives[label] = read_drive_csv(out).drive_V
        warm = tmp_path / f"warm_{label}.csv"
        args = ["warm-start", "--model", str(MODEL), "--drive", str(RECORD), "--record",
                str(export), "--velocity", "2.5", "--breaking-force", "70e3", "-o", str(warm),
                *extra]  # fmt: skip
        assert main(args) == 0
        assert "safety          safe" in capsys.readouterr().out
        drives[f"warm {label}"] = read_drive_csv(warm).drive_V
    np.testing.assert_array_equal(drives["profile"], drives["explicit"])
    np.testing.assert_array_equal(drives["warm profile"], drives["warm explicit"])
    assert np.any(drives["profile"] != read_record(RECORD).drive_V)


def test_identify_reads_exports_with_the_profile(export, tmp_path, capsys) -> None:
    folder = SAMPLES / "identification"
    exported = {}
    for path in sorted(folder.rglob("*.csv")):
        record = read_record(path)
        target = tmp_path / "export" / path.relative_to(folder)
        target.parent.mkdir(parents=True, exist_ok=True)
        exported[path] = write_german_export(target, record, rate_Hz=record.sample_rate_Hz)

    def files(sub: str) -> list[str]:
        return [str(exported[p]) for p in sorted((folder / sub).glob("*.csv"))]

    base = ["identify", "--calibration", *files("calibration"), "--shut-valve",
            str(exported[folder / "shut_valve.csv"]), "--square-wave", *files("square_wave"),
            "--specimen", *files("specimen"),
            "--specimen-velocity", "2.5", "2.5", "5", "5"]  # fmt: skip
    assert main([*base, "-o", str(tmp_path / "p.json"), "--import-profile", PROFILE]) == 0
    assert main([*base, "-o", str(tmp_path / "e.json"), *EXPLICIT]) == 0
    capsys.readouterr()
    by_profile, explicit = read_model(tmp_path / "p.json"), read_model(tmp_path / "e.json")
    assert by_profile.parameters() == explicit.parameters()
    assert 0.0 < by_profile.c1 < 1.0  # the specimen step saw the (flipped) positive force


def test_read_imported_ignores_options_of_other_formats(export, tmp_path, capsys) -> None:
    h5 = tmp_path / "r.h5"
    assert main(["convert", str(export), "-o", str(h5), *EXPLICIT]) == 0
    # hrt metrics reads the converted HDF5 file too, to the same figure as the export.
    capsys.readouterr()
    base = ["metrics", "--velocity", "2.5", "--json", "--record"]
    assert main([*base, str(h5)]) == 0
    from_h5 = json.loads(capsys.readouterr().out)
    assert main([*base, str(export), "--import-profile", PROFILE]) == 0
    assert json.loads(capsys.readouterr().out)["test"]["e_max_m_s"] == from_h5["test"]["e_max_m_s"]
    # A profile made for CSV exports reads the HDF5 file as it is (no second sign flip).
    profile = ProfileStore().get(PROFILE)
    np.testing.assert_array_equal(
        read_imported(h5, profile.options).force_N, read_record(h5).force_N
    )


def test_typed_flip_on_an_hdf5_record_is_applied_or_refused(export, tmp_path, capsys) -> None:
    h5 = tmp_path / "r.h5"
    assert main(["convert", str(export), "-o", str(h5), *EXPLICIT]) == 0
    capsys.readouterr()
    base = ["metrics", "--velocity", "2.5", "--json", "--record", str(h5)]
    # A flip alone would be ignored for an HDF5 record: one line naming the file, exit 2.
    assert main([*base, "--flip", "force_N"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "r.h5" in err and "--map force_N=force_N" in err
    # Naming the record's own channel applies it.
    assert main([*base, "--map", "force_N=force_N", "--flip", "force_N"]) == 0


def test_model_from_a_project_and_a_project_without_one(tmp_path, capsys) -> None:
    from hrt_gui.io.project import Project, save_project

    model = read_model(MODEL)
    save_project(tmp_path / "with.h5", Project(model=model))
    assert read_model(tmp_path / "with.h5").parameters() == model.parameters()
    save_project(tmp_path / "without.h5", Project())
    args = ["warm-start", "--model", str(tmp_path / "without.h5"), "--drive", str(RECORD),
            "--record", str(RECORD), "--velocity", "2.5", "--breaking-force", "70e3",
            "-o", str(tmp_path / "w.csv")]  # fmt: skip
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "without.h5" in err and "holds no model" in err
