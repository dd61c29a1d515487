"""``hrt iterate``: the next drive from the previous drive and the test measured with it."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from hrt_gui.cli.common import (
    add_confirm_full_scale,
    add_import_options,
    bounded_float,
    existing_file,
    read_record_arg,
)
from hrt_gui.cli.defaults import ITERATION_DEFAULTS, METHODS

if TYPE_CHECKING:  # imported where used: `hrt --help` imports no numpy
    import numpy as np

    from hrt_gui.learning.drive_record_check import DriveRecordCheck
    from hrt_gui.learning.history import IterationHistory
    from hrt_gui.learning.model_based.forecast import ShotCheck
    from hrt_gui.learning.safety.checks import DriveLimits, SafetyReport
    from hrt_gui.learning.settings import IterationResult, IterationSettings
    from hrt_gui.model.plant_model import PlantModel
    from hrt_gui.record import DriveSignal, Record

RPC3_SUFFIXES = (".drv", ".rsp", ".tim", ".rpc")
#: The defaults of every option below: the API's (IterationSettings), as literals that a
#: test holds equal to it, so that building the parser needs no numpy.
DEFAULTS = ITERATION_DEFAULTS


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``iterate`` sub-command."""
    parser = subparsers.add_parser(
        "iterate",
        help="compute the next drive from a drive and its record (learning control)",
        description="One learning iteration (paper Sections 4.2 and 5.2). The new drive has"
        " the rate and length of --drive and differs from it only inside the profiling"
        " window. It is checked before it is written; an unsafe drive is refused (exit 2)"
        " unless --clip is given. Records may come from any source: see docs/learning.md.",
    )
    parser.add_argument(
        "--model", type=existing_file, required=True, help="model JSON, or a project .h5"
    )
    parser.add_argument("--drive", type=existing_file, required=True, help="drive D_k played")
    parser.add_argument("--record", type=existing_file, required=True, help="record R_k measured")
    target = parser.add_mutually_exclusive_group(required=True)
    target.add_argument("--velocity", type=bounded_float("velocity"), help="target velocity, m/s")
    target.add_argument("--profile", type=existing_file, help="target CSV time_s,velocity_m_s")
    parser.add_argument(
        "--method",
        choices=METHODS,
        default=DEFAULTS.method,
        help=f"default: {DEFAULTS.method} (beyond the paper; the paper's methods by name)",
    )
    parser.add_argument("--c1", type=bounded_float("c1"), help="load factor c1 (eq. 19)")
    parser.add_argument(
        "--window-before",
        type=bounded_float("window"),
        default=DEFAULTS.window_before_s,
        help=f"profiling window before the test, s (default {DEFAULTS.window_before_s:.3f})",
    )
    parser.add_argument(
        "--window-after",
        type=bounded_float("window"),
        default=DEFAULTS.window_after_s,
        help=f"profiling window after the test, s (default {DEFAULTS.window_after_s:.3f})",
    )
    parser.add_argument(
        "--threshold",
        type=bounded_float("threshold"),
        default=DEFAULTS.force_threshold_N,
        help=f"force threshold of the test, N (default {DEFAULTS.force_threshold_N:g})",
    )
    parser.add_argument(
        "--p",
        type=bounded_float("pole"),
        default=DEFAULTS.p,
        help=f"pole of the low-pass L (eq. 28, default {DEFAULTS.p:g})",
    )
    parser.add_argument(
        "--velocity-fraction",
        type=bounded_float("fraction"),
        default=DEFAULTS.velocity_fraction,
        help="nonlinear-velocity: fraction of the error added to the demand",
    )
    parser.add_argument(
        "--align",
        choices=("time", "drive"),
        default=DEFAULTS.align,
        help="time: record shares the drive's clock; drive: match drive channel",
    )
    parser.add_argument(
        "--time-offset",
        type=bounded_float("offset"),
        default=DEFAULTS.time_offset_s,
        help="record time of the drive's first sample, s (align=time)",
    )
    parser.add_argument(
        "--cutoff",
        type=bounded_float("cutoff"),
        default=DEFAULTS.velocity_cutoff_Hz,
        help="velocity-from-position filter cut-off, Hz (default: the method's, 300 for the"
        " paper's methods, 500 for model-based)",
    )
    parser.add_argument("--limit", type=bounded_float("voltage"), help="user drive limit, V")
    parser.add_argument(
        "--max-slew",
        type=bounded_float("slew"),
        help="slew-rate limit, V/s (default 10000 full scales per second)",
    )
    parser.add_argument(
        "--clip",
        action="store_true",
        help="clip an unsafe drive (and report it) instead of refusing it",
    )
    parser.add_argument(
        "--iteration",
        type=int,
        help="iteration index of --drive (0 = initial); default: from the drive file's"
        " metadata, else 0. Used by nonlinear-then-linear to pick its branch",
    )
    parser.add_argument(
        "--history",
        type=Path,
        metavar="DIR",
        help="iteration history folder: store the drive, its record and the new drive;"
        " the model-based update then learns from the series (earlier forecasts, plant)",
    )
    parser.add_argument("--json", action="store_true", help="print a JSON summary")
    parser.add_argument("-o", "--output", type=Path, required=True, help="drive D_k+1 to write")
    parser.add_argument("--force", action="store_true", help="overwrite an existing file")
    add_confirm_full_scale(parser)
    add_import_options(parser)
    parser.set_defaults(handler=run)


