"""CSV writers put each number in its shortest round-trip form (``repr(float)``)."""

from __future__ import annotations

import numpy as np

from hrt_gui.io.atomic import atomic_write_text
from hrt_gui.io.csv_records import drive_to_csv_text, read_drive_csv, record_to_csv_text, rows_text
from hrt_gui.record import DriveSignal, Record


def _random_doubles(n: int) -> np.ndarray:
    """Doubles of every exponent and mantissa: random bit patterns, the finite ones."""
    bits = np.random.default_rng(7).integers(0, 2**64, size=n, dtype=np.uint64)
    values = bits.view(np.float64)
    return values[np.isfinite(values)]


def test_random_doubles_read_back_exactly():
    values = _random_doubles(20000)
    text = rows_text(values.reshape(-1, 1))
    cells = text.splitlines()
    assert len(cells) == values.size
    assert all(float(t) == v for t, v in zip(cells, values.tolist(), strict=True))


def test_a_decimal_step_is_written_as_typed():
    # 2e-4 is not a double; %.17g writes the double next to it as 0.00020000000000000001.
    assert rows_text(np.array([[0.0002, 0.1, 1e-5, 5.0]])) == "0.0002,0.1,1e-05,5.0\n"


def test_a_record_csv_has_no_seventeen_digit_tails():
    time_s = np.arange(5) * 1e-4
    record = Record(time_s, np.full(5, 0.1), np.zeros(5), np.full(5, 1000.0))
    lines = record_to_csv_text(record).splitlines()
    assert lines[1].split(",") == ["0.0", "0.1", "0.0", "1000.0"]
    assert lines[3].split(",")[0] == "0.0002"


def test_a_drive_written_and_read_back_is_bit_identical(tmp_path):
    values = _random_doubles(4000)
    values = values[np.abs(values) < 1e3][:500]
    drive = DriveSignal(np.arange(values.size) * 1e-4, values)
    path = tmp_path / "drive.csv"
    atomic_write_text(path, drive_to_csv_text(drive))
    back = read_drive_csv(path)
    assert np.array_equal(back.drive_V, drive.drive_V)
    assert np.array_equal(back.time_s, drive.time_s)
