"""Writing drives: the one gate every drive passes on its way to disk.

A drive file is played by a 100 kN machine, so what is judged is what will be on disk,
not the floating-point drive it came from. :func:`write_checked_drive`, for every writer
(CLI ``iterate``, ``drive``, ``warm-start``, ``convert --drive``; GUI export, iteration
history and its restore; warm start):

1. picks the file's encoding (:func:`hrt_gui.io.drives.drive_encoding`): CSV, or RPC III
   int16 with the file's scale or float32, channel in V or mV (other units refused). The
   full scale is the machine's (``limits.full_scale_V``, from the model), never a drive's
   metadata; an int16 template must have the same full scale, or it is refused naming
   both files;
2. checks the drive in volts (:func:`~hrt_gui.learning.safety.checks.check_drive`); an unsafe
   drive is refused, or clipped when the caller asked for it (``--clip``): clipped to
   limits tightened by the encoding's rounding, so that quantising cannot push a clipped
   sample back over a limit;
3. converts to the file's units and quantises: the exact bytes of the file;
4. decodes those bytes back to volts, independently of step 3, and checks the decoded
   drive again against the same limits: finite; within full scale and the user limit;
   slew; outside the profiling window bit-identical to the previous drive *as it is on
   disk* in this encoding (the previous drive encoded and decoded the same way: its own
   file when it was written in this format, and otherwise the nearest the file can hold,
   at most half a count or a float32 rounding away); no step at the window edges, which
   are checked also where the window covers the start or the end of the drive;
5. only then writes exactly those bytes atomically
   (:func:`hrt_gui.io.drives.write_encoded_drive`).

A drive that fails is refused with :class:`~hrt_gui.errors.UnsafeDriveError` and nothing
is written; an existing file is replaced only with ``overwrite=True``.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from hrt_gui.errors import InputError, UnsafeDriveError
from hrt_gui.io.drives import (
    DT_RTOL,
    DriveEncoding,
    drive_encoding,
    template_full_scale_V,
    write_encoded_drive,
)
from hrt_gui.io.rpc3 import Rpc3File
from hrt_gui.learning.safety.checks import DriveLimits, SafetyReport, check_drive, clip_drive
from hrt_gui.record import DriveSignal

#: Relative tolerance between an int16 template's full scale and the machine's (the
#: template's scale is written with ten significant digits).
FULL_SCALE_RTOL = 1e-6


def gate_encoding(
    path: str | Path,
    drive: DriveSignal,
    limits: DriveLimits,
    *,
    template: str | Path | Rpc3File | dict[str, str] | None = None,
    float32: bool = False,
    machine_source: str | Path | None = None,
) -> DriveEncoding:
    """The encoding of a drive file, with the template's full scale checked.

    Raises
    ------
    InputError
        Unknown extension or unit, a template whose ``DELTA_T`` or int16 full scale
        differs from the drive's and the machine's (naming the template and
        ``machine_source``).
    """
    path = Path(path)
    encoding = drive_encoding(
        path, drive.dt_s, template=template, full_scale_V=limits.full_scale_V, float32=float32
    )
    if template is not None and encoding.header is not None:
        template_fs = template_full_scale_V(template)
        if template_fs is not None and not math.isclose(
            template_fs, limits.full_scale_V, rel_tol=FULL_SCALE_RTOL
        ):
            name = template.source if isinstance(template, Rpc3File) else template
            machine = machine_source or "the machine"
            raise InputError(
                f"template {name} has drive full scale {template_fs:.6g} V, the machine"
                f" ({machine}) {limits.full_scale_V:.6g} V; they must agree",
                path,
            )
    return encoding


def _tightened(limits: DriveLimits, encoding: DriveEncoding, dt_s: float) -> DriveLimits:
    """Limits shrunk by the encoding's rounding, for clipping before quantisation."""
    amplitude = limits.amplitude_V
    resolution = encoding.resolution_V(amplitude)
    if resolution == 0.0:
        return limits
    tight_amplitude = amplitude - resolution
    slew = limits.max_slew_V_s
    tight_slew = None if slew is None else slew - 2.0 * resolution / dt_s
    if tight_amplitude <= 0 or (tight_slew is not None and tight_slew <= 0):
        return limits
    return dataclasses.replace(
        limits,
        user_limit_V=tight_amplitude,
        max_slew_V_s=tight_slew,
        full_scale_confirmed=True,  # the bound was checked when ``limits`` was made
    )


