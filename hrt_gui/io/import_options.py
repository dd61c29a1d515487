"""One import path for every record file: options, profiles and :func:`read_imported`.

Every command that reads a record (``hrt metrics``, ``iterate``, ``identify``,
``warm-start``, ``convert``) and the GUI's import dialog read it through
:func:`read_imported` with one :class:`ImportOptions`: the CSV layout
(:class:`~hrt_gui.io.csv_import.CsvImportOptions`: delimiter, decimal comma, encoding,
units row, skipped rows), the channel mapping, unit scaling and sign flips shared with
RPC III, TDMS and HDF5 (:mod:`hrt_gui.io.mapping`), the TDMS group and the record name
inside an HDF5 project. Options that do not apply to a file's format are ignored, so one set
of options (or one profile) can serve every file a controller exports.

An :class:`ImportProfile` is a named :class:`ImportOptions`, optionally with the names
row of the file it was made from (so a new file from the same controller finds its
profile). Profiles live in a JSON file per user,
``$XDG_CONFIG_HOME/hrt_gui/import_profiles.json`` (:func:`user_profile_path`), and in a
project's settings under ``import_profiles``; the CLI (``--import-profile NAME``) and
the GUI use the same store (:class:`ProfileStore`). This module is Qt-free.

Without options a file is read as before: the project's own CSV form is recognised, any
other CSV is auto-detected (:func:`hrt_gui.io.csv_import.split_table`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hrt_gui.errors import InputError
from hrt_gui.io.atomic import atomic_write_text
from hrt_gui.io.csv_import import CsvImportOptions, CsvTable
from hrt_gui.record import Record

if TYPE_CHECKING:  # h5py, behind it, is imported only when an HDF5 file is read
    from hrt_gui.io.hdf5 import ReadObserver

PROFILE_FILE_VERSION = 1
#: The project settings key holding the project's import profiles.
PROJECT_SETTINGS_KEY = "import_profiles"
_CSV_FIELDS = tuple(f.name for f in fields(CsvImportOptions))
_CSV_ONLY = ("delimiter", "decimal", "skip_rows", "units_row", "encoding", "comment")
_MAPPING = ("columns", "units", "flip", "time_column", "sample_rate_Hz")


@dataclass
class ImportOptions:
    """How to read a record file of any supported format.

    Attributes
    ----------
    csv
        CSV layout, channel mapping, units and sign flips (the mapping fields also apply
        to RPC III, TDMS and HDF5 files).
    group
        TDMS group (``None``: the first).
    record_name
        Record inside an HDF5 project file (``None``: the file's only record).
    """

    csv: CsvImportOptions = field(default_factory=CsvImportOptions)
    group: str | None = None
    record_name: str | None = None

    def is_default(self) -> bool:
        """True when nothing differs from auto-detection."""
        return self == ImportOptions()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (only the fields that differ from the defaults)."""
        default = asdict(CsvImportOptions())
        data = {k: v for k, v in asdict(self.csv).items() if v != default[k]}
        if "flip" in data:
            data["flip"] = list(data["flip"])
        if self.group is not None:
            data["group"] = self.group
        if self.record_name is not None:
            data["record_name"] = self.record_name
        return data

    @classmethod
    def from_dict(cls, data: Any, source: str | Path | None = None) -> ImportOptions:
        """Options from :meth:`to_dict`'s form, every key checked.

        Raises
        ------
        InputError
            Not an object, an unknown key or an invalid value (naming the key).
        """
        if not isinstance(data, Mapping):
            raise InputError("import options must be a JSON object", source)
        unknown = sorted(set(data) - {*_CSV_FIELDS, "group", "record_name"})
        if unknown:
            raise InputError("unknown import option", source, f"key '{unknown[0]}'")
        csv_values = {k: data[k] for k in _CSV_FIELDS if k in data}
        _check_types(csv_values, source)
        if "flip" in csv_values:
            csv_values["flip"] = tuple(csv_values["flip"])
        try:
            csv = CsvImportOptions(**csv_values)
        except InputError as exc:
            raise InputError(exc.reason, source, exc.location) from None
        for key in ("group", "record_name"):
            if data.get(key) is not None and not isinstance(data[key], str):
                raise InputError("must be text", source, f"key '{key}'")
        return cls(csv, data.get("group"), data.get("record_name"))

    def merged(self, override: ImportOptions) -> ImportOptions:
        """These options with every field ``override`` sets (differs from default) replaced.

        Mappings (``columns``, ``units``) are merged key by key, so ``--map`` on the
        command line changes one channel of a profile and keeps the others.
        """
        base = asdict(self.csv)
        default = asdict(CsvImportOptions())
        for key, value in asdict(override.csv).items():
            if value == default[key]:
                continue
            base[key] = {**base[key], **value} if key in ("columns", "units") else value
        base["flip"] = tuple(base["flip"])
        return ImportOptions(
            CsvImportOptions(**base),
            override.group if override.group is not None else self.group,
            override.record_name if override.record_name is not None else self.record_name,
        )


def _check_types(values: dict[str, Any], source: str | Path | None) -> None:
    expected: dict[str, tuple[type, ...]] = {
        "delimiter": (str,),
        "decimal": (str,),
        "skip_rows": (int,),
        "units_row": (bool,),
        "encoding": (str,),
        "comment": (str,),
        "columns": (dict,),
        "units": (dict,),
        "flip": (list, tuple),
        "time_column": (str, int),
        "sample_rate_Hz": (int, float),
    }
    for key, value in values.items():
        if value is None and key in ("delimiter", "decimal", "units_row", "time_column"):
            continue
        if value is None and key == "sample_rate_Hz":
            continue
        bad_bool = isinstance(value, bool) and bool not in expected[key]
        if bad_bool or not isinstance(value, expected[key]):
            raise InputError(f"has the wrong type ({type(value).__name__})", source, f"key '{key}'")
    for key in ("columns", "units"):
        for name, item in values.get(key, {}).items():
            if not isinstance(item, str | int) or isinstance(item, bool):
                raise InputError("must map text to text", source, f"key '{key}.{name}'")


def _read_kwargs(path: Path, options: ImportOptions) -> dict[str, Any]:
    """Keyword arguments of :func:`hrt_gui.io.records.read_record` for this file type."""
    suffix = path.suffix.lower()
    if suffix in (".h5", ".hdf5"):
        return {} if options.record_name is None else {"name": options.record_name}
    if suffix == ".csv":
        return {} if options.csv == CsvImportOptions() else {"options": options.csv}
    csv = options.csv
    kwargs: dict[str, Any] = {k: getattr(csv, k) for k in _MAPPING}
    kwargs = {k: v for k, v in kwargs.items() if v not in (None, {}, ())}
    if suffix == ".tdms" and options.group is not None:
        kwargs["group"] = options.group
    return kwargs


def read_imported(
    path: str | Path,
    options: ImportOptions | None = None,
    *,
    observer: ReadObserver | None = None,
) -> Record:
    """Read a record file of any supported format with the given import options.

    Parameters
    ----------
    path
        ``.csv``, ``.h5``/``.hdf5``, ``.rsp``/``.tim``/``.rpc`` or ``.tdms``.
    options
        ``None`` or default options: auto-detection (the project's own CSV form first).
        Options that do not apply to the file's format are ignored.
    observer
        Sees the channels as they are read (:class:`~hrt_gui.io.hdf5.ReadObserver`).

    Raises
    ------
    InputError
        Unknown extension, or any problem in the file, naming file and place.
    """
    from hrt_gui.io.channel_preview import (
        HDF5_SUFFIXES,
        has_mapping,
        maps_record_channels,
        remap_record,
    )
    from hrt_gui.io.records import observe, read_record

    path = Path(path)
    options = options or ImportOptions()
    kwargs = _read_kwargs(path, options)
    csv = options.csv
    if path.suffix.lower() in HDF5_SUFFIXES and has_mapping(csv) and maps_record_channels(csv):
        # An HDF5 record's channels are named and in SI already; a mapping of them (from
        # the import dialog or --map/--unit/--flip) applies as to any other format, one
        # made for a CSV export's columns does not (the file is read as it is).
        record = remap_record(read_record(path, **kwargs), csv)
        if observer is not None:
            observe(record, observer)
        return record
    return read_record(path, observer=observer, **kwargs)


@dataclass
class ImportProfile:
    """Named import options, with the names row of the file they were made from."""

    name: str
    options: ImportOptions
    header: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.name.strip():
            raise InputError("an import profile needs a name")
        self.header = tuple(self.header)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (``name`` is the key in the store)."""
        data: dict[str, Any] = {"options": self.options.to_dict()}
        if self.header:
            data["header"] = list(self.header)
        return data

    @classmethod
    def from_dict(cls, name: str, data: Any, source: str | Path | None = None) -> ImportProfile:
        """A profile from :meth:`to_dict`'s form; bad content raises :class:`InputError`."""
        where = f"profile {name!r}"
        if not isinstance(data, Mapping) or not set(data) <= {"options", "header"}:
            raise InputError("must be an object with options (and header)", source, where)
        try:
            options = ImportOptions.from_dict(data.get("options", {}), source)
        except InputError as exc:
            raise InputError(exc.reason, source, f"{where}, {exc.location or ''}") from None
        header = data.get("header", [])
        if not isinstance(header, list) or not all(isinstance(h, str) for h in header):
            raise InputError("header must be a list of column names", source, where)
        return cls(name, options, tuple(header))


def user_profile_path() -> Path:
    """The user's profile file: ``$XDG_CONFIG_HOME/hrt_gui/import_profiles.json``.

    ``XDG_CONFIG_HOME`` defaults to ``~/.config`` (on Windows ``%APPDATA%``).
    """
    base = os.environ.get("XDG_CONFIG_HOME") or (
        os.environ.get("APPDATA") if os.name == "nt" else None
    )
    root = Path(base) if base else Path.home() / ".config"
    return root / "hrt_gui" / "import_profiles.json"


class ProfileStore:
    """Import profiles by name: the user's file, plus a project's (which take precedence).

    Parameters
    ----------
    path
        The user's profile file (default :func:`user_profile_path`).
    project
        A project's ``import_profiles`` settings (``name -> profile dict``), if any.
    """

    def __init__(
        self, path: str | Path | None = None, project: Mapping[str, Any] | None = None
    ) -> None:
        self.path = Path(path) if path is not None else user_profile_path()
        self.project = {
            name: ImportProfile.from_dict(name, data, "project import profiles")
            for name, data in (project or {}).items()
        }

    def user_profiles(self) -> dict[str, ImportProfile]:
        """The profiles in the user's file (none if it does not exist)."""
        try:
            text = self.path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return {}
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"cannot read import profiles ({exc})", self.path) from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(
                f"malformed JSON ({exc.msg})", self.path, f"line {exc.lineno}"
            ) from None
        if not isinstance(data, dict) or not isinstance(data.get("profiles", {}), dict):
            raise InputError("must hold an object with 'profiles'", self.path)
        return {
            name: ImportProfile.from_dict(name, item, self.path)
            for name, item in data.get("profiles", {}).items()
        }

    def profiles(self) -> dict[str, ImportProfile]:
        """Every profile: the user's, replaced by the project's of the same name."""
        return {**self.user_profiles(), **self.project}

    def names(self) -> list[str]:
        """Profile names, sorted."""
        return sorted(self.profiles())

    def get(self, name: str) -> ImportProfile:
        """The profile called ``name``.

        Raises
        ------
        InputError
            No such profile (the message lists the known ones and the file).
        """
        found = self.profiles().get(name)
        if found is None:
            known = ", ".join(self.names()) or "none"
            raise InputError(
                f"no import profile named {name!r} (known: {known}; stored in {self.path})"
            )
        return found

    def save(self, profile: ImportProfile, *, project: bool = False) -> None:
        """Store a profile (replacing one of the same name) in the user's file.

        With ``project=True`` it is kept in :attr:`project` instead; the caller saves
        the project (:meth:`project_settings`).
        """
        if project:
            self.project[profile.name] = profile
            return
        profiles = self.user_profiles()
        profiles[profile.name] = profile
        data = {
            "format_version": PROFILE_FILE_VERSION,
            "profiles": {n: p.to_dict() for n, p in sorted(profiles.items())},
        }
        self.path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.path, json.dumps(data, indent=2, ensure_ascii=False) + "\n")

    def project_settings(self) -> dict[str, Any]:
        """The project's profiles as its ``import_profiles`` settings value."""
        return {n: p.to_dict() for n, p in sorted(self.project.items())}

    def match(self, path: str | Path) -> ImportProfile | None:
        """The profile made from a file with the same names row as ``path``, if any.

        Each profile reads the names row with its own layout (encoding, skipped banner),
        so a controller's export is recognised whatever its banner says.
        """
        for profile in self.profiles().values():
            if profile.header and file_header(path, profile.options) == profile.header:
                return profile
        return None