def _read_drive(path: Path) -> DriveSignal:
    try:
        from hrt_gui.io.drives import read_drive
    except ImportError:
        from hrt_gui.io.csv_records import read_drive_csv as read_drive
    return read_drive(path)


def run(args: argparse.Namespace) -> int:
    """Iterate once, check, store in the history, write, and print what was done.

    Order (nothing half-done on failure): read and validate every input (the history
    too) and check that the record belongs to the drive; compute; store the new drive in
    the history; publish the drive file. When publishing fails the history is put back.
    """
    import numpy as np

    from hrt_gui.cli.plausibility_checks import read_model_for_learning
    from hrt_gui.errors import InputError, UnsafeDriveError
    from hrt_gui.learning.methods import iterate
    from hrt_gui.learning.paper.initial import read_target_profile
    from hrt_gui.learning.plausibility import check_target_in_table
    from hrt_gui.learning.safety.checks import DriveLimits, no_safe_drive_reason
    from hrt_gui.learning.safety.gate import write_checked_drive
    from hrt_gui.learning.settings import (
        DEFAULT_SLEW_FULL_SCALES_PER_S,
        METRIC_VELOCITY_CUTOFF_HZ,
        IterationSettings,
    )
    from hrt_gui.signals.metrics import metric_label

    model = read_model_for_learning(args.model, confirmed_full_scale_V=args.confirm_full_scale)
    drive = _read_drive(args.drive)
    if args.iteration is not None:
        if args.iteration < 0:
            raise InputError("must not be negative", location="--iteration")
        drive.metadata["iteration"] = str(args.iteration)
    record = read_record_arg(args.record, args)
    settings = IterationSettings(
        method=args.method,
        c1=args.c1,
        window_before_s=args.window_before,
        window_after_s=args.window_after,
        force_threshold_N=args.threshold,
        p=args.p,
        velocity_fraction=args.velocity_fraction,
        velocity_cutoff_Hz=args.cutoff,
        align=args.align,
        time_offset_s=args.time_offset,
    )
    full_scale = model.machine.drive_full_scale
    limits = DriveLimits(
        full_scale_V=full_scale,
        user_limit_V=args.limit,
        max_slew_V_s=args.max_slew or DEFAULT_SLEW_FULL_SCALES_PER_S * full_scale,
        full_scale_confirmed=args.confirm_full_scale is not None,
    )
    target_time = None
    target: float | np.ndarray = 0.0 if args.velocity is None else args.velocity
    if args.profile is not None:
        target_time, target = read_target_profile(args.profile)
    check_target_in_table(model, target, "--profile" if args.profile else "--velocity")
    _check_output(args.output, args.force)
    history = parent = None
    series_note = ""
    if args.history is not None:
        history, parent = _open_history(args.history, limits, drive)
        if args.method == "model-based":
            from hrt_gui.learning.series import series_settings

            series = series_settings(history, parent, model, drive, record, target, settings)
            settings, series_note = series.settings, series.summary()
    result = iterate(
        args.method,
        model,
        drive,
        record,
        target,
        settings,
        limits=limits,
        clip=False,  # clipping, if asked, happens (and is reported) when writing
        target_time_s=target_time,
    )  # checks first that the record was made with the drive (refused: exit 2)
    if not result.safety.ok and not args.clip:
        raise UnsafeDriveError(no_safe_drive_reason(drive, limits, result.safety), str(args.output))
    pair: DriveRecordCheck = result.drive_record
    template = (
        args.drive
        if (
            args.output.suffix.lower() in RPC3_SUFFIXES
            and args.drive.suffix.lower() in RPC3_SUFFIXES
        )
        else None
    )
    if history is None:
        written, report = write_checked_drive(
            args.output,
            result.drive,
            drive,
            result.window,
            limits,
            clip=args.clip,
            overwrite=args.force,
            template=template,
            machine_source=args.model,
        )
    else:
        with history.transaction():
            stored, report = _store(
                history, parent, drive, record, result, settings, clip=args.clip
            )
            # The stored drive passed the gate (clipped if asked): publish exactly it.
            written, _ = write_checked_drive(
                args.output,
                stored,
                drive,
                result.window,
                limits,
                overwrite=args.force,
                template=template,
                machine_source=args.model,
            )
    for reason in pair.warnings:
        print(f"warning: {pair.record_source} with {pair.drive_source}: {reason}", file=sys.stderr)
    if result.safety.projected:
        print(
            "warning: the drive limits shaped this update (the safe drive nearest to it was"
            " written): " + "; ".join(result.safety.projected),
            file=sys.stderr,
        )
    change = written.drive_V - drive.drive_V
    shot_check = _shot_check(model, drive, record, written, target, settings, result, target_time)
    summary = {
        "output": str(args.output),
        "method": result.method,
        "requested_method": args.method,
        "window_s": list(result.window),
        "record_metrics": result.metrics,
        "record_metric": f"eq. 35, {METRIC_VELOCITY_CUTOFF_HZ:.0f} Hz",
        "max_change_V": float(np.max(np.abs(change))),
        "safety": report.summary(),
        "clipped": report.clipped,
        "limits_applied": result.safety.projected,
        "drive_record_check": pair.to_dict(),
        **{k: v for k, v in result.details.items() if isinstance(v, int | float | str)},
    }
    if series_note:
        summary["series"] = series_note
    # What the update that made the played drive forecast for this record (history only).
    forecast_before = (
        None if history is None or parent is None else history.entry(parent).forecast_e_max_test_m_s
    )
    if forecast_before is not None:
        summary["record_forecast_e_max_test_m_s"] = forecast_before
    if shot_check is not None:
        summary["check_before_shot"] = shot_check.to_dict()
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"wrote {args.output} ({written.n_samples} samples at {written.sample_rate_Hz:g} Hz)")
    print(f"method          {result.method} (requested {args.method})")
    print(f"window          {result.window[0] * 1e3:.3f} ms to {result.window[1] * 1e3:.3f} ms")
    # The reported figures (over the test, and eq. 35 at 500 Hz, as hrt metrics), whatever
    # the method filters.
    metric = metric_label(METRIC_VELOCITY_CUTOFF_HZ)
    print(f"record e_max over the test (hit to break) {result.metrics['e_max_test_m_s']:.4f} m/s")
    if forecast_before is not None:
        print(f"  forecast of it by the update that made the drive {forecast_before:.4f} m/s")
    print(f"record e_max {metric}  {result.metrics['e_max_m_s']:.4f} m/s")
    print(f"record e_mean {metric} {result.metrics['e_mean_m_s']:.4f} m/s")
    print(f"max change      {summary['max_change_V']:.4f} V")
    if series_note:
        print(f"series          {series_note}")
    plant_line = _forecast_plant_line(result.details, model)
    if plant_line:
        print(f"forecast plant  {plant_line}")
    if result.details.get("stall_note"):
        # Otherwise the operator sees a drive from an update that found nothing to change.
        print(f"update          {result.details['stall_note']}")
    print(f"record offset   {result.details['time_offset_s'] * 1e3:.4f} ms")
    print(f"safety          {report.summary()}")
    print(f"drive/record    {_pair_summary(pair)}")
    if shot_check is not None:
        print("check before the shot:")
        for line in shot_check.summary_lines():
            print(f"  {line}")
    return 0


