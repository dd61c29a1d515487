"""HDF5 record layout (NeXus-style), shared by record files and project files.

A record is an ``NXentry`` group holding an ``NXdata`` group ``data`` whose datasets are
the record's channels (``time_s``, ``drive_V``, ``position_m``, ``force_N`` and optional
``velocity_m_s``, ``acceleration_m_s2``), each float64, chunked, gzip-compressed with a
Fletcher-32 checksum and a ``units`` attribute. ``time_s`` is an HDF5 dimension scale
attached to dimension 0 of every other channel, and the NXdata attributes ``signal``,
``auxiliary_signals`` and ``axes`` let generic viewers (HDFView, silx, NeXpy, h5web)
plot the record without knowing this program. Metadata are string attributes of the
``NXcollection`` group ``metadata``. The full layout is in ``docs/file-formats.md``.

Reading checks every structural assumption (version, group and dataset kinds, shapes,
units, sizes against the file size before reading) and turns any failure, including
exceptions from h5py on a corrupted file, into one :class:`InputError`. An object whose
link exists but whose header cannot be read (a failed metadata checksum) is an error
naming that object (:func:`child`), never "absent": h5py's ``Group.get`` would turn the
checksum error into ``None``, and a damaged model would then load as "no model".

Writing builds the whole file in memory (:func:`h5_bytes`) and hands the bytes to
:func:`~hrt_gui.io.atomic.atomic_write_bytes`: libhdf5 writing to a full disk can crash
the process, and a half-written temp file would be left behind.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Protocol

import h5py
import numpy as np

from hrt_gui import __version__
from hrt_gui.errors import InputError
from hrt_gui.io.atomic import atomic_write_bytes, check_target
from hrt_gui.io.mapping import CHANNEL_UNITS, si_factor
from hrt_gui.record import DriveSignal, FloatArray, Record, all_finite

#: Version of the layout written by this module (root attribute ``format_version``).
FORMAT_VERSION = 1
RECORD_CHANNELS = tuple(CHANNEL_UNITS)
CHUNK_SAMPLES = 65536
#: Largest channel accepted, and largest ratio of decompressed data to file size (gzip
#: of smooth signals rarely exceeds 20:1; a "zip bomb" would need far more).
MAX_SAMPLES = 200_000_000
MAX_EXPANSION = 1000
MAX_FILE_BYTES = 16 * 1024**3


MAX_ATTR_ELEMENTS = 4096
MAX_ATTR_BYTES = 64 * 1024**2
MAX_ATTRS = 1000
_MISSING = object()


def read_attr(obj: h5py.HLObject, name: str, default: Any = _MISSING) -> Any:
    """An attribute, after checking its declared size (a corrupted dataspace can claim
    billions of elements, which h5py would allocate before reading).

    Raises
    ------
    KeyError
        If it is absent and no default is given.
    InputError
        If it declares more elements or bytes than any attribute of ours has.
    """
    key = name.encode("utf-8")
    if not h5py.h5a.exists(obj.id, key):
        if default is _MISSING:
            raise KeyError(name)
        return default
    attr = h5py.h5a.open(obj.id, key)
    kind = attr.get_type()
    if kind.get_class() == h5py.h5t.VLEN or (
        kind.get_class() == h5py.h5t.STRING and kind.is_variable_str()
    ):
        raise InputError(
            f"attribute {name!r} is variable-length; this format stores fixed-length strings",
            obj.file.filename,
        )
    elements = attr.get_space().get_simple_extent_npoints()
    if elements > MAX_ATTR_ELEMENTS or attr.get_storage_size() > MAX_ATTR_BYTES:
        raise InputError(
            f"attribute {name!r} declares {elements} elements; implausible", obj.file.filename
        )
    return obj.attrs[name]


def attr_names(obj: h5py.HLObject) -> list[str]:
    """Attribute names of an object (at most :data:`MAX_ATTRS`)."""
    count = obj.id.get_info().num_attrs if hasattr(obj.id, "get_info") else len(obj.attrs)
    if count > MAX_ATTRS:
        raise InputError(f"{obj.name} has {count} attributes; implausible", obj.file.filename)
    return list(obj.attrs)


#: HDF5 format features used when writing: 1.10 (checksummed metadata, dense attribute
#: storage); readable by HDF5 1.10 and later (h5py >= 2.8, MATLAB R2019b+, HDFView 3).
LIBVER = ("v110", "v110")


def set_text(obj: h5py.HLObject, name: str, text: str | list[str]) -> None:
    """Store text as a fixed-length UTF-8 string attribute (or array of them).

    Fixed-length strings live inside the attribute itself; variable-length ones point
    into the file's global heap, and a corrupted heap can make libhdf5 loop, so this
    format never uses them (and the reader refuses them).
    """
    if isinstance(text, list):
        encoded = [t.encode("utf-8") for t in text]
        width = max([1, *map(len, encoded)])
        obj.attrs.create(name, np.array(encoded, dtype=f"S{width}"))
        return
    raw = str(text).encode("utf-8")
    obj.attrs.create(name, raw, dtype=h5py.string_dtype("utf-8", max(1, len(raw))))


def _attr_text(value: Any) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.ndarray) and value.shape == ():
        return _attr_text(value.item())
    return str(value)


def write_channels(group: h5py.Group, channels: dict[str, FloatArray]) -> None:
    """Write channels into an NXdata group: units, time dimension scale, compression."""
    set_text(group, "NX_class", "NXdata")
    names = list(channels)
    signal = next((n for n in ("force_N", "drive_V") if n in names), names[1])
    set_text(group, "signal", signal)
    set_text(group, "auxiliary_signals", [n for n in names[1:] if n != signal])
    set_text(group, "axes", ["time_s"])
    group.attrs["time_s_indices"] = np.int32(0)
    n = channels["time_s"].size
    chunk = (min(n, CHUNK_SAMPLES),)
    time = None
    for name, values in channels.items():
        dataset = group.create_dataset(
            name,
            data=np.asarray(values, dtype=np.float64),
            chunks=chunk,
            compression="gzip",
            compression_opts=1,
            shuffle=True,
            fletcher32=True,
        )
        set_text(dataset, "units", CHANNEL_UNITS[name])
        set_text(dataset, "long_name", f"{name.split('_')[0]} ({CHANNEL_UNITS[name]})")
        if name == "time_s":
            dataset.make_scale("time")
            time = dataset
        elif time is not None:
            dataset.dims[0].attach_scale(time)
            dataset.dims[0].label = "time"


def write_record_group(parent: h5py.Group, name: str, record: Record) -> h5py.Group:
    """Create the NXentry ``name`` in ``parent`` holding ``record``."""
    entry = parent.create_group(name)
    set_text(entry, "NX_class", "NXentry")
    set_text(entry, "default", "data")
    if record.source:
        set_text(entry, "source", record.source)
    write_channels(entry.create_group("data"), record.channels())
    meta = entry.create_group("metadata")
    set_text(meta, "NX_class", "NXcollection")
    for key, value in record.metadata.items():
        set_text(meta, key, value)
    return entry


def write_drive_group(parent: h5py.Group, name: str, drive: DriveSignal) -> h5py.Group:
    """Create the NXentry ``name`` in ``parent`` holding a drive (``time_s``, ``drive_V``)."""
    entry = parent.create_group(name)
    set_text(entry, "NX_class", "NXentry")
    set_text(entry, "default", "data")
    write_channels(entry.create_group("data"), {"time_s": drive.time_s, "drive_V": drive.drive_V})
    meta = entry.create_group("metadata")
    set_text(meta, "NX_class", "NXcollection")
    for key, value in drive.metadata.items():
        set_text(meta, key, value)
    return entry


def set_root_attributes(handle: h5py.File, kind: str) -> None:
    """Root attributes every file of this program carries."""
    handle.attrs["format_version"] = np.int32(FORMAT_VERSION)
    set_text(handle, "file_kind", kind)
    set_text(handle, "creator", f"hrt_gui {__version__}")
    set_text(handle, "NX_class", "NXroot")


# --------------------------------------------------------------------------- reading
class _Limits:
    """Size budget of one file: no dataset may claim more than the file can justify."""

    def __init__(self, file_bytes: int) -> None:
        self.max_values = min(MAX_SAMPLES, max(1 << 20, file_bytes * MAX_EXPANSION // 8))


def _damage(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {str(exc)[:100]}"


def child(parent: h5py.Group, name: str, source: str, *, required: bool = True) -> Any:
    """The object ``name`` of ``parent``; ``None`` only if its link is truly absent.

    Raises
    ------
    InputError
        Naming the object, if it is required and absent, or if its link exists but the
        object cannot be opened (damaged header, failed checksum).
    """
    where = f"{parent.name.rstrip('/')}/{name}"
    try:
        exists = name in parent
    except Exception as exc:  # h5py raises many kinds on a damaged link table
        raise InputError(
            f"damaged; its link cannot be read ({_damage(exc)})", source, where
        ) from None
    if not exists:
        if required:
            raise InputError("is missing", source, where)
        return None
    try:
        return parent[name]
    except Exception as exc:
        raise InputError(f"damaged; cannot be read ({_damage(exc)})", source, where) from None


def child_names(group: h5py.Group, source: str) -> list[str]:
    """The link names of ``group``, or an error naming it if they cannot be listed."""
    try:
        return list(group)
    except Exception as exc:
        raise InputError(
            f"damaged; its members cannot be listed ({_damage(exc)})", source, group.name
        ) from None


def _group(parent: h5py.Group, name: str, source: str) -> h5py.Group:
    item = child(parent, name, source)
    if not isinstance(item, h5py.Group):
        raise InputError("is not a group", source, f"{parent.name.rstrip('/')}/{name}")
    return item


def read_dataset(
    group: h5py.Group, name: str, source: str, limits: _Limits, unit_channel: str | None = None
) -> FloatArray:
    """A 1-D real dataset as float64, after checking kind, shape, size and units."""
    where = f"{group.name.rstrip('/')}/{name}"
    item = child(group, name, source)
    if not isinstance(item, h5py.Dataset):
        raise InputError("is not a dataset", source, where)
    if item.dtype.kind not in "fiu" or item.ndim != 1:
        raise InputError(
            f"must be a 1-D real array, found {item.dtype} with shape {item.shape}", source, where
        )
    if item.size > limits.max_values:
        raise InputError(
            f"declares {item.size} values, more than the file size justifies", source, where
        )
    factor = 1.0
    if unit_channel is not None:
        units = read_attr(item, "units", None)
        if units is None:
            raise InputError("has no 'units' attribute", source, where)
        factor = si_factor(_attr_text(units), unit_channel, source, where)
    # A signalling NaN among float32 values warns in the cast; reported below, by sample.
    with np.errstate(invalid="ignore"):
        values = np.asarray(item[()], dtype=np.float64)
    if factor != 1.0:  # SI files (all that this program writes) need no scaling pass
        values *= factor
    if not all_finite(values):
        raise InputError(
            "value is not finite",
            source,
            f"{where}, sample {int(np.flatnonzero(~np.isfinite(values))[0])}",
        )
    return values


def _metadata(entry: h5py.Group, source: str) -> dict[str, str]:
    meta = child(entry, "metadata", source, required=False)
    if meta is None:
        return {}  # files of other programs may have none; ours always write one
    if not isinstance(meta, h5py.Group):
        raise InputError("is not a group", source, f"{entry.name}/metadata")
    where = f"{entry.name}/metadata"
    try:
        return {k: _attr_text(read_attr(meta, k)) for k in attr_names(meta) if k != "NX_class"}
    except InputError:
        raise
    except Exception as exc:
        raise InputError(f"damaged; cannot be read ({_damage(exc)})", source, where) from None


#: Order in which channels are read: time and position first, so that a
#: :class:`ReadObserver` can start deriving velocity while the rest decompresses.
READ_ORDER = ("time_s", "position_m", "drive_V", "force_N", "velocity_m_s", "acceleration_m_s2")
assert set(READ_ORDER) == set(RECORD_CHANNELS)


class ReadObserver(Protocol):
    """Watches a record being read, to start work on its channels early.

    ``begin`` comes first, with the metadata and the names of the channels that will
    follow; then ``channel`` once per channel, in :data:`READ_ORDER`, each as soon as it
    is read and checked (h5py releases the GIL while it decompresses, so work started
    in another thread overlaps the rest of the read). The arrays are the ones the record
    then holds. A record that then fails its checks is not returned: an observer must
    not treat what it saw as valid before the reader returns.
    """

    def begin(self, metadata: dict[str, str], channels: tuple[str, ...]) -> None:
        """The record's metadata and the channels that will be delivered."""

    def channel(self, name: str, values: FloatArray) -> None:
        """One channel's values (SI units, finite)."""


