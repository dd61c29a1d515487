"""``hrt metrics``: the velocity errors e_max and e_mean of a record (eq. 35)."""

from __future__ import annotations

import argparse
import json

from hrt_gui.cli.common import add_import_options, bounded_float, existing_file, read_record_arg
from hrt_gui.cli.defaults import DEFAULT_FORCE_THRESHOLD_N, DEFAULT_VELOCITY_CUTOFF_HZ


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``metrics`` sub-command."""
    parser = subparsers.add_parser(
        "metrics",
        help="velocity tracking errors e_max / e_mean of a record (eq. 35)",
        description="Velocity errors over the samples whose force exceeds the threshold, "
        "and the same up to the fracture (the load cell's ringing after it excluded). "
        "Velocity is derived from position by a zero-phase Butterworth filter.",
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
    from hrt_gui.signals.metrics import metric_label, record_errors

    record = read_record_arg(args.record, args)
    # The LVDT velocity as the paper's metrics use it, even where a velocity channel exists.
    velocity = record_velocity(record, args.cutoff, channel=False)
    metrics, loading = record_errors(
        record.time_s, velocity, args.velocity, record.force_N, args.threshold, str(args.record)
    )
    if args.json:
        print(
            json.dumps(
                {
                    "record": str(args.record),
                    "target_velocity_m_s": args.velocity,
                    "metric": metric_label(args.cutoff),
                    "velocity_cutoff_Hz": args.cutoff,
                    **metrics.as_dict(),
                    "to_fracture": loading.as_dict(),
                },
                indent=2,
            )
        )
        return 0
    print(f"record          {args.record}")
    print(f"target velocity {args.velocity:.4g} m/s")
    print(f"{'e_max ' + metric_label(args.cutoff):<24}{metrics.e_max_m_s:.4f} m/s")
    print(f"{'e_mean ' + metric_label(args.cutoff):<24}{metrics.e_mean_m_s:.4f} m/s")
    print(
        f"test window     {metrics.window_start_s * 1e3:.3f} ms"
        f" to {metrics.window_end_s * 1e3:.3f} ms"
    )
    print(f"samples used    {metrics.n_samples}")
    # The paper's "test" ends at the break; eq. 35 also counts the ringing after it.
    print(
        f"to fracture     e_max {loading.e_max_m_s:.4f} m/s, e_mean {loading.e_mean_m_s:.4f} m/s"
        f" up to {loading.window_end_s * 1e3:.3f} ms ({loading.n_samples} samples)"
    )
    return 0
