"""RPC III reading of real files, drive writing, and rpc3-file as independent reader."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from hrt_gui.errors import InputError, UnsafeDriveError
from hrt_gui.io.csv_records import drive_to_csv_text, read_drive_csv
from hrt_gui.io.drives import drive_header, read_drive
from hrt_gui.io.rpc3 import (
    DEFAULT_INT_FULL_SCALE,
    build_header,
    parse_rpc3,
    read_rpc3,
    rpc3_bytes,
)
from hrt_gui.learning.safety.checks import DriveLimits
from hrt_gui.learning.safety.gate import write_checked_drive
from hrt_gui.record import DriveSignal
from tests.io.conftest import make_drive

LSB_10V = 10.0 / DEFAULT_INT_FULL_SCALE


def set_value(data: bytes, key: str, value: str) -> bytes:
    """Replace the value of header keyword ``key`` (records are 128-byte aligned)."""
    out = bytearray(data)
    for start in range(0, len(out), 128):
        if out[start : start + 32].rstrip(b"\x00 ") == key.encode():
            out[start + 32 : start + 128] = value.encode("latin-1").ljust(96, b"\x00")[:96]
            return bytes(out)
    raise KeyError(key)


def write_drive(path, drive, *, full_scale_V=10.0, overwrite=False, **options):
    """Write a first drive (no previous drive, no window) through the writing gate."""
    limits = DriveLimits(full_scale_V=full_scale_V)
    return write_checked_drive(path, drive, None, None, limits, overwrite=overwrite, **options)


def _rpc3_package():
    """The rpc3-file package with its progress bars off (a module global of rpc3.rpc3)."""
    rpc3 = pytest.importorskip("rpc3")
    __import__("rpc3.rpc3")
    rpc3.rpc3.progressbar = False
    return rpc3


def _rpc3_file_read(path):
    """Read with the independent rpc3-file package (quiet, its warnings tolerated)."""
    rpc3 = _rpc3_package()
    with warnings.catch_warnings():
        # It warns about a partly filled last group, which is legal RPC III.
        warnings.simplefilter("ignore")
        channels, params = rpc3.read(str(path))
    return channels, params


# Values from shared/reference/rpc3/README.md (files written by nCode).
def test_reference_test1(rpc3_reference) -> None:
    parsed = read_rpc3(rpc3_reference / "test1.rsp")
    assert len(parsed.channels) == 5
    assert parsed.dt_s == pytest.approx(0.004)
    assert parsed.frames == 2
    assert parsed.n_samples == 2048
    assert "DATA_TYPE" not in parsed.header and parsed.data_type == "SHORT_INTEGER"
    force, acc = parsed.channels[0], parsed.channels[1]
    assert (force.name, force.units) == ("FDO_54xLoc_sh", "N")
    assert force.values.max() == pytest.approx(241.960, abs=5e-4)
    assert int(force.values.argmax()) == 530
    assert force.values.min() == pytest.approx(-220.723, abs=5e-4)
    assert int(force.values.argmin()) == 1962
    assert (acc.name, acc.units) == ("ACC_76zGlob", "m/s^2")
    assert acc.values.max() == pytest.approx(115.302, abs=5e-4)
    assert int(acc.values.argmax()) == 438
    assert acc.values.min() == pytest.approx(88.133, abs=5e-4)
    assert int(acc.values.argmin()) == 169


def test_reference_belgium_partial_last_group(rpc3_reference) -> None:
    parsed = read_rpc3(rpc3_reference / "acc_belgium_road_half_20kph.rsp")
    assert len(parsed.channels) == 6
    assert all(c.units == "g" for c in parsed.channels)
    # DELTA_T is written with a three-digit exponent: 3.906250E-003.
    assert parsed.header["DELTA_T"] == "3.906250E-003"
    assert parsed.dt_s == 0.00390625
    assert parsed.frames == 75 and parsed.header["PTS_PER_GROUP"] == "2048"
    assert parsed.n_samples == 76_800
    assert "last group partly filled" in parsed.warnings
    first = parsed.channels[0].values
    assert first.max() == pytest.approx(13.8109, abs=5e-5)
    assert int(first.argmax()) == 58656
    assert first.min() == pytest.approx(-12.2977, abs=5e-5)
    assert int(first.argmin()) == 58669


def test_reference_agrees_with_rpc3_file(rpc3_reference) -> None:
    ours = read_rpc3(rpc3_reference / "test1.rsp")
    theirs, _ = _rpc3_file_read(rpc3_reference / "test1.rsp")
    for mine, other in zip(ours.channels, theirs, strict=True):
        assert mine.name == other.name
        # rpc3-file returns float32; agreement to float32 precision.
        np.testing.assert_allclose(mine.values, other.data, rtol=1e-6, atol=1e-4)


def test_short_last_group_and_padded_header() -> None:
    # A file whose last group stops after the valid points of the last channel, header
    # values padded with spaces instead of NULs, no DATA_TYPE.
    header = build_header(2, 1e-3, descriptors=["a", "b"], units=["V", "mm"], scales=[0.01, 0.02])
    del header["DATA_TYPE"]
    data = rpc3_bytes(header, [np.full(1500, 1.0), np.full(1500, -2.0)])
    parsed = parse_rpc3(data)
    frames = int(parsed.header["FRAMES"])
    # Cut the padding of the last channel in the last group.
    blocks = int(parsed.header["NUM_HEADER_BLOCKS"])
    needed = 512 * blocks + 2 * (2048 + frames * 1024 - 0)
    padded = bytearray(data[:needed])
    text = padded[: 512 * blocks].replace(b"\x00", b" ")
    padded[: 512 * blocks] = text
    short = parse_rpc3(bytes(padded))
    np.testing.assert_allclose(short.channels[0].values, 1.0)
    np.testing.assert_allclose(short.channels[1].values, -2.0)
    assert short.n_samples == 1500


def test_a_scale_that_overflows_the_counts_is_refused_naming_its_keyword() -> None:
    """Found by the header fuzz test (a SCALE of 6e304). Closed form: the counts of ±3 V at
    0.01 V per count reach 300, and 300 × 1e306 is beyond float64's 1.8e308."""
    header = build_header(1, 1e-3, descriptors=["a"], units=["V"], scales=[0.01])
    data = set_value(rpc3_bytes(header, [np.linspace(-3, 3, 100)]), "SCALE.CHAN_1", "1e306")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning on the way to the message
        with pytest.raises(InputError, match=r"scale 1e\+306 makes a value overflow") as info:
            parse_rpc3(bytes(data), "huge.rsp")
    assert "SCALE.CHAN_1" in str(info.value) and "huge.rsp" in str(info.value)


