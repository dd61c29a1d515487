"""A German controller export made from a project record (shared by CLI and GUI tests).

The layout of a typical German controller export: a two-line banner, a names row with
units in brackets, a units row, semicolons, decimal commas, latin-1 text (the banner's
"Prüfstand" is not UTF-8) and the load cell's compression-positive sign convention, so
force is written with the opposite sign. The record is resampled to 50 kHz by linear
interpolation, which keeps the drive channel exactly on its values at the drive's own
samples (the drive/record check compares there).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hrt_gui.record import Record

HEADER = "Zeit [ms];Weg [mm];Kraft [kN];Sollwert [V]"
EXPORT_RATE_HZ = 50_000.0


def write_german_export(
    path: Path, record: Record, rate_Hz: float = EXPORT_RATE_HZ, run: int = 1
) -> Path:
    """Write ``record`` as the export described in the module docstring; return ``path``."""
    n = round((record.time_s[-1] - record.time_s[0]) * rate_Hz) + 1
    t = record.time_s[0] + np.arange(n) / rate_Hz
    columns = (
        t * 1e3,
        np.interp(t, record.time_s, record.position_m) * 1e3,
        -np.interp(t, record.time_s, record.force_N) * 1e-3,
        np.interp(t, record.time_s, record.drive_V),
    )
    lines = [
        f"Prüfstand HRT-100;Versuch {run}",
        "Exportiert;17.12.2026",
        HEADER,
        "ms;mm;kN;V",
    ]
    for row in zip(*columns, strict=True):
        lines.append(";".join(f"{value:.9g}".replace(".", ",") for value in row))
    path.write_bytes(("\r\n".join(lines) + "\r\n").encode("latin-1"))
    return path