def _forecast_plant_line(details: dict, model: PlantModel) -> str | None:
    """The model-based update's forecast plant and what it re-fitted to the last test."""
    plant = details.get("plant")
    if plant is None:
        return None
    refits = []
    if plant == "linear" and details.get("adapted"):
        refits.append(f"c1 {details['adapted_c1']:.3g}")
    scale = details.get("adapted_mass_scale", 1.0)
    if plant == "nonlinear" and scale != 1.0:
        mass = model.machine.M
        refits.append(f"moving mass {scale * mass:.1f} kg (model {mass:.1f} kg)")
    if not refits:
        return f"{plant}, the model as identified"
    return f"{plant}, re-fitted to the last test: " + ", ".join(refits)


def _shot_check(
    model: PlantModel,
    drive: DriveSignal,
    record: Record,
    written: DriveSignal,
    target: float | np.ndarray,
    settings: IterationSettings,
    result: IterationResult,
    target_time: np.ndarray | None,
) -> ShotCheck | None:
    """The model's convergence check and forecast for the drive just written.

    Only the linear and model-based updates have a per-frequency learning operator L
    whose |1 - L·G| means something; the nonlinear methods get no check.
    """
    from hrt_gui.learning.methods import CHECKED_METHODS
    from hrt_gui.learning.model_based.forecast import check_before_shot

    if result.method not in CHECKED_METHODS:
        return None
    return check_before_shot(
        model,
        drive,
        record,
        written,
        target,
        settings,
        method=result.method,
        target_time_s=target_time,
        trial=result.trial,
        break_split=bool(result.details.get("break_split", False)),
    )