def read_record_group(
    entry: h5py.Group, source: str, limits: _Limits, observer: ReadObserver | None = None
) -> Record:
    """Read a record NXentry written by :func:`write_record_group`.

    ``observer`` (see :class:`ReadObserver`) sees the metadata and then every channel
    as soon as it is read.
    """
    data = _group(entry, "data", source)
    names = tuple(
        n for n in READ_ORDER if n in data or n in ("time_s", "drive_V", "position_m", "force_N")
    )
    metadata = _metadata(entry, source)
    if observer is not None:
        observer.begin(dict(metadata), names)
    channels = {}
    for name in names:
        channels[name] = read_dataset(data, name, source, limits, name)
        if observer is not None:
            observer.channel(name, channels[name])
    return Record(
        time_s=channels["time_s"],
        drive_V=channels["drive_V"],
        position_m=channels["position_m"],
        force_N=channels["force_N"],
        velocity_m_s=channels.get("velocity_m_s"),
        acceleration_m_s2=channels.get("acceleration_m_s2"),
        metadata=metadata,
        source=source,
    )


def read_drive_group(entry: h5py.Group, source: str, limits: _Limits) -> DriveSignal:
    """Read a drive NXentry written by :func:`write_drive_group`."""
    data = _group(entry, "data", source)
    time = read_dataset(data, "time_s", source, limits, "time_s")
    drive = read_dataset(data, "drive_V", source, limits, "drive_V")
    return DriveSignal(time, drive, _metadata(entry, source), source)


