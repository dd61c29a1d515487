"""``hrt metrics``: e_max and e_mean of a record over the test (hit to break) and by eq. 35."""

from __future__ import annotations

import argparse
import json
import math

from hrt_gui.cli.common import add_import_options, bounded_float, existing_file, read_record_arg
from hrt_gui.cli.defaults import DEFAULT_FORCE_THRESHOLD_N, DEFAULT_VELOCITY_CUTOFF_HZ


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``metrics`` sub-command."""
    parser = subparsers.add_parser(
        "metrics",
        help="velocity tracking errors e_max / e_mean of a record (test and eq. 35)",
        description="Velocity errors over the test itself, from the hit (force above the "
        "threshold) to the break, and by eq. 35 as written (every sample above the "
        "threshold, the load cell's ringing after the break included); the post-break "
        "overshoot. Velocity is derived from position by a zero-phase Butterworth filter.",
    )
    parser.add_argument(
        "--record", type=existing_file, required=True, help="record file (.csv, .h5, .rsp, .tdms)"
    )
    parser.add_argument(
        "--velocity",
        type=bounded_float("velocity"),
        required=True,
        help="target velocity, m/s",
    )
    parser.add_argument(
        "--threshold",
        type=bounded_float("threshold"),
        default=DEFAULT_FORCE_THRESHOLD_N,
        help="force threshold of the test window, N (default 1000)",
    )
    parser.add_argument(
        "--cutoff",
        type=bounded_float("cutoff"),
        default=DEFAULT_VELOCITY_CUTOFF_HZ,
        help="velocity filter cut-off, Hz (default 500)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_import_options(parser)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Compute and print the metrics."""
    from hrt_gui.signals.filters import record_velocity
    from hrt_gui.signals.metrics import metric_label, trial_errors

    record = read_record_arg(args.record, args)
    # The LVDT velocity as the paper's metrics use it, even where a velocity channel exists.
    velocity = record_velocity(record, args.cutoff, channel=False)
    errors = trial_errors(
        record.time_s, velocity, args.velocity, record.force_N, args.threshold, str(args.record)
    )
    test, eq35 = errors.hit_to_break, errors.eq35
    if args.json:
        print(
            json.dumps(
                {
                    "record": str(args.record),
                    "target_velocity_m_s": args.velocity,
                    "metric": metric_label(args.cutoff),
                    "velocity_cutoff_Hz": args.cutoff,
                    "test": test.as_dict(),
                    "eq35": eq35.as_dict(),
                    "post_break_overshoot_m_s": _finite(errors.post_break_overshoot_m_s),
                    "fracture_s": errors.fracture.break_s if errors.fracture.broke else None,
                },
                indent=2,
            )
        )
        return 0
    print(f"record                   {args.record}")
    print(f"target velocity          {args.velocity:.4g} m/s")
    print(f"velocity                 from position, zero-phase Butterworth {args.cutoff:g} Hz")
    # The headline: the test itself, from the hit to the break (the paper's "test").
    print(
        f"e_max over the test      {test.e_max_m_s:.4f} m/s"
        f"   hit {test.window_start_s * 1e3:.3f} ms to break {test.window_end_s * 1e3:.3f} ms"
        f" ({test.n_samples} samples)"
    )
    print(f"e_mean over the test     {test.e_mean_m_s:.4f} m/s")
    # Eq. 35 as written also counts the load cell's ringing above the threshold after the break.
    print(
        f"e_max eq. 35 as written  {eq35.e_max_m_s:.4f} m/s   {eq35.window_start_s * 1e3:.3f} ms"
        f" to {eq35.window_end_s * 1e3:.3f} ms ({eq35.n_samples} samples above"
        f" {args.threshold:g} N)"
    )
    print(f"e_mean eq. 35 as written {eq35.e_mean_m_s:.4f} m/s")
    overshoot = errors.post_break_overshoot_m_s
    if math.isfinite(overshoot):
        print(f"post-break overshoot     {overshoot:+.4f} m/s   peak within 10 ms of the break")
    return 0


def _finite(value: float) -> float | None:
    """JSON has no NaN: a figure that does not exist is null."""
    return value if math.isfinite(value) else None
