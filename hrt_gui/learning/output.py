"""Writing drives: the only way the learning package puts a drive on disk.

Every drive goes through :func:`hrt_gui.learning.safety.ensure_safe` first; a drive
that fails is refused with :class:`~hrt_gui.errors.UnsafeDriveError` (or clipped when the
caller asked for it, and still refused if clipping cannot make it safe). The file format
follows the extension (:func:`hrt_gui.io.drives.write_drive`: ``.csv`` or RPC III); an
existing file is replaced only with ``overwrite=True``.
"""

from __future__ import annotations

from pathlib import Path

from hrt_gui.learning.safety import DriveLimits, SafetyReport, ensure_safe
from hrt_gui.record import DriveSignal


def _write(path: Path, drive: DriveSignal, overwrite: bool, template: str | Path | None) -> None:
    try:
        from hrt_gui.io.drives import write_drive
    except ImportError:  # pragma: no cover - the IO package predates this one in releases
        from hrt_gui.errors import InputError
        from hrt_gui.io.csv_records import write_drive_csv

        if path.suffix.lower() != ".csv":
            raise InputError("only .csv drives can be written by this installation", path) from None
        if not overwrite and path.exists():
            raise InputError("drive file exists (use --force to overwrite)", path) from None
        write_drive_csv(path, drive, overwrite=overwrite)
        return
    write_drive(path, drive, template=template, overwrite=overwrite)


def write_checked_drive(
    path: str | Path,
    drive: DriveSignal,
    previous: DriveSignal | None,
    window: tuple[float, float] | None,
    limits: DriveLimits,
    *,
    clip: bool = False,
    overwrite: bool = False,
    template: str | Path | None = None,
) -> tuple[DriveSignal, SafetyReport]:
    """Check a drive and write it; refuse an unsafe one.

    Parameters
    ----------
    path
        Destination; the extension picks the format (``.csv``, ``.drv``/``.rsp`` RPC III).
    drive, previous, window, limits
        As :func:`hrt_gui.learning.safety.check_drive`.
    clip
        Clip an unsafe drive (and report what was clipped) instead of refusing it.
    overwrite
        Replace an existing file.
    template
        RPC III: the previous drive file whose header the new file keeps.

    Returns
    -------
    (DriveSignal, SafetyReport)
        The drive actually written (clipped or not) and its report.

    Raises
    ------
    UnsafeDriveError
        The drive fails the safety check (after clipping, if asked); nothing is written.
    InputError
        The file exists and ``overwrite`` is false, or the format cannot be written.
    """
    path = Path(path)
    safe, report = ensure_safe(drive, previous, window, limits, clip=clip, source=str(path))
    _write(path, safe, overwrite, template)
    return safe, report
