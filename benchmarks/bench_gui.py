"""GUI responsiveness, offscreen.

* ``edit → repainted overlay``: a model parameter is edited through its spin box on a
  100k-sample square-wave record; timed until the overlay widget has repainted
  synchronously. Baseline: the core work alone (``simulate_linear`` + the measurement
  filter on the same record), so the ratio shows the GUI's own overhead.
* ``event-loop stall``: the longest gap between 2 ms timer ticks on the GUI thread while
  the full identification of Section 4.3 (:func:`hrt_gui.identification.pipeline.identify`)
  runs in the worker. Baseline: the same timer on an idle event loop.
* ``open + draw 10M samples``: a 10-million-sample HDF5 record is read, added to the
  calibration step and drawn (measured velocity, model, residual; the model simulated
  at full resolution). Baseline: reading the file alone. The window was created first,
  as in use, so the compiled overlay code it loads in the background at start-up is
  loaded (about 0.4 s of numba start-up the first import would otherwise pay).

Run with ``QT_QPA_PLATFORM=offscreen .venv/bin/python -m benchmarks gui``.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import numpy as np

from benchmarks.common import Result


def _app():
    from PySide6.QtCore import QCoreApplication, QSettings, QStandardPaths

    from hrt_gui.gui.app import create_application

    app = create_application()
    QCoreApplication.setOrganizationName("hrt_gui_bench")
    QStandardPaths.setTestModeEnabled(True)
    QSettings.setDefaultFormat(QSettings.Format.IniFormat)
    QSettings.setPath(
        QSettings.Format.IniFormat, QSettings.Scope.UserScope, tempfile.mkdtemp(prefix="hrt-bench")
    )
    from hrt_gui.gui import crash

    crash.set_interactive(False)
    return app


def _window():
    from hrt_gui.gui.main_window import MainWindow

    window = MainWindow()
    window.ask_before_close = False
    window.resize(1400, 860)
    window.show()
    return window


def _dispose(window) -> None:
    from PySide6.QtCore import QCoreApplication, QEvent, QThreadPool

    window.cancel_all()
    QThreadPool.globalInstance().waitForDone(60000)
    window.close()
    window.deleteLater()
    QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)


def _square_wave_record(n: int):
    """A synthetic square-wave test of ``n`` samples at 10 kHz (drive ±20 % around 2.5 m/s)."""
    from hrt_gui.record import Record

    fs = 10_000.0
    t = np.arange(n) / fs
    drive = 1.34 * (1.0 + 0.2 * np.sign(np.sin(2 * np.pi * 40.0 * t)))
    velocity = 2.5 * (1.0 + 0.2 * np.sign(np.sin(2 * np.pi * 40.0 * (t - 0.004))))
    position = np.cumsum(velocity) / fs
    return Record(
        t, drive, position, np.zeros(n), metadata={"mean_velocity_m_s": "2.5"}, source="bench"
    )


def bench_edit_to_repaint() -> list[Result]:
    """Parameter edit to repainted overlay, 100k samples."""
    from PySide6.QtWidgets import QApplication

    from hrt_gui.gui import backend
    from hrt_gui.gui.demo import build_demo

    app = _app()
    window = _window()
    demo = build_demo()
    record = _square_wave_record(100_000)
    records = {"bench": ("square_wave", record)}
    window.session.replace(demo.machine, records, demo.model)
    panel = window.panels["square-wave"]
    window.tabs.setCurrentWidget(panel)
    app.processEvents()
    spin = panel.spins["zeta21"]
    times = []
    base = spin.value()
    for i in range(15):
        start = time.perf_counter()
        spin.setValue(base * (1.0 + 0.01 * (i + 1)))
        panel.overlay.graphics.viewport().repaint()
        times.append(time.perf_counter() - start)
        QApplication.processEvents()
    assert panel.overlay.model_curves[0].yData.size == 100_000
    model = window.session.model
    core = []
    for _ in range(5):
        start = time.perf_counter()
        backend.simulate_model_velocity(model, record, use_force=False)
        core.append(time.perf_counter() - start)
    _dispose(window)
    value = statistics.median(times[3:]) * 1e3  # first edits include JIT/cache warm-up
    return [
        Result(
            "gui: parameter edit -> repainted overlay (100k samples, median)",
            value,
            "ms",
            "model simulation + filter alone",
            min(core) * 1e3,
            "<= 30 ms",
            value <= 30.0,
            note=f"worst {max(times[3:]) * 1e3:.1f} ms",
        )
    ]


def _longest_gap(app, until, interval_ms: int = 2, timeout_s: float = 120.0) -> float:
    """Longest gap (ms) between ticks of a ``interval_ms`` timer until ``until()`` holds.

    The loop is a real :class:`QEventLoop` (idle in Qt's C++ code, not polling from
    Python), so the worker thread gets the interpreter as it would in the application.
    """
    from PySide6.QtCore import QEventLoop, QTimer

    ticks: list[float] = []
    loop = QEventLoop()
    deadline = time.perf_counter() + timeout_s

    def tick() -> None:
        ticks.append(time.perf_counter())
        if until() or ticks[-1] > deadline:
            loop.quit()

    timer = QTimer()
    timer.setInterval(interval_ms)
    timer.timeout.connect(tick)
    timer.start()
    loop.exec()
    timer.stop()
    if len(ticks) < 2:
        return float("nan")
    return float(np.max(np.diff(ticks))) * 1e3


def bench_event_loop_stall() -> list[Result]:
    """Longest GUI-thread stall while the full identification runs in the worker."""
    from hrt_gui.gui.demo import build_demo

    app = _app()
    window = _window()
    window.load_demo(build_demo())
    app.processEvents()
    done = []
    window.identified.connect(done.append)
    start = time.perf_counter()
    window.identify_all()
    gap = _longest_gap(app, lambda: bool(done) or not window.project_runner.busy)
    duration = time.perf_counter() - start
    end = time.perf_counter() + min(duration, 5.0)
    idle = _longest_gap(app, lambda: time.perf_counter() > end)
    _dispose(window)
    return [
        Result(
            "gui: longest event-loop stall during full identification",
            gap,
            "ms",
            "idle event loop, 2 ms timer",
            idle,
            "<= 50 ms",
            gap <= 50.0,
            note=f"identification took {duration:.1f} s in the worker"
            + ("" if done else " (did not finish)"),
        )
    ]


def bench_open_10m() -> list[Result]:
    """Read a 10M-sample record and draw it in the calibration step."""
    from PySide6.QtWidgets import QApplication

    from hrt_gui.gui.demo import build_demo, read_any_record
    from hrt_gui.io.records import write_record
    from hrt_gui.record import Record

    app = _app()
    n = 10_000_000
    fs = 100_000.0
    t = np.arange(n) / fs
    rng = np.random.default_rng(0)
    drive = np.full(n, 1.0)
    velocity = 2.0 * (1.0 - np.exp(-t / 0.01))
    position = np.cumsum(velocity) / fs + 1e-6 * rng.standard_normal(n)
    folder = Path(tempfile.mkdtemp(prefix="hrt-bench"))
    path = folder / "long_record.h5"
    write_record(path, Record(t, drive, position, np.zeros(n), source="bench"))
    del t, drive, velocity, position
    start = time.perf_counter()
    read_any_record(path)
    read_only = time.perf_counter() - start

    window = _window()
    demo = build_demo()
    window.session.replace(demo.machine, {}, demo.model)
    panel = window.panels["calibration"]
    window.tabs.setCurrentWidget(panel)
    app.processEvents()
    names: list[str] = []
    window.record_imported.connect(names.append)
    add = window.session.add_record
    gui_work: list[float] = []

    def timed_add(*args, **kwargs):
        # The GUI-thread part of an import: add the record, every panel redraws.
        t0 = time.perf_counter()
        out = add(*args, **kwargs)
        gui_work.append(time.perf_counter() - t0)
        return out

    window.session.add_record = timed_add
    start = time.perf_counter()
    window.import_record(path)
    stall = _longest_gap(app, lambda: bool(names) or not window.project_runner.busy)
    arrived = time.perf_counter()
    panel.record_list.setCurrentRow(panel.record_list.count() - 1)
    panel.overlay.graphics.viewport().repaint()
    QApplication.processEvents()
    total = time.perf_counter() - start
    draw = time.perf_counter() - arrived
    name = names[0] if names else "(failed)"
    curves = panel.overlay.measured_curves
    drawn = curves[0].yData.size if curves else 0
    held = curves[0].full_data[0].size if curves else 0
    models = panel.overlay.model_curves
    model_held = models[0].full_data[1].size if models else 0
    _dispose(window)
    path.unlink()
    return [
        Result(
            "gui: open + draw a 10M-sample record (calibration step)",
            total,
            "s",
            "read_record alone",
            read_only,
            "<= 1.5 s",
            total <= 1.5,
            note=f"record '{name}': {held} samples held (model {model_held}), {drawn} handed to"
            " pyqtgraph (envelope);"
            f" on the GUI thread: add +"
            f" redraw {sum(gui_work):.2f} s, repaint {draw:.2f} s; longest event-loop stall"
            f" {stall:.0f} ms (the rest runs in the worker)",
        )
    ]


BENCHMARKS = [bench_edit_to_repaint, bench_event_loop_stall, bench_open_10m]

if __name__ == "__main__":
    import sys

    from benchmarks.__main__ import _format

    for bench in BENCHMARKS:
        if len(sys.argv) < 2 or any(a in bench.__name__ for a in sys.argv[1:]):
            for result in bench():
                print(_format(result), flush=True)
