"""Property-based fuzzing of every reader: malformed input gives InputError, nothing else.

Each reader gets at least 2,000 generated malformed inputs in total (``EXAMPLES`` per
test times the tests per format; the counts are asserted in ``test_examples_counted``).
Inputs are mutations of valid files (truncation, byte overwrites, header values replaced
by hostile text, structural defects written with h5py) so they reach deep into the
parsers instead of failing at the first byte.
"""

from __future__ import annotations

import io
import json
from collections import Counter

import h5py
import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from hrt_gui.errors import InputError
from hrt_gui.io.csv_import import CsvImportOptions, parse_csv_bytes
from hrt_gui.io.csv_records import parse_csv_columns
from hrt_gui.io.hdf5 import LIBVER, read_record_h5, record_h5_bytes, set_text
from hrt_gui.io.project import (
    Project,
    _write,
    from_json,
    load_project,
    model_from_dict,
    model_to_dict,
    salvage_project,
)
from hrt_gui.io.rpc3 import build_header, parse_rpc3, rpc3_bytes
from tests.io.conftest import make_model, make_record

EXAMPLES = int(__import__("os").environ.get("HRT_FUZZ_EXAMPLES", "700"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
#: The model-JSON reader has two tests, so each runs more examples.
FUZZ_MODEL = settings(FUZZ, max_examples=EXAMPLES * 11 // 7)
COUNTS: Counter[str] = Counter()


def _outcome(fmt: str, parse) -> None:
    """Run ``parse``; only success or InputError are allowed (anything else fails)."""
    COUNTS[fmt] += 1
    try:
        parse()
    except InputError as exc:
        assert exc.reason  # a reason for the operator, never empty
        COUNTS[f"{fmt} rejected"] += 1


hostile_text = st.one_of(
    st.sampled_from(
        ["", "nan", "inf", "-inf", "-1", "0", "1e400", "99999999999999999999", "1e-400", "2.5",
         "abc", "1,5", "0x10", " ", "1e-05", "4.000000E-003", "\u00e9\u00e8", "SHORT_INTEGER",
         "FLOATING_POINT", "DRIVE", "-0"]
    ),
    st.text(max_size=20),
    st.integers(-(2**40), 2**40).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
)  # fmt: skip


# ------------------------------------------------------------------------------ RPC III
_HEADER = build_header(
    2, 1e-4, descriptors=["drive", "force"], units=["V", "N"], scales=[1e-3, 1.0]
)
_RPC_INT = rpc3_bytes(_HEADER, [np.linspace(-3, 3, 700), np.linspace(0, 1000, 700)])
_RPC_FLOAT = rpc3_bytes({**_HEADER, "DATA_TYPE": "FLOATING_POINT"}, [np.linspace(-3, 3, 300)] * 2)
#: The base files by name: a failing example then prints a name, not 45 kB of bytes (whose
#: repr hypothesis refuses with a warning that hides the failure).
_RPC_BASES = {"int": _RPC_INT, "float": _RPC_FLOAT}
_KEYS = ["FORMAT", "NUM_HEADER_BLOCKS", "NUM_PARAMS", "CHANNELS", "DELTA_T", "PTS_PER_FRAME",
         "PTS_PER_GROUP", "FRAMES", "SAMPLES", "DATA_TYPE", "SCALE.CHAN_1", "SCALE.CHAN_2",
         "FILE_TYPE", "TIME_TYPE", "DESC.CHAN_1"]  # fmt: skip


def _set_record(data: bytes, key: str, key_text: bytes | None, value: bytes) -> bytes:
    out = bytearray(data)
    for start in range(0, min(len(out), 128 * 40), 128):
        if out[start : start + 32].rstrip(b"\x00 ") == key.encode():
            if key_text is not None:
                out[start : start + 32] = key_text.ljust(32, b"\x00")[:32]
            out[start + 32 : start + 128] = value.ljust(96, b"\x00")[:96]
            break
    return bytes(out)


@FUZZ
@given(
    base=st.sampled_from(sorted(_RPC_BASES)),
    key=st.sampled_from(_KEYS),
    value=hostile_text,
    rename=st.booleans(),
    cut=st.integers(0, 20_000),
)
def test_rpc3_hostile_header_values(base, key, value, rename, cut) -> None:
    data = _set_record(
        _RPC_BASES[base],
        key,
        b"X" + key.encode() if rename else None,
        value.encode("utf-8", "replace"),
    )
    if cut < len(data) and cut % 3 == 0:
        data = data[:cut]
    _outcome("rpc3", lambda: _check_rpc(data))


def _check_rpc(data: bytes) -> None:
    parsed = parse_rpc3(data, "fuzz.rsp")
    assert all(np.all(np.isfinite(c.values)) for c in parsed.channels)
    assert len({c.values.size for c in parsed.channels}) == 1


@FUZZ
@given(
    base=st.sampled_from(sorted(_RPC_BASES)),
    edits=st.lists(st.tuples(st.integers(0, 8000), st.binary(min_size=1, max_size=8)), max_size=6),
    cut=st.one_of(st.none(), st.integers(0, 8000)),
)
# A signalling NaN in a float channel (found by this test): it warned in the float64 cast.
@example(base="float", edits=[(5097, b"\x00\x80\x7f")], cut=None)
def test_rpc3_byte_mutations_and_truncation(base, edits, cut) -> None:
    data = bytearray(_RPC_BASES[base])
    for offset, chunk in edits:
        if offset < len(data):
            data[offset : offset + len(chunk)] = chunk
    if cut is not None:
        data = data[:cut]
    _outcome("rpc3", lambda: _check_rpc(bytes(data)))


@FUZZ
@given(st.binary(max_size=3000))
def test_rpc3_random_bytes(data) -> None:
    _outcome("rpc3", lambda: _check_rpc(b"FORMAT".ljust(32, b"\x00") + data))


# ---------------------------------------------------------------------------------- CSV
_CSV_CORE = "# seed: 1\ntime_s,drive_V,position_m,force_N\n" + "".join(
    f"{i * 1e-4:.4f},{np.sin(i):.3f},{i * 1e-3:.3f},{i * 10.0}\n" for i in range(12)
)
_CSV_GERMAN = "Zeit;Soll;Weg;Kraft\nms;V;mm;kN\n" + "".join(
    f"{i * 0.1:.1f};{np.cos(i):.3f};{i * 0.5:.1f};{i}\n".replace(".", ",") for i in range(12)
)
cell = st.one_of(hostile_text, st.sampled_from(["", '"', '"1"', "1;2", "\t", "#", "1e5", "--1"]))


@FUZZ
@given(
    base=st.sampled_from([_CSV_CORE, _CSV_GERMAN]),
    line=st.integers(0, 15),
    column=st.integers(0, 4),
    value=cell,
    drop=st.booleans(),
    swap=st.booleans(),
)
def test_csv_cell_mutations(base, line, column, value, drop, swap) -> None:
    lines = base.splitlines()
    index = line % len(lines)
    delimiter = ";" if ";" in lines[-1] else ","
    cells = lines[index].split(delimiter)
    cells[column % len(cells)] = value
    lines[index] = delimiter.join(cells)
    if drop:
        del lines[(index + 3) % len(lines)]
    if swap and len(lines) > 4:
        lines[2], lines[-1] = lines[-1], lines[2]
    text = "\n".join(lines) + "\n"
    data = text.encode("utf-8")
    _outcome("csv", lambda: parse_csv_bytes(data, CsvImportOptions(), "fuzz.csv"))
    _outcome("csv", lambda: parse_csv_columns(text, "fuzz.csv"))


@FUZZ
@given(
    data=st.binary(max_size=400),
    prefix=st.sampled_from([b"", _CSV_CORE.encode()[:60], _CSV_GERMAN.encode("latin-1")[:40]]),
    delimiter=st.sampled_from([None, ",", ";", "\t"]),
    decimal=st.sampled_from([None, ".", ","]),
    units_row=st.sampled_from([None, True, False]),
    encoding=st.sampled_from(["utf-8", "latin-1", "utf-16", "cp1252", "ascii"]),
    rate=st.sampled_from([None, 1e4, 0.0, -5.0, float("nan"), float("inf")]),
)
def test_csv_random_bytes_and_options(
    data, prefix, delimiter, decimal, units_row, encoding, rate
) -> None:
    def parse() -> None:
        options = CsvImportOptions(
            delimiter=delimiter, decimal=decimal, units_row=units_row, encoding=encoding,
            sample_rate_Hz=rate,
        )  # fmt: skip
        parse_csv_bytes(prefix + data, options, "fuzz.csv")

    _outcome("csv", parse)


# --------------------------------------------------------------------------------- HDF5
_H5 = record_h5_bytes(make_record(n=64))


@FUZZ
@given(
    edits=st.lists(
        st.tuples(st.integers(0, len(_H5) - 1), st.binary(min_size=1, max_size=16)),
        min_size=1,
        max_size=4,
    ),
    cut=st.one_of(st.none(), st.integers(0, len(_H5))),
)
def test_hdf5_byte_mutations(edits, cut) -> None:
    data = bytearray(_H5)
    for offset, chunk in edits:
        data[offset : offset + len(chunk)] = chunk
    if cut is not None:
        data = data[:cut]
    _outcome("hdf5", lambda: read_record_h5(bytes(data), source="fuzz.h5"))


_DEFECTS = ["drop", "string", "2d", "complex", "short", "nan", "units", "no_units", "time_back",
            "time_jitter", "version", "version_str", "kind", "group_as_dataset", "huge",
            "meta_bytes", "default"]  # fmt: skip


def _defective_record(defect: str, channel: str, value: float) -> bytes:
    buffer = io.BytesIO(_H5)
    with h5py.File(buffer, "r+") as handle:
        data = handle["entry/data"]
        target = f"entry/data/{channel}"
        if defect == "drop":
            del handle[target]
        elif defect in ("string", "2d", "complex", "short", "huge"):
            del handle[target]
            if defect == "string":
                made = data.create_dataset(channel, data=np.array([b"a"] * 64))
            elif defect == "2d":
                made = data.create_dataset(channel, data=np.zeros((64, 2)))
            elif defect == "complex":
                made = data.create_dataset(channel, data=np.zeros(64, dtype=complex))
            elif defect == "short":
                made = data.create_dataset(channel, data=np.zeros(int(abs(value)) % 64))
            else:
                made = data.create_dataset(channel, shape=(2**40,), dtype="f4", chunks=(4096,))
            set_text(
                made, "units", "s" if channel == "time_s" else "V" if channel == "drive_V" else "N"
            )
        elif defect == "nan":
            handle[target][int(abs(value)) % 64] = np.nan
        elif defect == "units":
            set_text(handle[target], "units", str(value))
        elif defect == "no_units":
            del handle[target].attrs["units"]
        elif defect == "time_back":
            handle["entry/data/time_s"][10] = -1.0
        elif defect == "time_jitter":
            handle["entry/data/time_s"][10] += 5e-5
        elif defect == "version":
            handle.attrs["format_version"] = np.int64(
                int(value) if np.isfinite(value) and abs(value) < 1e15 else 99
            )
        elif defect == "version_str":
            handle.attrs["format_version"] = str(value)
        elif defect == "kind":
            handle.attrs["file_kind"] = "project"
        elif defect == "group_as_dataset":
            del handle["entry/data"]
            handle["entry"].create_dataset("data", data=np.zeros(3))
        elif defect == "meta_bytes":
            handle["entry/metadata"].attrs["x"] = np.void(b"\xff\xfe")
        elif defect == "default":
            handle.attrs["default"] = "nowhere"
    return buffer.getvalue()


@FUZZ
@given(
    defect=st.sampled_from(_DEFECTS),
    channel=st.sampled_from(["time_s", "drive_V", "position_m", "force_N"]),
    value=st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6),
    edit=st.one_of(st.none(), st.tuples(st.integers(0, 4000), st.binary(min_size=1, max_size=4))),
)
def test_hdf5_structural_defects(defect, channel, value, edit) -> None:
    data = bytearray(_defective_record(defect, channel, value))
    if edit is not None and edit[0] < len(data):
        data[edit[0] : edit[0] + len(edit[1])] = edit[1]
    _outcome("hdf5", lambda: read_record_h5(bytes(data), source="fuzz.h5"))


_PROJECT_BUFFER = io.BytesIO()
with h5py.File(_PROJECT_BUFFER, "w", libver=LIBVER) as _handle:
    _write(_handle, Project(model=make_model(), records={"a": ("test", make_record(n=32))}))
_PROJECT = _PROJECT_BUFFER.getvalue()


@FUZZ
@given(
    edits=st.lists(
        st.tuples(st.integers(0, len(_PROJECT) - 1), st.binary(min_size=1, max_size=8)),
        min_size=1,
        max_size=3,
    ),
    attr=st.sampled_from(["model_json", "settings_json", None]),
    text=hostile_text,
)
def test_hdf5_project_mutations(edits, attr, text) -> None:
    buffer = io.BytesIO(_PROJECT)
    if attr is not None:
        with h5py.File(buffer, "r+") as handle:
            group = handle["model"] if attr == "model_json" else handle.require_group("settings")
            set_text(group, attr, text)
    data = bytearray(buffer.getvalue())
    if attr is None:
        for offset, chunk in edits:
            data[offset : offset + len(chunk)] = chunk
    _outcome("hdf5", lambda: load_project(bytes(data), source="fuzz.h5"))


# ------------------------------------------------- project: complete load or a named error
def _full_project() -> Project:
    from hrt_gui.io.project import IterationEntry
    from hrt_gui.model.parameters import load_reference_machine
    from tests.io.conftest import make_drive

    model = make_model()
    return Project(
        machine=load_reference_machine(),
        model=model,
        records={"cal": ("calibration", make_record(n=48)), "t": ("test", make_record(n=40))},
        iterations=[
            IterationEntry(0, make_drive(n=64), None, {"method": "initial"}, {"e_max": 0.1}),
            IterationEntry(
                1, make_drive(n=64, peak_V=2.0), make_record(n=64), {"gain": 0.5}, {"e": 0.2}
            ),
        ],
        settings={"record_order": ["t", "cal"], "c1": 0.8},
    )


_FULL = _full_project()
_FULL_BYTES = __import__("hrt_gui.io.project", fromlist=["project_bytes"]).project_bytes(_FULL)
#: Byte flips and truncations of the project above (deterministic seed).
PROJECT_CASES = 360


def _same_record(a, b) -> None:
    assert a.channels().keys() == b.channels().keys()
    for name, values in a.channels().items():
        np.testing.assert_array_equal(values, b.channels()[name])
    assert a.metadata == b.metadata


def _assert_complete(project: Project) -> None:
    """Every object of ``_FULL`` is there and equal (none silently missing or altered)."""
    assert project.machine is not None and project.machine.to_dict() == _FULL.machine.to_dict()
    assert project.model is not None
    assert model_to_dict(project.model) == model_to_dict(_FULL.model)
    assert project.records.keys() == _FULL.records.keys()
    for name, (role, record) in _FULL.records.items():
        assert project.records[name][0] == role
        _same_record(project.records[name][1], record)
    assert [e.index for e in project.iterations] == [e.index for e in _FULL.iterations]
    for got, want in zip(project.iterations, _FULL.iterations, strict=True):
        np.testing.assert_array_equal(got.drive.drive_V, want.drive.drive_V)
        np.testing.assert_array_equal(got.drive.time_s, want.drive.time_s)
        assert got.drive.metadata == want.drive.metadata
        assert (got.record is None) == (want.record is None)
        if want.record is not None:
            _same_record(got.record, want.record)
        assert (got.settings, got.metrics, got.exports) == (
            want.settings,
            want.metrics,
            want.exports,
        )
    assert project.settings == _FULL.settings


def _assert_intact_parts(project: Project) -> None:
    """What a salvage returns is equal to the original (parts may be missing, not altered)."""
    if project.machine is not None:
        assert project.machine.to_dict() == _FULL.machine.to_dict()
    if project.model is not None:
        assert model_to_dict(project.model) == model_to_dict(_FULL.model)
    for name, (role, record) in project.records.items():
        assert role == _FULL.records[name][0]
        _same_record(record, _FULL.records[name][1])
    want = {e.index: e for e in _FULL.iterations}
    for got in project.iterations:
        np.testing.assert_array_equal(got.drive.drive_V, want[got.index].drive.drive_V)
        assert got.settings == want[got.index].settings
    assert project.settings in ({}, _FULL.settings)


def test_project_flips_and_truncations_load_completely_or_fail_naming_the_file() -> None:
    rng = np.random.default_rng(20261217)
    assert load_project(_FULL_BYTES, source="fuzz.h5") is not None
    _assert_complete(load_project(_FULL_BYTES, source="fuzz.h5"))
    outcomes = Counter()
    for case in range(PROJECT_CASES):
        data = bytearray(_FULL_BYTES)
        if case % 4 == 3:  # a quarter truncations, the rest single-byte flips
            data = data[: int(rng.integers(0, len(data)))]
        else:
            offset = int(rng.integers(0, len(data)))
            data[offset] ^= int(rng.integers(1, 256))
        try:
            project = load_project(bytes(data), source="fuzz.h5")
        except InputError as exc:
            assert exc.source is not None and exc.source.startswith("fuzz.h5"), str(exc)
            assert exc.reason
            outcomes["error"] += 1
            # What is intact can be salvaged: nothing altered, and the rest listed.
            try:
                salvaged, problems = salvage_project(bytes(data), source="fuzz.h5")
            except InputError:
                outcomes["nothing to salvage"] += 1
                continue
            assert problems and all("fuzz.h5" in p for p in problems), problems
            _assert_intact_parts(salvaged)
            outcomes["salvaged"] += 1
            continue
        _assert_complete(project)  # loaded: then nothing may be missing or changed
        outcomes["complete"] += 1
    assert outcomes["error"] + outcomes["complete"] == PROJECT_CASES
    # Both outcomes occur, so the test exercises damage that is caught and damage (in
    # unused padding, say) that is harmless.
    assert outcomes["error"] > 0 and outcomes["complete"] > 0, outcomes
    assert outcomes["salvaged"] > 0, outcomes
    print(dict(outcomes))


def test_damaged_model_header_is_an_error_naming_the_model() -> None:
    # Flip one byte inside the /model object header: found by the header's signature
    # and the model_json text that lives in it.
    at = _FULL_BYTES.find(b"model_json")
    assert at > 0
    data = bytearray(_FULL_BYTES)
    data[at + 2] ^= 0x20
    try:
        load_project(bytes(data), source="fuzz.h5")
    except InputError as exc:
        assert "/model" in str(exc), str(exc)
    else:
        raise AssertionError("a damaged /model header loaded")


# ---------------------------------------------------------------------------- model JSON
_MODEL = model_to_dict(make_model())
json_value = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=False) | st.integers() | st.text(max_size=5),
    lambda children: (
        st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=5), children, max_size=3)
    ),
    max_leaves=6,
)