def check_root(handle: h5py.File, kind: str, source: str) -> None:
    """Check the root attributes: our format, a known version, the expected kind."""
    version = read_attr(handle, "format_version", None)
    if version is None:
        raise InputError("no 'format_version' attribute; not an hrt_gui HDF5 file", source)
    if not isinstance(version, int | np.integer) or isinstance(version, bool):
        raise InputError(f"format_version {version!r} is not an integer", source)
    if not 1 <= int(version) <= FORMAT_VERSION:
        raise InputError(
            f"format_version {int(version)} is not supported (this program reads up to"
            f" {FORMAT_VERSION}); a newer hrt_gui wrote it?",
            source,
        )
    found = _attr_text(read_attr(handle, "file_kind", ""))
    if found != kind:
        raise InputError(f"is an hrt_gui {found or 'unknown'} file, not a {kind} file", source)


@contextmanager
def open_h5(
    target: str | Path | bytes, source: str | None = None
) -> Iterator[tuple[h5py.File, str, _Limits]]:
    """Open an HDF5 file (path or bytes) for reading; every failure becomes InputError."""
    if isinstance(target, bytes):
        src = source or "<bytes>"
        size = len(target)
        opener: Any = io.BytesIO(target)
    else:
        path = Path(target)
        src = source or str(path)
        try:
            size = path.stat().st_size
        except FileNotFoundError:
            raise InputError("file not found", path) from None
        except OSError as exc:
            raise InputError(f"cannot read file ({exc.strerror})", path) from None
        if not path.is_file():
            raise InputError("not a regular file", path)
        if size > MAX_FILE_BYTES:
            raise InputError(f"file is {size} bytes, more than allowed", path)
        opener = path
    try:
        handle = h5py.File(opener, "r")
    except Exception as exc:  # h5py raises OSError, ValueError, ... on garbage
        raise InputError(f"not a readable HDF5 file ({type(exc).__name__})", src) from None
    try:
        with handle:
            yield handle, src, _Limits(size)
    except InputError:
        raise
    except Exception as exc:
        # A corrupted file can fail anywhere inside h5py; that is still bad input.
        raise InputError(
            f"corrupted HDF5 content ({type(exc).__name__}: {str(exc)[:120]})", src
        ) from None