def test_declared_size_beyond_file_is_refused_before_allocation() -> None:
    header = build_header(1, 1e-3, descriptors=["a"], units=["V"], scales=[0.01])
    data = set_value(rpc3_bytes(header, [np.zeros(100)]), "FRAMES", "1000000000000")
    with pytest.raises(InputError, match=r"declares .* data bytes"):
        parse_rpc3(bytes(data), "big.rsp")


@pytest.mark.parametrize("dt", [1e-4, 2e-4, 1e-5])
def test_drive_read_back_by_rpc3_file_within_one_lsb(tmp_path, dt) -> None:
    drive = make_drive(rate_Hz=1 / dt)
    (tmp_path / "d.csv").write_text(drive_to_csv_text(drive))
    csv_drive = read_drive_csv(tmp_path / "d.csv")
    write_drive(tmp_path / "d.drv", drive)
    theirs, params = _rpc3_file_read(tmp_path / "d.drv")
    assert params["TIME_TYPE"] == "DRIVE"
    assert theirs[0].dt == pytest.approx(dt, rel=1e-6)
    assert theirs[0].data.size == csv_drive.n_samples
    assert np.max(np.abs(theirs[0].data - csv_drive.drive_V)) <= LSB_10V
    ours = read_drive(tmp_path / "d.drv")
    assert np.max(np.abs(ours.drive_V - csv_drive.drive_V)) <= 0.5 * LSB_10V * (1 + 1e-9)
    assert ours.dt_s == pytest.approx(dt, rel=1e-9)


def test_rpc3_file_own_1e5_file_is_read_here(tmp_path) -> None:
    # rpc3-file writes DELTA_T with str(): "1e-05" has no '.', so its own reader keeps
    # it as text and fails. This reader parses it.
    rpc3 = _rpc3_package()
    values = np.sin(np.arange(300) * 0.1)
    rpc3.write(str(tmp_path / "own.rsp"), [rpc3.Channel("a", "V", 1e-5, values)])
    parsed = read_rpc3(tmp_path / "own.rsp")
    assert parsed.header["DELTA_T"] == "1e-05"
    assert parsed.dt_s == 1e-5
    np.testing.assert_allclose(parsed.channels[0].values, values, atol=1.0 / 32752)


def test_drive_header_fields_and_delta_t_format(tmp_path) -> None:
    drive = make_drive(rate_Hz=5000.0)
    write_drive(tmp_path / "d.drv", drive, full_scale_V=8.0)
    header = read_rpc3(tmp_path / "d.drv").header
    assert header["DELTA_T"] == "2.000000E-04"
    assert header["TIME_TYPE"] == "DRIVE"
    assert header["DATA_TYPE"] == "SHORT_INTEGER"
    assert float(header["SCALE.CHAN_1"]) == pytest.approx(8.0 / 32752)
    assert (header["DESC.CHAN_1"], header["UNITS.CHAN_1"]) == ("drive", "V")
    assert list(header)[:3] == ["FORMAT", "NUM_HEADER_BLOCKS", "NUM_PARAMS"]


