"""Previews, choices and mapping of TDMS, RPC III and HDF5 record files, and ``hrt metrics``
reading them with ``--map``/``--unit``/``--flip``/``--group``/``--name``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.errors import InputError
from hrt_gui.io.channel_preview import file_choices, format_name
from hrt_gui.io.csv_import import CsvImportOptions
from hrt_gui.io.import_options import (
    ImportOptions,
    ImportProfile,
    ProfileStore,
    file_header,
    needs_import_choices,
    preview_file,
    read_imported,
)
from hrt_gui.io.project import Project, save_project
from hrt_gui.io.records import read_record
from hrt_gui.io.rpc3 import read_rpc3
from tests.conftest import REPO_ROOT

ORIGINAL = REPO_ROOT / "sample_data" / "table1" / "initial_2.5m_s_50kN.csv"
#: The German controller export's channels (TDMS group "Versuch 1") and their units.
TDMS_CHANNELS = [("Ventilspannung", "V"), ("Kolbenweg", "mm"), ("Kraftmessdose", "kN")]
TDMS_MAP = ImportOptions(
    CsvImportOptions(columns={"drive_V": "Ventilspannung", "force_N": "Kraftmessdose"}),
    group="Versuch 1",
)


def write_tdms(path: Path) -> Path:
    """A LabVIEW-style export of the sample record: a calibration group, then the test
    in kN and mm with German channel names (only ``Kolbenweg`` is a known alias)."""
    nptdms = pytest.importorskip("nptdms")
    record = read_record(ORIGINAL)
    wave = {"wf_increment": record.dt_s, "wf_start_offset": 0.0}
    values = [record.drive_V, record.position_m * 1e3, record.force_N / 1e3]
    objects = [
        nptdms.RootObject({"Titel": "Hochgeschwindigkeitsversuch"}),
        nptdms.GroupObject("Kalibrierung"),
        nptdms.ChannelObject("Kalibrierung", "Spannung", np.zeros(8), {"unit_string": "V"}),
        nptdms.GroupObject("Versuch 1"),
    ]
    for (name, unit), data in zip(TDMS_CHANNELS, values, strict=True):
        objects.append(nptdms.ChannelObject("Versuch 1", name, data, {"unit_string": unit, **wave}))
    with nptdms.TdmsWriter(str(path)) as writer:
        writer.write_segment(objects)
    return path


@pytest.fixture
def tdms_file(tmp_path: Path) -> Path:
    return write_tdms(tmp_path / "messung.tdms")


@pytest.fixture
def h5_project(tmp_path: Path) -> Path:
    record = read_record(ORIGINAL)
    path = tmp_path / "projekt.h5"
    records = {"Kalibrierfahrt": ("calibration", record), "Versuch 2": ("specimen", record)}
    save_project(path, Project(records=records))
    return path


def test_tdms_preview_shows_the_groups_channels_with_their_units(tdms_file: Path) -> None:
    assert format_name(tdms_file) == "TDMS"
    choices = file_choices(tdms_file)
    assert (choices.kind, choices.names) == ("group", ["Kalibrierung", "Versuch 1"])
    assert needs_import_choices(tdms_file)  # two groups, unknown channel names
    table = preview_file(tdms_file, ImportOptions(group="Versuch 1"), n_rows=5)
    assert list(zip(table.names, table.units, strict=True)) == TDMS_CHANNELS
    assert len(table.rows) == 5 and table.metadata["sample_rate_Hz"] == "10000"
    assert table.mapping == {"position_m": "Kolbenweg"}  # "Kolbenweg": a German alias
    assert "no column mapped to drive_V" in table.problems
    mapped = preview_file(tdms_file, TDMS_MAP, n_rows=1)
    assert mapped.mapping["force_N"] == "Kraftmessdose" and not mapped.problems


def test_tdms_import_converts_kn_and_mm_and_flips(tdms_file: Path) -> None:
    original = read_record(ORIGINAL)
    record = read_imported(tdms_file, TDMS_MAP)
    np.testing.assert_allclose(record.force_N, original.force_N, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(record.position_m, original.position_m, rtol=1e-12)
    assert record.sample_rate_Hz == pytest.approx(original.sample_rate_Hz)
    flipped = read_imported(
        tdms_file, TDMS_MAP.merged(ImportOptions(CsvImportOptions(flip=("force_N",))))
    )
    np.testing.assert_allclose(flipped.force_N, -record.force_N)
    with pytest.raises(InputError, match="no group 'Versuch 9'"):
        preview_file(tdms_file, ImportOptions(group="Versuch 9"))


# Reference values from shared/reference/rpc3/README.md (test1.rsp written by nCode).
def test_rpc3_reference_file_previews_the_header_channels_and_maps(shared_reference) -> None:
    path = shared_reference / "rpc3" / "test1.rsp"
    table = preview_file(path, n_rows=3)
    assert table.names[:2] == ["FDO_54xLoc_sh", "ACC_76zGlob"]
    assert table.units[:2] == ["N", "m/s^2"] and table.units[4] == "mm"
    assert table.metadata["sample_rate_Hz"] == "250"  # DELTA_T 0.004 s
    assert file_choices(path).kind == ""
    options = ImportOptions(
        CsvImportOptions(
            columns={"force_N": "FDO_54xLoc_sh", "position_m": "D_23magLo", "drive_V": 2},
            units={"FFG_78zGlob": "mV"},  # a unit the file does not state: overridden
        )
    )
    record = read_imported(path, options)
    assert record.force_N.size == 2048
    assert record.force_N.max() == pytest.approx(241.960, abs=5e-3)
    assert int(np.argmax(record.force_N)) == 530
    channels = read_rpc3(path).channels
    np.testing.assert_allclose(record.position_m, channels[4].values * 1e-3)
    np.testing.assert_allclose(record.drive_V, channels[2].values * 1e-3)


def test_hdf5_project_offers_its_records_and_applies_the_mapping(h5_project: Path) -> None:
    original = read_record(ORIGINAL)
    choices = file_choices(h5_project)
    assert (choices.kind, choices.names) == ("record", ["Kalibrierfahrt", "Versuch 2"])
    assert needs_import_choices(h5_project)
    table = preview_file(h5_project, ImportOptions(record_name="Versuch 2"), n_rows=2)
    assert table.names == ["time_s", "drive_V", "position_m", "force_N"]
    assert table.units == ["s", "V", "m", "N"] and not table.problems
    assert table.metadata["record"] == "Versuch 2"
    plain = read_imported(h5_project, ImportOptions(record_name="Versuch 2"))
    np.testing.assert_array_equal(plain.force_N, original.force_N)
    # The dialog always names every mapped channel: identity mapping, same record.
    identity = ImportOptions(
        CsvImportOptions(columns={c: c for c in table.mapping}), record_name="Versuch 2"
    )
    np.testing.assert_array_equal(read_imported(h5_project, identity).position_m, plain.position_m)
    scaled = ImportOptions(
        CsvImportOptions(
            columns={"position_m": "position_m"}, units={"position_m": "mm"}, flip=("force_N",)
        ),
        record_name="Versuch 2",
    )
    record = read_imported(h5_project, scaled)
    np.testing.assert_allclose(record.position_m, original.position_m * 1e-3)
    np.testing.assert_array_equal(record.force_N, -original.force_N)
    # Options made for a CSV export name its columns or leave them to detection: the
    # HDF5 record is read as it is.
    for columns in ({"force_N": "Kraft", "time_s": 0}, {}):
        for_csv = ImportOptions(
            CsvImportOptions(columns=columns, flip=("force_N",)), record_name="Versuch 2"
        )
        read = read_imported(h5_project, for_csv)
        np.testing.assert_array_equal(read.force_N, original.force_N)


def test_profiles_match_channel_files_by_their_channel_names(tdms_file, tmp_path) -> None:
    header = file_header(tdms_file, TDMS_MAP)
    assert header == tuple(name for name, _ in TDMS_CHANNELS)
    store = ProfileStore(tmp_path / "profiles.json")
    store.save(ImportProfile("LabVIEW Prüfstand", TDMS_MAP, header))
    found = store.match(tdms_file)
    assert found is not None and found.options.group == "Versuch 1"
    assert json.loads(store.path.read_text(encoding="utf-8"))["profiles"]["LabVIEW Prüfstand"][
        "options"
    ]["group"] == ("Versuch 1")


def _metrics(args: list[str], capsys) -> dict:
    assert main(["metrics", *args, "--velocity", "2.5", "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_metrics_command_reads_every_format_with_its_mapping(
    tdms_file: Path, h5_project: Path, capsys
) -> None:
    reference = _metrics(["--record", str(ORIGINAL)], capsys)
    tdms = _metrics(
        [
            "--record",
            str(tdms_file),
            "--group",
            "Versuch 1",
            "--map",
            "drive_V=Ventilspannung",
            "--map",
            "force_N=Kraftmessdose",
        ],
        capsys,
    )
    # The same test in kN and mm: the same error figures once converted to SI.
    assert tdms["test"]["e_max_m_s"] == pytest.approx(reference["test"]["e_max_m_s"], rel=1e-9)
    assert tdms["test"]["window_start_s"] == pytest.approx(reference["test"]["window_start_s"])
    h5 = _metrics(["--record", str(h5_project), "--name", "Versuch 2"], capsys)
    assert h5["test"]["e_max_m_s"] == pytest.approx(reference["test"]["e_max_m_s"], rel=1e-12)
    flip = ["--map", "force_N=force_N", "--flip", "force_N"]
    flipped = _metrics(["--record", str(h5_project), "--name", "Versuch 2", *flip], capsys)
    assert flipped["test"]["window_start_s"] != pytest.approx(reference["test"]["window_start_s"])
    assert main(["metrics", "--record", str(tdms_file), "--velocity", "2.5"]) == 2
    err = capsys.readouterr().err
    assert "no column for drive_V" in err and "Traceback" not in err
    assert "--map drive_V=COLUMN" in err  # says how to map it
