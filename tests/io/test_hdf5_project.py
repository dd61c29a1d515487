"""HDF5 record layout (NeXus-style) and project files."""

from __future__ import annotations

import hashlib

import h5py
import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.io.hdf5 import (
    FORMAT_VERSION,
    read_record_h5,
    record_h5_bytes,
    set_text,
    write_record_h5,
)
from hrt_gui.io.project import IterationEntry, Project, load_project, save_project, sha256_file
from hrt_gui.learning.safety.checks import DriveLimits
from hrt_gui.learning.safety.gate import write_checked_drive
from hrt_gui.model.parameters import load_reference_machine
from tests.io.conftest import make_drive, make_model, make_record


def _t(value) -> str:
    """Fixed-length string attributes come back from h5py as bytes."""
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray):
        return [_t(v) for v in value]
    return value


def test_record_layout_for_generic_viewers(tmp_path) -> None:
    record = make_record()
    write_record_h5(tmp_path / "r.h5", record)
    with h5py.File(tmp_path / "r.h5", "r") as handle:
        assert handle.attrs["format_version"] == FORMAT_VERSION
        assert _t(handle.attrs["file_kind"]) == "record"
        assert _t(handle.attrs["NX_class"]) == "NXroot"
        entry = handle[_t(handle.attrs["default"])]
        assert _t(entry.attrs["NX_class"]) == "NXentry"
        data = entry[_t(entry.attrs["default"])]
        assert _t(data.attrs["NX_class"]) == "NXdata"
        assert _t(data.attrs["signal"]) in data
        assert _t(data.attrs["axes"]) == ["time_s"]
        datasets = []
        handle.visititems(lambda n, o: datasets.append(o) if isinstance(o, h5py.Dataset) else None)
        assert {d.name.rsplit("/", 1)[1] for d in datasets} == set(record.channels())
        for dataset in datasets:
            assert "units" in dataset.attrs, dataset.name
            assert dataset.chunks is not None and dataset.compression == "gzip"
        time = data["time_s"]
        assert h5py.h5ds.is_scale(time.id)
        for name in record.channels():
            if name != "time_s":
                assert data[name].dims[0][0] == time
        assert _t(data["force_N"].attrs["units"]) == "N"


def test_record_round_trip_is_exact(tmp_path) -> None:
    record = make_record()
    write_record_h5(tmp_path / "r.hdf5", record)
    back = read_record_h5(tmp_path / "r.hdf5")
    for name, values in record.channels().items():
        np.testing.assert_array_equal(back.channels()[name], values)
    assert back.metadata == record.metadata
    assert back.acceleration_m_s2 is None


def test_units_are_converted_and_checked() -> None:
    import io

    record = make_record()
    buffer = io.BytesIO(record_h5_bytes(record))
    with h5py.File(buffer, "r+") as handle:
        set_text(handle["entry/data/position_m"], "units", "mm")
    back = read_record_h5(buffer.getvalue())
    np.testing.assert_allclose(back.position_m, record.position_m * 1e-3)
    with h5py.File(buffer, "r+") as handle:
        set_text(handle["entry/data/position_m"], "units", "kN")
    with pytest.raises(InputError, match="needs m"):
        read_record_h5(buffer.getvalue())


def test_a_signalling_nan_in_a_float32_channel_is_named_by_its_sample() -> None:
    # A controller's export in single precision with a signalling NaN (bytes 01 00 80 7f):
    # the float64 cast warned; the reader names the channel and sample instead.
    import io

    record = make_record()
    buffer = io.BytesIO(record_h5_bytes(record))
    with h5py.File(buffer, "r+") as handle:
        values = np.asarray(record.force_N, dtype="<f4").copy()
        values.view("<u4")[7] = 0x7F800001
        del handle["entry/data/force_N"]
        single = handle["entry/data"].create_dataset("force_N", data=values)
        set_text(single, "units", "N")
    with pytest.raises(InputError, match="not finite") as raised:
        read_record_h5(buffer.getvalue(), source="single.h5")
    assert "sample 7" in str(raised.value)


def test_declared_shape_larger_than_file_is_refused() -> None:
    import io

    buffer = io.BytesIO(record_h5_bytes(make_record()))
    with h5py.File(buffer, "r+") as handle:
        del handle["entry/data/force_N"]
        # Chunked and empty: the file stays small while it claims 10^10 values.
        big = handle["entry/data"].create_dataset(
            "force_N", shape=(10**10,), dtype="f8", chunks=(1024,)
        )
        set_text(big, "units", "N")
    with pytest.raises(InputError, match="more than the file size justifies"):
        read_record_h5(buffer.getvalue(), source="big.h5")