def test_template_keeps_header_fixed_and_vendor_keys(tmp_path) -> None:
    first = make_drive(peak_V=2.0)
    header = drive_header(first, full_scale_V=10.0, descriptor="Servo cmd", units="V")
    header["MTS_VENDOR_SETTING"] = "keep me 42"
    header["PTS_PER_GROUP"] = "1024"
    header["PTS_PER_FRAME"] = "512"
    (tmp_path / "it0.drv").write_bytes(rpc3_bytes(header, [first.drive_V]))
    second = DriveSignal(first.time_s[:2500], 0.9 * np.sin(first.time_s[:2500] * 300) * 9.0)
    write_drive(tmp_path / "it1.drv", second, template=tmp_path / "it0.drv")
    old = read_rpc3(tmp_path / "it0.drv").header
    new = read_rpc3(tmp_path / "it1.drv").header
    fixed = ["CHANNELS", "PTS_PER_GROUP", "PTS_PER_FRAME", "DELTA_T", "SCALE.CHAN_1",
             "DESC.CHAN_1", "UNITS.CHAN_1", "MAP.CHAN_1", "UPPER_LIMIT.CHAN_1",
             "LOWER_LIMIT.CHAN_1", "MTS_VENDOR_SETTING", "DATA_TYPE"]  # fmt: skip
    for key in fixed:
        assert new[key] == old[key], key
    assert new["TIME_TYPE"] == "DRIVE"
    assert new["SAMPLES"] == "2500"
    back = read_drive(tmp_path / "it1.drv")
    assert np.max(np.abs(back.drive_V - second.drive_V)) <= 0.5 * LSB_10V * (1 + 1e-9)


def test_template_mismatch_and_beyond_full_scale(tmp_path) -> None:
    drive = make_drive()
    write_drive(tmp_path / "t.drv", drive)
    other_rate = make_drive(rate_Hz=2e4)
    with pytest.raises(InputError, match="differs from the template"):
        write_drive(tmp_path / "x.drv", other_rate, template=tmp_path / "t.drv")
    too_big = DriveSignal(drive.time_s, drive.drive_V * 4.0)  # 12 V > 10 V full scale
    with pytest.raises(UnsafeDriveError, match="exceeds full scale"):
        write_drive(tmp_path / "y.drv", too_big)
    assert not (tmp_path / "y.drv").exists()


def test_template_with_several_channels_is_refused(rpc3_reference, tmp_path) -> None:
    with pytest.raises(InputError, match="5 channels"):
        write_drive(
            tmp_path / "x.drv", make_drive(rate_Hz=250.0), template=rpc3_reference / "test1.rsp"
        )


def test_float32_option(tmp_path) -> None:
    drive = make_drive()
    write_drive(tmp_path / "f.drv", drive, float32=True)
    parsed = read_rpc3(tmp_path / "f.drv")
    assert parsed.data_type == "FLOATING_POINT"
    np.testing.assert_array_equal(parsed.channels[0].values, drive.drive_V.astype(np.float32))
    theirs, _ = _rpc3_file_read(tmp_path / "f.drv")
    np.testing.assert_array_equal(theirs[0].data, drive.drive_V.astype(np.float32))


def test_existing_drive_not_overwritten_without_overwrite(tmp_path) -> None:
    for name in ("d.drv", "d.csv"):
        path = tmp_path / name
        write_drive(path, make_drive())
        before = path.read_bytes()
        with pytest.raises(InputError, match="--force"):
            write_drive(path, make_drive(peak_V=1.0))
        assert path.read_bytes() == before
        write_drive(path, make_drive(peak_V=1.0), overwrite=True)
        assert path.read_bytes() != before


def test_multichannel_drive_needs_channel(rpc3_reference) -> None:
    with pytest.raises(InputError, match="say which one"):
        read_drive(rpc3_reference / "test1.rsp")
    with pytest.raises(InputError, match="must be in V or mV"):
        read_drive(rpc3_reference / "test1.rsp", channel=1)


def test_rewrite_keeps_unknown_vendor_keys(rpc3_reference) -> None:
    original = read_rpc3(rpc3_reference / "test1.rsp")
    data = rpc3_bytes(original.header, [c.values for c in original.channels])
    again = parse_rpc3(data, "rewritten.rsp")
    for key in ("NCODE_STAT1_CHAN_1", "NCODE_STAT2_CHAN_5", "NCODE_STAT_DATE", "OPERATION"):
        assert again.header[key] == original.header[key]
    for old, new in zip(original.channels, again.channels, strict=True):
        assert (new.name, new.units, new.scale) == (old.name, old.units, old.scale)
        # Same scale, values already on the grid: identical to rounding error.
        np.testing.assert_allclose(new.values, old.values, atol=1e-9 * abs(old.scale) * 32767)
