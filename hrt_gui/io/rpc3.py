"""RPC III (MTS) time-history files: a defensive reader and a drive-file writer.

Layout (MTS "RPC III file format"): an ASCII header of ``NUM_HEADER_BLOCKS`` blocks of
512 bytes, each holding four 128-byte records of a 32-byte keyword and a 96-byte value
(``FORMAT``, ``NUM_HEADER_BLOCKS``, ``NUM_PARAMS`` first, in that order), then the data
group by group: in every group, channel 1's ``PTS_PER_GROUP`` values, then channel 2's,
and so on. Values are int16 counts times ``SCALE.CHAN_n`` (``DATA_TYPE=SHORT_INTEGER``,
the default when the key is absent, as nCode writes it) or float32 engineering values
(``FLOATING_POINT``). ``FRAMES * PTS_PER_FRAME`` samples are valid; the last group may
be partly filled.

Why our own reader rather than the rpc3-file package: that package parses a value as a
float only if it contains a ``.`` (so ``1e-05`` is rejected and files it wrote itself at
``DELTA_T`` 1e-5 cannot be read back), allocates before checking the file size and raises
assorted exception types. Here every malformed file gives one :class:`InputError`, the
declared data size is checked against the file size before anything is allocated, and the
package is used in the tests only, as an independent reader of what we write.

Drive files (``TIME_TYPE=DRIVE``): an MTS controller refuses a drive whose channel count,
points per group, sample rate, full scales, descriptors, units or mapping changed since
the test was defined, so :func:`drive_file_bytes` copies all of them from a template
header (the previous iteration's drive file) and only changes ``FRAMES``, ``SAMPLES`` and
``DATE``. ``DELTA_T`` is written as ``%.6E``.
"""

from __future__ import annotations

import datetime
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hrt_gui import __version__
from hrt_gui.errors import InputError, UnsafeDriveError
from hrt_gui.record import FloatArray

BLOCK_BYTES = 512
RECORD_BYTES = 128
KEY_BYTES = 32
VALUE_BYTES = 96
#: Largest header accepted: 1024 blocks (rpc3-file's limit; MTS documents 256).
MAX_HEADER_BLOCKS = 1024
MAX_CHANNELS = 4096
#: Files larger than this are refused before reading.
MAX_FILE_BYTES = 4 * 1024**3
#: int16 full scale: MTS writes +-32752 (2**15 - 16), leaving headroom below 32767.
DEFAULT_INT_FULL_SCALE = 32752
DEFAULT_PTS_PER_FRAME = 1024
DEFAULT_PTS_PER_GROUP = 2048
#: Full scale used for a drive when neither a template nor the caller gives one: the
#: usual +-10 V servo-valve command range.
DEFAULT_DRIVE_FULL_SCALE_V = 10.0

_FORMATS = {"BINARY": "<", "BINARY_IEEE_LITTLE_END": "<", "BINARY_IEEE_BIG_END": ">"}
_TIME_TYPES = {"DRIVE", "RESPONSE", "MULT_DRIVE", "MULT_RESP", "CONFIG_DRIVE", "CONFIG_RESP"}


@dataclass
class Rpc3Channel:
    """One channel of an RPC III file: descriptor, units, scale and values (float64)."""

    number: int
    name: str
    units: str
    scale: float
    values: FloatArray