def read_record_h5(
    target: str | Path | bytes,
    *,
    name: str | None = None,
    source: str | None = None,
    observer: ReadObserver | None = None,
) -> Record:
    """Read a record from an HDF5 record file, or record ``name`` of a project file.

    ``observer`` sees the metadata and each channel as soon as it is read
    (:class:`ReadObserver`).

    Raises
    ------
    InputError
        For anything unexpected in the file.
    """
    with open_h5(target, source) as (handle, src, limits):
        kind = _attr_text(read_attr(handle, "file_kind", ""))
        if kind == "project" and name is not None:
            check_root(handle, "project", src)
            entry = _group(_group(handle, "records", src), name, src)
            return read_record_group(entry, src, limits, observer)
        if kind == "project":
            raise InputError("is a project file; name the record to read (--name)", src)
        check_root(handle, "record", src)
        entry_name = _attr_text(read_attr(handle, "default", "entry"))
        return read_record_group(_group(handle, entry_name, src), src, limits, observer)


def h5_bytes(fill: Callable[[h5py.File], None]) -> bytes:
    """The bytes of an HDF5 file that ``fill(handle)`` writes, built entirely in memory."""
    buffer = io.BytesIO()
    with h5py.File(buffer, "w", libver=LIBVER) as handle:
        fill(handle)
    return buffer.getvalue()


def _fill_record(record: Record) -> Callable[[h5py.File], None]:
    def fill(handle: h5py.File) -> None:
        set_root_attributes(handle, "record")
        set_text(handle, "default", "entry")
        write_record_group(handle, "entry", record)

    return fill


def write_record_h5(path: str | Path, record: Record, *, overwrite: bool = True) -> None:
    """Write a record as an HDF5 record file, atomically (built in memory first).

    Raises
    ------
    InputError
        If the target is not a regular file or exists without ``overwrite``.
    WriteError
        If the disk is full or the folder unwritable; the previous file is unchanged.
    """
    check_target(path, overwrite=overwrite)  # before the work of building the image
    atomic_write_bytes(path, record_h5_bytes(record), overwrite=overwrite)


def record_h5_bytes(record: Record) -> bytes:
    """The bytes of an HDF5 record file."""
    return h5_bytes(_fill_record(record))