def _decoded(encoding: DriveEncoding, data: bytes, like: DriveSignal, source: str) -> DriveSignal:
    """The drive held by ``data``, on the time axis of ``like`` (the drive it encodes).

    The window is judged on the drive's own time axis; the file's (``DELTA_T`` with seven
    digits) is checked to agree with it.
    """
    decoded = encoding.decode(data, source)
    if decoded.n_samples != like.n_samples:
        raise UnsafeDriveError(
            f"file would hold {decoded.n_samples} samples, the drive has {like.n_samples}",
            source,
        )
    if not math.isclose(decoded.dt_s, like.dt_s, rel_tol=DT_RTOL):
        raise UnsafeDriveError(
            f"file sample interval {decoded.dt_s:.6E} s differs from the drive's {like.dt_s:.6E} s",
            source,
        )
    return DriveSignal(like.time_s, decoded.drive_V, dict(like.metadata), source)


def _encode_and_check(
    encoding: DriveEncoding,
    drive: DriveSignal,
    reference: DriveSignal | None,
    window: tuple[float, float] | None,
    limits: DriveLimits,
    source: str,
) -> tuple[bytes, DriveSignal, SafetyReport]:
    """Encode, decode the bytes again and check what they hold (steps 3–4)."""
    data = encoding.encode(drive)
    on_disk = _decoded(encoding, data, drive, source)
    return data, on_disk, check_drive(on_disk, reference, window, limits)


def encode_checked_drive(
    path: str | Path,
    drive: DriveSignal,
    previous: DriveSignal | None,
    window: tuple[float, float] | None,
    limits: DriveLimits,
    encoding: DriveEncoding,
    *,
    clip: bool = False,
) -> tuple[bytes, DriveSignal, SafetyReport]:
    """The bytes of a safe drive file and the drive they hold (steps 2–4 of the module).

    Returns
    -------
    (bytes, DriveSignal, SafetyReport)
        The file's bytes, the drive decoded from them (V, with ``drive``'s time axis and
        metadata) and the report of the check of that decoded drive.

    Raises
    ------
    UnsafeDriveError
        The drive, or what the file would hold, fails a check (after clipping, if asked).
    """
    source = str(path)
    reference = None
    if previous is not None:
        try:
            reference = _decoded(encoding, encoding.encode(previous), previous, source)
        except UnsafeDriveError as exc:
            raise UnsafeDriveError(
                f"the previous drive cannot be held by this file ({exc.reason})", source
            ) from None
    report = check_drive(drive, previous, window, limits)
    if not report.ok and not clip:
        report.raise_if_unsafe(source)
    if report.ok:
        data, on_disk, final = _encode_and_check(encoding, drive, reference, window, limits, source)
        if final.ok:
            return data, on_disk, final
        if not clip:
            # Safe in volts, unsafe once rounded to the file's resolution: say so.
            final.problems.append(
                f"after rounding to the file's {encoding.data_type.lower()} resolution"
                " (write it with clipping, or as .csv)"
            )
            final.raise_if_unsafe(source)
    clipped, clip_report = clip_drive(
        drive, previous, window, _tightened(limits, encoding, drive.dt_s)
    )
    data, on_disk, final = _encode_and_check(encoding, clipped, reference, window, limits, source)
    final.clipped = clip_report.clipped
    final.raise_if_unsafe(source)
    return data, on_disk, final


def write_checked_drive(
    path: str | Path,
    drive: DriveSignal,
    previous: DriveSignal | None,
    window: tuple[float, float] | None,
    limits: DriveLimits,
    *,
    clip: bool = False,
    overwrite: bool = False,
    template: str | Path | Rpc3File | dict[str, str] | None = None,
    float32: bool = False,
    machine_source: str | Path | None = None,
) -> tuple[DriveSignal, SafetyReport]:
    """Check what a drive file will hold and write it; refuse an unsafe one.

    Parameters
    ----------
    path
        Destination; the extension picks the format (``.csv``, ``.drv``/``.rsp`` RPC III).
    drive, previous, window, limits
        As :func:`hrt_gui.learning.safety.checks.check_drive`; ``previous`` is the drive as read
        from its file.
    clip
        Clip an unsafe drive (and report what was clipped) instead of refusing it.
    overwrite
        Replace an existing file.
    template
        RPC III: the previous drive file whose header the new file keeps.
    float32
        RPC III: float32 samples instead of int16 counts.
    machine_source
        Where ``limits.full_scale_V`` came from (the model file), for messages.

    Returns
    -------
    (DriveSignal, SafetyReport)
        The drive as written (decoded from the file's bytes) and the report of its check.

    Raises
    ------
    UnsafeDriveError
        The drive or the file's content fails the check (after clipping, if asked);
        nothing is written.
    InputError
        The file exists and ``overwrite`` is false, the format or unit cannot be written,
        or the template disagrees with the drive or the machine.
    """
    path = Path(path)
    if not overwrite and path.exists():
        raise InputError("drive file exists (use --force to overwrite)", path)
    encoding = gate_encoding(
        path, drive, limits, template=template, float32=float32, machine_source=machine_source
    )
    data, on_disk, report = encode_checked_drive(
        path, drive, previous, window, limits, encoding, clip=clip
    )
    write_encoded_drive(path, data, overwrite=overwrite)
    return on_disk, report