@dataclass
class Rpc3File:
    """A parsed RPC III file.

    Attributes
    ----------
    header
        Every header keyword and its value as text, in file order (vendor keys included,
        so a rewrite keeps them).
    channels
        The channels, scaled to engineering units.
    dt_s
        Sample interval (``DELTA_T``), s.
    data_type
        ``"SHORT_INTEGER"`` or ``"FLOATING_POINT"``.
    source
        The file it came from, for messages.
    """

    header: dict[str, str]
    channels: list[Rpc3Channel]
    dt_s: float
    data_type: str = "SHORT_INTEGER"
    source: str | None = None
    frames: int = 0
    warnings: list[str] = field(default_factory=list)

    @property
    def n_samples(self) -> int:
        """Samples per channel."""
        return int(self.channels[0].values.size) if self.channels else 0

    def channel(self, key: int | str) -> Rpc3Channel:
        """A channel by 1-based number or by descriptor (case-insensitive)."""
        if isinstance(key, int):
            if not 1 <= key <= len(self.channels):
                raise InputError(f"no channel {key} (file has {len(self.channels)})", self.source)
            return self.channels[key - 1]
        matches = [c for c in self.channels if c.name.strip().lower() == key.strip().lower()]
        if not matches:
            names = ", ".join(repr(c.name) for c in self.channels)
            raise InputError(f"no channel named {key!r} (channels: {names})", self.source)
        return matches[0]


# --------------------------------------------------------------------------- reading
def _text(raw: bytes, what: str, source: str | None, index: int) -> str:
    # Vendors pad with NULs or spaces; anything after the first NUL is padding.
    raw = raw.split(b"\x00", 1)[0]
    if what == "key":
        try:
            text = raw.decode("ascii")
        except UnicodeDecodeError:
            raise InputError(
                "header keyword is not ASCII text (not an RPC III file?)",
                source,
                f"header record {index + 1}",
            ) from None
        if not text.isprintable():
            raise InputError(
                "header keyword has control characters", source, f"header record {index + 1}"
            )
        return text.strip()
    # Values: descriptors written by European tools may be latin-1 (or cp1252, whose
    # extra characters decode as C1 controls here); control characters become '?'.
    text = raw.decode("latin-1")
    if not text.isprintable():
        text = "".join(c if c.isprintable() else "?" for c in text)
    return text.strip()


def _record(data: bytes, index: int, source: str | None) -> tuple[str, str]:
    start = index * RECORD_BYTES
    chunk = data[start : start + RECORD_BYTES]
    if len(chunk) < RECORD_BYTES:
        raise InputError("file ends inside the header", source, f"header record {index + 1}")
    return (
        _text(chunk[:KEY_BYTES], "key", source, index),
        _text(chunk[KEY_BYTES:], "value", source, index),
    )


def _int(header: dict[str, str], key: str, source: str | None, default: int | None = None) -> int:
    if key not in header:
        if default is None:
            raise InputError("required keyword is missing", source, f"keyword {key}")
        return default
    text = header[key]
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{text[:30]!r} is not a number", source, f"keyword {key}") from None
    if not math.isfinite(value) or value != int(value):
        raise InputError(f"{text[:30]!r} is not an integer", source, f"keyword {key}")
    return int(value)


def _float(
    header: dict[str, str], key: str, source: str | None, default: float | None = None
) -> float:
    if key not in header:
        if default is None:
            raise InputError("required keyword is missing", source, f"keyword {key}")
        return default
    text = header[key]
    try:
        value = float(text)  # accepts three-digit exponents such as 3.906250E-003
    except ValueError:
        raise InputError(f"{text[:30]!r} is not a number", source, f"keyword {key}") from None
    if not math.isfinite(value):
        raise InputError(f"{text[:30]!r} is not finite", source, f"keyword {key}")
    return value