def _project(tmp_path) -> Project:
    drive = make_drive()
    exported = tmp_path / "it0.drv"
    write_checked_drive(exported, drive, None, None, DriveLimits(10.0))
    entry = IterationEntry(
        0, drive, make_record(), {"method": "linear", "p": 0.7}, {"e_max_m_s": 0.5}
    )
    entry.add_export(exported)
    return Project(
        machine=load_reference_machine(),
        records={
            "calibration 1": ("calibration", make_record()),
            "shut valve": ("shut_valve", make_record(velocity=False)),
        },
        model=make_model(),
        iterations=[entry, IterationEntry(1, make_drive(peak_V=2.0))],
        settings={"target_velocity_m_s": 4.0, "window": [0.04, 0.05]},
    )


def test_project_round_trip(tmp_path) -> None:
    project = _project(tmp_path)
    save_project(tmp_path / "p.h5", project)
    back = load_project(tmp_path / "p.h5")
    assert back.machine == project.machine
    assert back.model.parameters() == project.model.parameters()
    np.testing.assert_array_equal(back.model.calibration.drive_V, project.model.calibration.drive_V)
    assert back.model.c1_by_velocity == project.model.c1_by_velocity
    assert back.model.fits == project.model.fits
    assert {k: v[0] for k, v in back.records.items()} == {
        "calibration 1": "calibration",
        "shut valve": "shut_valve",
    }
    np.testing.assert_array_equal(
        back.records["shut valve"][1].force_N, project.records["shut valve"][1].force_N
    )
    assert back.records["shut valve"][1].velocity_m_s is None
    assert [e.index for e in back.iterations] == [0, 1]
    first = back.iterations[0]
    assert (first.method, first.settings) == ("linear", {"p": 0.7})
    assert (first.e_max_m_s, first.metrics) == (0.5, {})
    np.testing.assert_array_equal(first.drive.drive_V, project.iterations[0].drive.drive_V)
    assert back.iterations[1].record is None
    assert back.settings == project.settings
    # SHA-256 cross-checked with hashlib directly.
    ((path, digest),) = first.exports.items()
    assert digest == hashlib.sha256((tmp_path / "it0.drv").read_bytes()).hexdigest()
    assert sha256_file(path) == digest


def test_project_layout_units_everywhere(tmp_path) -> None:
    save_project(tmp_path / "p.h5", _project(tmp_path))
    with h5py.File(tmp_path / "p.h5", "r") as handle:
        assert _t(handle.attrs["file_kind"]) == "project"
        assert _t(handle["machine/A1"].attrs["units"]) == "m²"
        assert _t(handle["model/omega1"].attrs["units"]) == "rad/s"
        assert "model_json" in handle["model"].attrs
        assert _t(handle["records/calibration 1"].attrs["NX_class"]) == "NXentry"
        missing = []
        handle.visititems(
            lambda n, o: (
                missing.append(n)
                if isinstance(o, h5py.Dataset) and "units" not in o.attrs
                else None
            )
        )
        assert missing == []


def test_project_record_read_by_name_and_kind_checks(tmp_path) -> None:
    save_project(tmp_path / "p.h5", _project(tmp_path))
    record = read_record_h5(tmp_path / "p.h5", name="shut valve")
    assert record.n_samples == 400
    with pytest.raises(InputError, match="name the record"):
        read_record_h5(tmp_path / "p.h5")
    write_record_h5(tmp_path / "r.h5", make_record())
    with pytest.raises(InputError, match="not a project file"):
        load_project(tmp_path / "r.h5")


def test_newer_format_version_is_refused(tmp_path) -> None:
    save_project(tmp_path / "p.h5", Project())
    with h5py.File(tmp_path / "p.h5", "r+") as handle:
        handle.attrs["format_version"] = np.int32(FORMAT_VERSION + 1)
    with pytest.raises(InputError, match="newer hrt_gui"):
        load_project(tmp_path / "p.h5")


def test_bad_project_content_is_refused_before_writing(tmp_path) -> None:
    save_project(tmp_path / "p.h5", Project(settings={"a": 1}))
    before = (tmp_path / "p.h5").read_bytes()
    with pytest.raises(InputError, match="not allowed"):
        save_project(tmp_path / "p.h5", Project(records={"a/b": ("x", make_record())}))
    with pytest.raises(InputError, match="JSON"):
        save_project(tmp_path / "p.h5", Project(settings={"bad": float("nan")}))
    assert (tmp_path / "p.h5").read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["p.h5"]  # no temp file left behind


def test_variable_length_string_attributes_are_refused() -> None:
    # Variable-length strings live in the global heap, where corruption can hang
    # libhdf5; this format writes fixed-length strings only and refuses the others.
    import io

    buffer = io.BytesIO(record_h5_bytes(make_record()))
    with h5py.File(buffer, "r+") as handle:
        handle["entry/data/force_N"].attrs["units"] = "N"  # h5py default: variable length
    with pytest.raises(InputError, match="variable-length"):
        read_record_h5(buffer.getvalue())