def preview_file(
    path: str | Path, options: ImportOptions | None = None, n_rows: int = 20
) -> CsvTable:
    """The first rows of a record file of any format as the import dialog shows them.

    CSV: :func:`hrt_gui.io.csv_import.preview`. RPC III, TDMS and HDF5: the channels
    (names and units as the file states them) as columns, their first values as cells,
    the mapping detected from the names plus ``options``' explicit one, for the TDMS
    group or HDF5 record the options choose
    (:func:`hrt_gui.io.channel_preview.channel_preview`). Problems that stop an import
    are listed in ``problems``; an unreadable file raises.

    Raises
    ------
    InputError
        Unreadable file, unknown group or record, or an unknown file type.
    """
    from hrt_gui.io.channel_preview import CHANNEL_FILE_SUFFIXES, channel_preview
    from hrt_gui.io.csv_import import preview

    path = Path(path)
    options = options or ImportOptions()
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return preview(path, options.csv, n_rows)
    if suffix not in CHANNEL_FILE_SUFFIXES:
        raise InputError("no preview for this file type", path)
    return channel_preview(
        path, options.csv, n_rows, group=options.group, record_name=options.record_name
    )


def needs_import_choices(path: str | Path) -> bool:
    """Whether a record file needs the import dialog before it is read.

    A CSV not in the project's own form (a controller's export: its layout needs
    confirming); an RPC III or TDMS file whose channel names leave a required channel
    unmapped; a TDMS file of several groups and an HDF5 project (which record?). The
    project's CSV files, HDF5 record files and TDMS files of one recognised group are
    read directly.
    """
    from hrt_gui.io.channel_preview import RPC3_SUFFIXES, TDMS_SUFFIXES, file_choices
    from hrt_gui.io.records import _is_project_csv

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return not _is_project_csv(path)
    try:
        choices = file_choices(path)
        if choices.kind == "record" or len(choices.names) > 1:
            return True
        if suffix in RPC3_SUFFIXES + TDMS_SUFFIXES:
            # Channel names that name no record channel: the user maps them in the dialog.
            return bool(preview_file(path, n_rows=1).problems)
    except InputError:
        return False  # the import itself reports what is wrong
    return False


def file_header(path: str | Path, options: ImportOptions | None = None) -> tuple[str, ...]:
    """The names row of a CSV file as ``options`` read it (empty if it has none).

    For RPC III, TDMS and HDF5 files: the channel names (of the options' group or
    record). Used to find the profile made from a file of the same controller; any
    problem reading the file gives an empty header (the import itself reports it).
    """
    from hrt_gui.io.channel_preview import CHANNEL_FILE_SUFFIXES
    from hrt_gui.io.csv_import import preview

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".csv", *CHANNEL_FILE_SUFFIXES):
        return ()
    try:
        if suffix != ".csv":
            return tuple(preview_file(path, options, n_rows=1).names)
        return tuple(preview(path, (options or ImportOptions()).csv, n_rows=2).names)
    except InputError:
        return ()
