"""Figure 6-like pictures of a Table 1 run: CSV curves always, PNGs when matplotlib exists.

matplotlib is not a dependency of hrt_gui (the GUI plots with pyqtgraph); when it is
importable the PNGs are drawn with its non-interactive Agg backend, otherwise only the
CSV curves are written and the caller is told so.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from hrt_gui.experiments.table1 import METHOD_LABELS, Table1Result, case_label, curves
from hrt_gui.io.atomic import atomic_write_bytes, atomic_write_text
from hrt_gui.io.csv_records import rows_text


def _slug(text: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in text).strip("_").replace("__", "_")


def write_figures(result: Table1Result, folder: str | Path) -> tuple[list[Path], str | None]:
    """Write ``<case>_<method>.csv`` (and ``.png``) for every case and method.

    Returns
    -------
    (paths, message)
        Files written, and a note when PNGs were skipped (``None`` otherwise).
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    try:
        import matplotlib

        matplotlib.use("Agg")
        from matplotlib.figure import Figure
    except ImportError:
        Figure = None
    written: list[Path] = []
    for case_index, (velocity, force) in enumerate(result.config.cases):
        case = case_label(velocity, force)
        for method in result.runs:
            data = curves(result, method, case_index)
            name = f"{_slug(case)}_{_slug(method)}"
            buffer = io.StringIO()
            buffer.write(f"# case: {case}\n# method: {METHOD_LABELS[method]}\n")
            buffer.write(",".join(data) + "\n")
            buffer.write(rows_text(np.column_stack(list(data.values()))))
            path = folder / f"{name}.csv"
            atomic_write_text(path, buffer.getvalue())
            written.append(path)
            if Figure is None:
                continue
            figure = Figure(figsize=(7.0, 5.0), dpi=100)
            top, bottom = figure.subplots(2, 1, sharex=True)
            t_ms = data["time_s"] * 1e3
            runs = len(result.runs[method][case_index])
            for k in range(runs):
                label = "initial" if k == 0 else f"iteration {k}"
                top.plot(t_ms, data[f"velocity_m_s_run{k}"], label=label, linewidth=1.0)
                bottom.plot(t_ms, data[f"force_N_run{k}"] / 1e3, label=label, linewidth=1.0)
            top.axhline(velocity, color="black", linewidth=0.6, linestyle="--")
            top.set_ylabel("velocity (m/s)")
            bottom.set_ylabel("force (kN)")
            bottom.set_xlabel("time (ms)")
            top.set_title(f"{case}: {METHOD_LABELS[method]}")
            top.legend(fontsize=7, loc="lower left")
            loaded = np.flatnonzero(data["force_N_run0"] > 1000.0)
            if loaded.size:
                top.set_xlim(t_ms[loaded[0]] - 10.0, t_ms[loaded[-1]] + 10.0)
            png = io.BytesIO()
            figure.savefig(png, format="png")
            path = folder / f"{name}.png"
            atomic_write_bytes(path, png.getvalue())
            written.append(path)
    message = None if Figure is not None else "matplotlib is not installed: wrote CSV curves only"
    return written, message