def _pair_summary(pair: DriveRecordCheck) -> str:
    """One line for the drive/record check."""
    if pair.max_difference_V is None:
        return f"{pair.status}: not compared (no drive channel)"
    return (
        f"{pair.status}: drive channel within {pair.max_difference_V:.2g} V"
        f" (tolerance {pair.tolerance_V:.2g} V), record time minus drive time"
        f" {pair.lag_s * 1e3:.3f} ms"
    )


def _check_output(path: Path, force: bool) -> None:
    """Refuse an output that cannot be written before anything is stored."""
    from hrt_gui.errors import InputError
    from hrt_gui.io.drives import DRIVE_EXTENSIONS

    suffix = path.suffix.lower()
    if suffix not in DRIVE_EXTENSIONS:
        raise InputError(
            f"unknown drive file type {suffix or '(none)'!r};"
            f" use one of {', '.join(DRIVE_EXTENSIONS)}",
            path,
        )
    if path.exists() and not force:
        raise InputError("drive file exists (use --force to overwrite)", path)


def _open_history(
    folder: Path, limits: DriveLimits, drive: DriveSignal
) -> tuple[IterationHistory, int | None]:
    """The history, validated, and the entry holding ``drive`` (None: not stored yet)."""
    import numpy as np

    from hrt_gui.learning.history import IterationHistory

    history = IterationHistory(folder, limits)
    history.validate()
    for entry in reversed(history.entries):
        stored = history.drive(entry.index)
        if stored.n_samples == drive.n_samples and np.array_equal(stored.drive_V, drive.drive_V):
            return history, entry.index
    return history, None


def _store(
    history: IterationHistory,
    parent: int | None,
    drive: DriveSignal,
    record: Record,
    result: IterationResult,
    settings: IterationSettings,
    *,
    clip: bool,
) -> tuple[DriveSignal, SafetyReport]:
    """Record this iteration in the history: the drive played (if new), its record and
    the new drive, checked by the drive gate. Returns the new drive as stored."""
    if parent is None:
        parent = history.add_drive(drive, note=f"imported from {drive.source}")[0].index
    history.attach_record(parent, record, result.metrics)
    forecast = result.details.get("forecast_e_max_test_m_s")
    forecast_m_s = (
        float(forecast) if isinstance(forecast, float) and math.isfinite(forecast) else None
    )
    entry, report = history.add_drive(
        result.drive,
        parent=parent,
        settings=settings,
        window=result.window,
        method=result.method,
        clip=clip,
        # The series' ratio test, forecast plant and change agreement read them
        # (learning/series.py).
        forecast_e_max_test_m_s=forecast_m_s,
        forecast_velocity_m_s=None if forecast_m_s is None else result.predicted_velocity,
    )
    return history.drive(entry.index), report
