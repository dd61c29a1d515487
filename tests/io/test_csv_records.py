"""The project's record and drive CSV forms."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.io.csv_records import (
    drive_to_csv_text,
    read_drive_csv,
    read_record_csv,
    write_record_csv,
)
from hrt_gui.record import DriveSignal, Record


def _record() -> Record:
    t = np.arange(50) / 1e4
    return Record(
        t, np.sin(t), t * 2, np.cos(t) * 1e3, velocity_m_s=np.full(50, 2.0), metadata={"seed": "3"}
    )


def test_round_trip_is_exact(tmp_path) -> None:
    record = _record()
    write_record_csv(tmp_path / "r.csv", record)
    back = read_record_csv(tmp_path / "r.csv")
    for name, values in record.channels().items():
        np.testing.assert_array_equal(back.channels()[name], values)
    assert back.metadata == {"seed": "3"}
    drive = DriveSignal.uniform(np.linspace(0, 1, 7), 1e4)
    (tmp_path / "d.csv").write_text(drive_to_csv_text(drive))
    np.testing.assert_array_equal(read_drive_csv(tmp_path / "d.csv").drive_V, drive.drive_V)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("time_s,drive_V,position_m\n0,0,0\n1,0,0\n", "column 'force_N' is missing"),
        ("time_s,drive_V,position_m,force_N\n0,0,0,0\n1,x,0,0\n", "line 3, column 'drive_V'"),
        ("time_s,drive_V,position_m,force_N\n0,0,0,0\n1,nan,0,0\n", "not finite"),
        ("time_s,drive_V,position_m,force_N\n0,0,0,0\n1,0,0,0\n3,0,0,0\n", "not uniformly sampled"),
        ("time_s,drive_V,position_m,force_N\n0,0,0,0\n1,0,0\n", "line 3"),
        ("", "no header row"),
    ],
)
def test_bad_files_name_file_and_place(tmp_path, text, fragment) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=r"bad\.csv") as info:
        read_record_csv(path)
    assert fragment in str(info.value)
