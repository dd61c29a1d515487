"""General CSV import: layouts, units, mapping, flips, encodings, preview."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.io.csv_import import CsvImportOptions, import_csv, parse_csv_text, preview


def _write(tmp_path, text: str, encoding: str = "utf-8", name: str = "in.csv"):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    return path


GERMAN = """Prüfmaschine XYZ, Export
# operator: Jürgen
Zeit;Weg;Kraft;Sollwert;Geschw
ms;mm;kN;mV;mm/s
0,0;1,5;0,1;100;4000
0,1;1,6;0,2;110;4000
0,2;1,7;0,3;120;4000
"""


def test_semicolon_decimal_comma_units_row_and_mapping(tmp_path) -> None:
    path = _write(tmp_path, GERMAN, "latin-1")
    options = CsvImportOptions(
        skip_rows=1,
        encoding="latin-1",
        columns={"time_s": "Zeit", "position_m": "Weg", "force_N": "Kraft", "drive_V": "Sollwert",
                 "velocity_m_s": "Geschw"},
        flip=("force_N",),
    )  # fmt: skip
    record = import_csv(path, options)
    # Conversions by hand: 0.1 ms = 1e-4 s, 1.5 mm = 1.5e-3 m, 0.1 kN = 100 N, 100 mV = 0.1 V.
    np.testing.assert_allclose(record.time_s, [0.0, 1e-4, 2e-4])
    np.testing.assert_allclose(record.position_m, [1.5e-3, 1.6e-3, 1.7e-3])
    np.testing.assert_allclose(record.force_N, [-100.0, -200.0, -300.0])
    np.testing.assert_allclose(record.drive_V, [0.1, 0.11, 0.12])
    np.testing.assert_allclose(record.velocity_m_s, 4.0)
    assert record.metadata == {"operator": "Jürgen"}


def test_wrong_encoding_is_one_typed_error(tmp_path) -> None:
    path = _write(tmp_path, GERMAN, "latin-1")
    with pytest.raises(InputError, match="not utf-8 text") as info:
        import_csv(path, CsvImportOptions(skip_rows=1))
    assert str(path) in str(info.value)


def test_units_in_names_tab_delimiter_and_auto_mapping(tmp_path) -> None:
    text = "time [ms]\tcommand [V]\tstroke [mm]\tload [kN]\n0\t1\t2\t3\n0.5\t1\t2.5\t4\n"
    record = import_csv(_write(tmp_path, text))
    np.testing.assert_allclose(record.time_s, [0.0, 5e-4])
    np.testing.assert_allclose(record.position_m, [2e-3, 2.5e-3])
    np.testing.assert_allclose(record.force_N, [3e3, 4e3])


def test_sample_rate_instead_of_time_and_index_mapping() -> None:
    text = "a,b,c\n1,2,3\n4,5,6\n7,8,9\n"
    options = CsvImportOptions(
        columns={"drive_V": 0, "position_m": 1, "force_N": 2},
        units={"b": "cm"},
        sample_rate_Hz=2000.0,
    )
    record = parse_csv_text(text, options)
    np.testing.assert_allclose(record.time_s, [0.0, 5e-4, 1e-3])
    np.testing.assert_allclose(record.position_m, [0.02, 0.05, 0.08])


@pytest.mark.parametrize(
    ("text", "options", "fragment"),
    [
        ("t,drive,disp,load\n0,1,2,3\n1,1,2\n", {}, "has 3 fields"),
        ("t,drive,disp,load\n0,1,2,3\n1,1,x,3\n", {}, "'x' is not a number"),
        ("t,drive,disp,load\n0,1,2,3\n1,1,inf,3\n", {}, "not finite"),
        ("t,drive,disp,load\n0,1,2,3\n2,1,2,3\n1,1,2,3\n", {}, "does not increase"),
        ("t,drive,disp,load\n0,1,2,3\n1,1,2,3\n3,1,2,3\n", {}, "not uniformly sampled"),
        ("t,drive,load\n0,1,3\n1,1,3\n", {}, "no column for position_m"),
        ("t,drive,disp,load\n0,1,2,3\n1,1,2,3\n", {"units": {"load": "furlong"}}, "unknown unit"),
        ("t,drive,disp,load\n0,1,2,3\n1,1,2,3\n", {"units": {"load": "mm"}}, "needs N"),
        (
            "t,drive,disp,load\n0,1,2,3\n1,1,2,3\n",
            {"columns": {"force_N": "nope"}},
            "no column named",
        ),
        ("t,t,disp,load\n0,1,2,3\n1,1,2,3\n", {}, "repeated name"),
        ("drive,disp,load\n1,2,3\n1,2,3\n", {}, "no time column"),
    ],
)
def test_bad_csv_names_reason(text, options, fragment) -> None:
    with pytest.raises(InputError, match=fragment) as info:
        parse_csv_text(text, CsvImportOptions(**options), "bad.csv")
    assert "bad.csv" in str(info.value)


def test_bad_options_are_typed_errors() -> None:
    with pytest.raises(InputError):
        CsvImportOptions(delimiter="|")
    with pytest.raises(InputError):
        CsvImportOptions(delimiter=",", decimal=",")


def test_preview_shows_layout_and_problems(tmp_path) -> None:
    path = _write(tmp_path, GERMAN, "latin-1")
    table = preview(path, CsvImportOptions(skip_rows=1, encoding="latin-1"), n_rows=2)
    assert table.names == ["Zeit", "Weg", "Kraft", "Sollwert", "Geschw"]
    assert table.units == ["ms", "mm", "kN", "mV", "mm/s"]
    assert table.delimiter == ";" and table.decimal == ","
    assert table.rows == [
        ["0,0", "1,5", "0,1", "100", "4000"],
        ["0,1", "1,6", "0,2", "110", "4000"],
    ]
    assert table.mapping["time_s"] == "Zeit" and table.mapping["force_N"] == "Kraft"
    # German controller names are recognised (mapping.ALIASES); "Geschw" is not.
    assert table.mapping["drive_V"] == "Sollwert" and table.mapping["position_m"] == "Weg"
    assert "velocity_m_s" not in table.mapping and table.problems == []
    without = _write(tmp_path, GERMAN.replace(";Sollwert", ";Ventil_B").replace(";mV", ";V"))
    problems = preview(without, CsvImportOptions(skip_rows=1), n_rows=2).problems
    assert "no column mapped to drive_V" in problems