@FUZZ_MODEL
@given(
    key=st.sampled_from(
        [*_MODEL, "calibration.drive_V", "calibration.velocity_m_s", "machine.A1", "machine.Ps0"]
    ),
    value=json_value,
    delete=st.booleans(),
)
def test_model_json_mutations(key, value, delete) -> None:
    data = json.loads(json.dumps(_MODEL))
    parent, _, child = key.partition(".")
    holder, name = (data[parent], child) if child else (data, parent)
    if delete:
        holder.pop(name, None)
    else:
        holder[name] = value
    text = json.dumps(data)
    _outcome("model", lambda: model_from_dict(from_json(text, "model", "fuzz"), "fuzz"))


@FUZZ_MODEL
@given(st.text(max_size=200), st.integers(0, 400))
def test_model_json_text(noise, position) -> None:
    text = json.dumps(_MODEL)
    text = text[:position] + noise + text[position + len(noise) :]
    _outcome("model", lambda: model_from_dict(from_json(text, "model", "fuzz"), "fuzz"))


def test_examples_counted() -> None:
    # Runs after the fuzz tests of this module (pytest keeps file order).
    if not COUNTS:
        import pytest

        pytest.skip("fuzz tests were deselected")
    for fmt in ("rpc3", "csv", "hdf5", "model"):
        if not COUNTS[fmt]:
            continue  # that format's tests were deselected
        assert COUNTS[fmt] >= 2000, (fmt, COUNTS[fmt])
        # Most inputs must really be malformed (not benign mutations).
        assert COUNTS[f"{fmt} rejected"] >= 0.5 * COUNTS[fmt], (fmt, COUNTS)
    print(dict(COUNTS))