def parse_header(data: bytes, source: str | None = None) -> dict[str, str]:
    """Parse the header records of RPC III file content.

    Raises
    ------
    InputError
        If the first three keywords are not ``FORMAT``, ``NUM_HEADER_BLOCKS``,
        ``NUM_PARAMS``, the counts are out of range or larger than the file, or a
        keyword is not ASCII or repeated.
    """
    if len(data) < 3 * RECORD_BYTES:
        raise InputError(f"only {len(data)} bytes; too short for an RPC III header", source)
    expected = ("FORMAT", "NUM_HEADER_BLOCKS", "NUM_PARAMS")
    first = [_record(data, i, source) for i in range(3)]
    for i, (key, _) in enumerate(first):
        if key != expected[i]:
            raise InputError(
                f"header record {i + 1} must be {expected[i]}, found {key[:32]!r}"
                " (not an RPC III file?)",
                source,
            )
    header = dict(first)
    blocks = _int(header, "NUM_HEADER_BLOCKS", source)
    if not 1 <= blocks <= MAX_HEADER_BLOCKS:
        raise InputError(
            f"NUM_HEADER_BLOCKS = {blocks} is out of range 1..{MAX_HEADER_BLOCKS}", source
        )
    if blocks * BLOCK_BYTES > len(data):
        raise InputError(
            f"header declares {blocks * BLOCK_BYTES} bytes, file has {len(data)}", source
        )
    n_params = _int(header, "NUM_PARAMS", source)
    if not 3 <= n_params <= 4 * blocks:
        raise InputError(f"NUM_PARAMS = {n_params} does not fit {blocks} header blocks", source)
    for index in range(3, n_params):
        key, value = _record(data, index, source)
        if not key:
            # Some writers leave blank records inside the counted range; skip them.
            continue
        if key in header:
            raise InputError("keyword appears twice", source, f"keyword {key}")
        header[key] = value
    return header


