"""The streamed CSV reader gives what reading the whole text gave, chunk by chunk.

The reference is the whole-text reader the project used before streaming: split the
text into lines, ``float()`` every cell (kept here verbatim as ``_whole_text_reader``).
Small chunks put chunk boundaries inside lines, inside numbers and between a line and
its line end, which is where a streamed reader could go wrong.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import hrt_gui.io.csv_records as csv_records
from hrt_gui.errors import InputError
from hrt_gui.io.csv_records import read_csv_columns, read_record_csv, write_record_csv
from hrt_gui.record import Record


def _whole_text_reader(text: str) -> tuple[list[str], np.ndarray, dict[str, str], int]:
    """The former reader: whole text, one ``float()`` per cell."""
    metadata: dict[str, str] = {}
    lines = text.splitlines()
    header = next(
        i for i, line in enumerate(lines) if line.strip() and not line.strip().startswith("#")
    )
    for line in lines[:header]:
        key, sep, value = line.strip()[1:].partition(":")
        if sep:
            metadata[key.strip()] = value.strip()
    names = [name.strip() for name in lines[header].split(",")]
    rows = []
    for line in lines[header + 1 :]:
        line = line.strip()
        if line and not line.startswith("#"):
            rows.append([float(cell) for cell in line.split(",")])
    return names, np.asarray(rows, dtype=np.float64), metadata, header + 1


@pytest.fixture(params=[97, 4096, csv_records.CHUNK_CHARS])
def chunk(request, monkeypatch) -> int:
    monkeypatch.setattr(csv_records, "CHUNK_CHARS", request.param)
    return request.param


def _record(n: int = 3000) -> Record:
    rng = np.random.default_rng(7)
    t = np.arange(n) / 10_000.0
    return Record(
        t,
        rng.normal(size=n),
        np.cumsum(rng.normal(scale=1e-5, size=n)),
        rng.normal(scale=1e4, size=n),
        velocity_m_s=rng.normal(size=n),
        metadata={"target_velocity_m_s": "5", "note": "streamed"},
    )


def test_record_file_reads_bit_identical_to_the_whole_text_reader(tmp_path, chunk) -> None:
    path = tmp_path / "r.csv"
    record = _record()
    write_record_csv(path, record)
    names, data, metadata, header = read_csv_columns(path)
    ref_names, ref_data, ref_metadata, ref_header = _whole_text_reader(path.read_text())
    assert names == ref_names and metadata == ref_metadata and header == ref_header
    assert data.shape == ref_data.shape == (3000, 5)
    assert np.array_equal(data, ref_data)
    # and both equal what was written (the shortest repr round-trips exactly)
    read = read_record_csv(path)
    assert np.array_equal(read.time_s, record.time_s)
    assert np.array_equal(read.force_N, record.force_N)
    assert read.metadata == record.metadata


def test_irregular_layout_reads_as_the_whole_text_reader(tmp_path, chunk) -> None:
    # BOM, CRLF line ends, blank and comment lines among the data, spaces around cells,
    # a value numpy's parser refuses but float() accepts, no final line end.
    rows = [f" {i * 1e-4:.6g} , {math.sin(i):.17g},{i * 1e-3!r},{i}" for i in range(400)]
    rows[5] = "0.0005,1_000,0.005,5"
    rows[200:200] = ["", "# a comment between the rows", "   "]
    text = "\ufeff# rate: 10 kHz\r\ntime_s, drive_V,position_m,force_N\r\n" + "\r\n".join(rows)
    path = tmp_path / "odd.csv"
    path.write_bytes(text.encode("utf-8"))
    names, data, metadata, header = read_csv_columns(path)
    ref = _whole_text_reader(text.removeprefix("\ufeff"))
    assert (names, metadata, header) == (ref[0], ref[2], ref[3])
    assert np.array_equal(data, ref[1])
    assert data[5, 1] == 1000.0


@pytest.mark.parametrize(
    ("bad_line", "message"),
    [
        ("0.1,0,x,0", "line 2503, column 'position_m': 'x' is not a number"),
        ("0.1,0,0", "line 2503: has 3 fields, header has 4"),
        ("0.1,0,nan,0", "line 2503, column 'position_m': value is not finite"),
    ],
)
def test_errors_name_the_same_line_as_before(tmp_path, chunk, bad_line, message) -> None:
    lines = ["# kind: test", "time_s,drive_V,position_m,force_N"]
    lines += [f"{i * 1e-4!r},0,0,0" for i in range(4000)]
    lines[2502] = bad_line  # line 2503 of the file
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as info:
        read_csv_columns(path)
    assert str(info.value) == f"{path}, {message}"


def test_text_and_file_readers_agree(tmp_path) -> None:
    path = tmp_path / "r.csv"
    write_record_csv(path, _record(500))
    text_result = csv_records.parse_csv_columns(path.read_text(), path)
    file_result = read_csv_columns(path)
    assert text_result[0] == file_result[0]
    assert np.array_equal(text_result[1], file_result[1])


def test_invalid_utf8_deep_in_the_file_is_one_error(tmp_path, chunk) -> None:
    path = tmp_path / "latin.csv"
    body = "".join(f"{i},0,0,0\n" for i in range(3000))
    path.write_bytes(b"time_s,drive_V,position_m,force_N\n" + body.encode() + b"\xe9,0,0,0\n")
    with pytest.raises(InputError, match="not UTF-8 text"):
        read_csv_columns(path)