def parse_rpc3(data: bytes, source: str | Path | None = None) -> Rpc3File:
    """Parse the bytes of an RPC III time-history file.

    Raises
    ------
    InputError
        Naming the source and the reason for any malformed content; nothing else.
    """
    src = None if source is None else str(source)
    header = parse_header(data, src)
    fmt = header["FORMAT"].upper()
    if fmt not in _FORMATS:
        raise InputError(f"FORMAT {fmt[:30]!r} is not supported (binary only)", src)
    file_type = header.get("FILE_TYPE", "TIME_HISTORY").upper()
    if file_type != "TIME_HISTORY":
        raise InputError(f"FILE_TYPE {file_type[:30]!r} is not a time history", src)
    time_type = header.get("TIME_TYPE", "RESPONSE").upper()
    if time_type not in _TIME_TYPES:
        raise InputError(f"TIME_TYPE {time_type[:30]!r} is unknown", src)
    data_type = header.get("DATA_TYPE", "SHORT_INTEGER").upper()
    if data_type not in ("SHORT_INTEGER", "FLOATING_POINT"):
        raise InputError(f"DATA_TYPE {data_type[:30]!r} is not supported", src)
    n_channels = _int(header, "CHANNELS", src)
    if not 1 <= n_channels <= MAX_CHANNELS:
        raise InputError(f"CHANNELS = {n_channels} is out of range 1..{MAX_CHANNELS}", src)
    dt = _float(header, "DELTA_T", src)
    if dt <= 0:
        raise InputError(f"DELTA_T = {dt} must be positive", src)
    pts_frame = _int(header, "PTS_PER_FRAME", src)
    pts_group = _int(header, "PTS_PER_GROUP", src)
    frames = _int(header, "FRAMES", src)
    if pts_frame < 1 or pts_group < pts_frame or pts_group % pts_frame:
        raise InputError(
            f"PTS_PER_GROUP = {pts_group} is not a positive multiple of"
            f" PTS_PER_FRAME = {pts_frame}",
            src,
        )
    if frames < 1:
        raise InputError(f"FRAMES = {frames} must be at least 1", src)
    n_points = frames * pts_frame
    samples = _int(header, "SAMPLES", src, default=n_points)
    if not 2 <= samples <= n_points:
        raise InputError(f"SAMPLES = {samples} is outside 2..FRAMES*PTS_PER_FRAME", src)
    itemsize = 2 if data_type == "SHORT_INTEGER" else 4
    n_groups = -(-n_points // pts_group)
    header_bytes = _int(header, "NUM_HEADER_BLOCKS", src) * BLOCK_BYTES
    # The last group may be stored short: it needs the full blocks of all channels but
    # the last, and the valid points of the last one. Checked with Python integers
    # before any allocation, so an absurd header cannot ask for gigabytes.
    in_last = n_points - (n_groups - 1) * pts_group
    needed = (
        (n_groups - 1) * n_channels * pts_group + (n_channels - 1) * pts_group + in_last
    ) * itemsize
    available = len(data) - header_bytes
    if needed > available:
        raise InputError(
            f"header declares {needed} data bytes, file holds {max(available, 0)}"
            " (truncated file?)",
            src,
        )
    dtype = np.dtype(f"{_FORMATS[fmt]}{'i2' if itemsize == 2 else 'f4'}")
    # Complete groups in one view; a short last group channel by channel, reading only
    # its valid points (never padding a declared group size into memory).
    complete = n_groups if in_last == pts_group else n_groups - 1
    pieces: list[np.ndarray] = []
    if complete:
        raw = np.frombuffer(
            data, dtype=dtype, count=complete * n_channels * pts_group, offset=header_bytes
        )
        pieces.append(
            raw.reshape(complete, n_channels, pts_group)
            .transpose(1, 0, 2)
            .reshape(n_channels, complete * pts_group)
        )
    if complete < n_groups:
        base = header_bytes + complete * n_channels * pts_group * itemsize
        last = [
            np.frombuffer(data, dtype=dtype, count=in_last, offset=base + ch * pts_group * itemsize)
            for ch in range(n_channels)
        ]
        pieces.append(np.stack(last))
    by_channel = (
        np.concatenate(pieces, axis=1)[:, :samples] if len(pieces) > 1 else pieces[0][:, :samples]
    )
    channels = []
    for number in range(1, n_channels + 1):
        if data_type == "SHORT_INTEGER":
            scale = _float(header, f"SCALE.CHAN_{number}", src)
            if scale == 0:
                raise InputError("scale is zero", src, f"keyword SCALE.CHAN_{number}")
            # A finite scale can still overflow a raw count (5.99e304 × 1000): say which
            # keyword, rather than hand on infinities.
            with np.errstate(over="ignore", invalid="ignore"):
                values = by_channel[number - 1].astype(np.float64) * scale
            bad = ~np.isfinite(values)
            if np.any(bad):
                raise InputError(
                    f"scale {scale:g} makes a value overflow to {values[bad][0]:g}",
                    src,
                    f"keyword SCALE.CHAN_{number} (channel {number},"
                    f" sample {int(np.flatnonzero(bad)[0])})",
                )
        else:
            # Float data are engineering values; SCALE is informative only (as read by
            # MTS tools and rpc3-file).
            scale = _float(header, f"SCALE.CHAN_{number}", src, default=1.0)
            # A signalling NaN among the float32 words warns in the cast; it is reported
            # below as a value that is not finite, with its sample.
            with np.errstate(invalid="ignore"):
                values = by_channel[number - 1].astype(np.float64)
            bad = ~np.isfinite(values)
            if np.any(bad):
                raise InputError(
                    "value is not finite",
                    src,
                    f"channel {number}, sample {int(np.flatnonzero(bad)[0])}",
                )
        channels.append(
            Rpc3Channel(
                number,
                header.get(f"DESC.CHAN_{number}", f"channel {number}"),
                header.get(f"UNITS.CHAN_{number}", ""),
                scale,
                values,
            )
        )
    notes = []
    if frames * pts_frame % pts_group:
        notes.append("last group partly filled")
    return Rpc3File(header, channels, dt, data_type, src, frames, notes)


def read_file_bytes(path: str | Path, max_bytes: int = MAX_FILE_BYTES) -> bytes:
    """Read a whole data file after checking that it exists and is not absurdly large."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except OSError as exc:
        raise InputError(f"cannot read file ({exc.strerror})", path) from None
    if not path.is_file():
        raise InputError("not a regular file", path)
    if size > max_bytes:
        raise InputError(f"file is {size} bytes, more than the {max_bytes} allowed", path)
    try:
        return path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read file ({exc.strerror})", path) from None


def read_rpc3(path: str | Path) -> Rpc3File:
    """Read an RPC III time-history file (``.rsp``, ``.drv``, ``.tim``, ``.rpc``).

    Raises
    ------
    InputError
        For a missing, truncated or malformed file (one typed error naming the file).
    """
    return parse_rpc3(read_file_bytes(path), path)


# --------------------------------------------------------------------------- writing
def _header_bytes(header: dict[str, str], source: str | None = None) -> bytes:
    """Serialise header records (keyword/value padded with NULs) into whole blocks."""
    items = [
        (k, v) for k, v in header.items() if k not in ("FORMAT", "NUM_HEADER_BLOCKS", "NUM_PARAMS")
    ]
    n_params = len(items) + 3
    blocks = -(-n_params // 4)
    ordered = [
        ("FORMAT", header.get("FORMAT", "BINARY_IEEE_LITTLE_END")),
        ("NUM_HEADER_BLOCKS", str(blocks)),
        ("NUM_PARAMS", str(n_params)),
        *items,
    ]
    out = bytearray()
    for key, value in ordered:
        try:
            k = key.encode("ascii")
            v = str(value).encode("latin-1")
        except UnicodeEncodeError:
            raise InputError(
                "header text must be ASCII/latin-1", source, f"keyword {key}"
            ) from None
        if len(k) > KEY_BYTES or len(v) > VALUE_BYTES:
            raise InputError(
                f"keyword or value too long for RPC III ({len(k)}/{KEY_BYTES},"
                f" {len(v)}/{VALUE_BYTES} bytes)",
                source,
                f"keyword {key}",
            )
        out += k.ljust(KEY_BYTES, b"\x00") + v.ljust(VALUE_BYTES, b"\x00")
    out += b"\x00" * (blocks * BLOCK_BYTES - len(out))
    return bytes(out)


def _data_bytes(columns: list[np.ndarray], pts_group: int, n_points: int, dtype: np.dtype) -> bytes:
    n_groups = -(-n_points // pts_group)
    total = n_groups * pts_group
    padded = []
    for column in columns:
        # Pad the last group by holding the last value: the machine would see a hold.
        pad = np.full(total - column.size, column[-1], dtype=column.dtype)
        padded.append(np.concatenate([column, pad]).reshape(n_groups, pts_group))
    stacked = np.stack(padded, axis=1)  # group, channel, point
    return stacked.astype(dtype).tobytes()


def _quantise(values: FloatArray, scale: float, int_full_scale: int, what: str) -> np.ndarray:
    counts = np.rint(values / scale)
    worst = float(np.max(np.abs(counts))) if counts.size else 0.0
    if worst > int_full_scale:
        raise UnsafeDriveError(
            f"{what} reaches {float(np.max(np.abs(values))):.6g}, beyond the full scale"
            f" {scale * int_full_scale:.6g}; refusing to clip it"
        )
    return counts.astype(np.int16)


def build_header(
    n_channels: int,
    dt_s: float,
    *,
    time_type: str = "RESPONSE",
    data_type: str = "SHORT_INTEGER",
    descriptors: list[str],
    units: list[str],
    scales: list[float],
    pts_per_frame: int = DEFAULT_PTS_PER_FRAME,
    pts_per_group: int = DEFAULT_PTS_PER_GROUP,
    int_full_scale: int = DEFAULT_INT_FULL_SCALE,
) -> dict[str, str]:
    """A fresh header in the order MTS tools write it (without FRAMES/SAMPLES/DATE)."""
    header = {
        "FORMAT": "BINARY_IEEE_LITTLE_END",
        "NUM_HEADER_BLOCKS": "0",
        "NUM_PARAMS": "0",
        "FILE_TYPE": "TIME_HISTORY",
        "TIME_TYPE": time_type,
        "DELTA_T": f"{dt_s:.6E}",
        "CHANNELS": str(n_channels),
        "PTS_PER_FRAME": str(pts_per_frame),
        "PTS_PER_GROUP": str(pts_per_group),
        "DATA_TYPE": data_type,
        "INT_FULL_SCALE": str(int_full_scale),
        "PARTITIONS": "1",
        "PART.CHAN_1": "1",
        "PART.NCHAN_1": str(n_channels),
        "BYPASS_FILTER": "0",
        "HALF_FRAMES": "0",
        "REPEATS": "1",
        "OPERATION": f"hrt_gui {__version__}",
    }
    for i in range(n_channels):
        n = i + 1
        header[f"DESC.CHAN_{n}"] = descriptors[i]
        header[f"UNITS.CHAN_{n}"] = units[i]
        header[f"SCALE.CHAN_{n}"] = f"{scales[i]:.9E}"
        # Limits as fractions of full scale, as nCode and MTS write them.
        header[f"UPPER_LIMIT.CHAN_{n}"] = "1.0"
        header[f"LOWER_LIMIT.CHAN_{n}"] = "-1.0"
        header[f"MAP.CHAN_{n}"] = str(n)
    return header


def rpc3_bytes(
    header: dict[str, str], columns: list[FloatArray], *, source: str | None = None
) -> bytes:
    """Serialise ``columns`` (engineering units) under ``header``.

    ``header`` gives everything that stays fixed (channels, points per group, scales,
    data type, vendor keys); ``FRAMES``, ``SAMPLES`` and ``DATE`` are set here from the
    data. Integer data are rounded to the nearest count of ``SCALE.CHAN_n``; a value
    beyond ``INT_FULL_SCALE`` counts raises :class:`UnsafeDriveError` instead of clipping.
    """
    n_channels = _int(header, "CHANNELS", source)
    if n_channels != len(columns):
        raise InputError(
            f"header has {n_channels} channels, {len(columns)} given", source, "keyword CHANNELS"
        )
    n = columns[0].size
    if n < 2 or any(c.size != n for c in columns):
        raise InputError("channels need at least two samples each, all of equal length", source)
    pts_frame = _int(header, "PTS_PER_FRAME", source)
    pts_group = _int(header, "PTS_PER_GROUP", source)
    if pts_frame < 1 or pts_group < pts_frame or pts_group % pts_frame:
        raise InputError("PTS_PER_GROUP must be a positive multiple of PTS_PER_FRAME", source)
    data_type = header.get("DATA_TYPE", "SHORT_INTEGER").upper()
    # Without INT_FULL_SCALE (nCode omits it) the whole int16 range is the full scale.
    int_full_scale = min(_int(header, "INT_FULL_SCALE", source, 32767), 32767)
    frames = -(-n // pts_frame)
    out = dict(header)
    out["FRAMES"] = str(frames)
    out["SAMPLES"] = str(n)
    if "DATE" in out or "OPERATION" not in header:
        out["DATE"] = datetime.datetime.now(tz=datetime.UTC).strftime("%H:%M:%S %d-%b-%y").upper()
    if data_type == "SHORT_INTEGER":
        stored = []
        for i, column in enumerate(columns, 1):
            scale = _float(header, f"SCALE.CHAN_{i}", source)
            if scale <= 0:
                raise InputError("scale must be positive", source, f"keyword SCALE.CHAN_{i}")
            stored.append(_quantise(column, scale, int_full_scale, f"channel {i}"))
        dtype = np.dtype("<i2")
    elif data_type == "FLOATING_POINT":
        stored = [np.asarray(c, dtype=np.float32) for c in columns]
        dtype = np.dtype("<f4")
    else:
        raise InputError(f"DATA_TYPE {data_type!r} cannot be written", source)
    out["FORMAT"] = (
        "BINARY_IEEE_LITTLE_END" if header.get("FORMAT", "").upper() != "BINARY" else "BINARY"
    )
    n_points = frames * pts_frame
    return _header_bytes(out, source) + _data_bytes(stored, pts_group, n_points, dtype)
