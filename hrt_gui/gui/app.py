"""Entry point of the ``hrt-gui`` desktop application.

``hrt-gui [PROJECT] [--demo] [--screenshot PATH [--panel NAME]]``. The first start (or
``--demo``) opens the demo project on the virtual machine.

Start-up: the window is shown first, with an empty project (the start window), and is
usable at once; the demo's records, a project file and the compiled kernels load in the
background with progress in the status bar (the panels' runners,
:mod:`hrt_gui.gui.workers`). Nothing numerical beyond numpy is imported before the window
is up: the learning and identification packages import their members on first use, and
numba is imported by the first kernel call (:mod:`hrt_gui._jit`). Only the shown tab's
panel and its plots are built; the others are built when first shown
(:mod:`hrt_gui.gui.tab_panels`).

``--screenshot PATH`` renders offscreen into PATH and exits. Alone it renders the start
window as it appears at launch (what ``benchmarks/bench_startup.py`` times). With
``--demo`` it builds the demo, runs every panel's fit and two iterations and waits for
them before rendering the main window (or one panel) — the images of the user guide are
made this way.

``--startup-probe`` measures when the window becomes interactive: the window is shown as
at launch (an empty project, or with ``--demo`` the demo loading in the background; never
the first start's demo or a recovery question), and the first event-loop tick after the
show — a zero-delay timer, which Qt runs once the window's pending show and paint events
are processed — prints ``interactive_at_unix_s <seconds since the epoch>`` and ends the
process at once. The caller subtracts the time it started the process
(``benchmarks/bench_startup.py``), so the figure includes the interpreter's start and every
import.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

APP_NAME = "hrt-gui"
ORGANISATION = "hrt_gui"
PANEL_NAMES = ("parameters", "calibration", "shut-valve", "square-wave", "c1", "iteration")
RESOURCES = Path(__file__).resolve().parents[2] / "resources"


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser of ``hrt-gui``."""
    parser = argparse.ArgumentParser(prog=APP_NAME, description="hrt_gui desktop application")
    parser.add_argument("project", nargs="?", type=Path, help="project file (or record) to open")
    parser.add_argument(
        "--demo", action="store_true", help="open the demo project on the virtual machine"
    )
    parser.add_argument(
        "--screenshot", type=Path, metavar="PATH", help="render offscreen to PATH and exit"
    )
    parser.add_argument(
        "--panel",
        choices=(*PANEL_NAMES, "all"),
        help="with --screenshot: only this panel; 'all': every panel into the folder PATH",
    )
    parser.add_argument(
        "--size",
        default="1600x940",
        metavar="WxH[,WxH…]",
        help="with --screenshot: window size(s) in pixels (default 1600x940)",
    )
    parser.add_argument(
        "--no-recovery", action="store_true", help="do not offer to recover an autosave"
    )
    parser.add_argument(
        "--startup-probe",
        action="store_true",
        help="print when the shown window first processes events (interactive_at_unix_s) and exit",
    )
    return parser


def run_startup_probe(app, window, *, demo: bool) -> int:
    """Show the start window (the demo loading with ``demo``), report the first tick, exit.

    See the module docstring. The process ends with ``os._exit`` right after the report:
    the demo's background work is not waited for, and nothing is saved.
    """
    from PySide6.QtCore import QTimer

    window.ask_before_close = False
    window.use_recovery = False
    window.show()
    if demo:
        window.open_demo()
    else:
        window.new_project()

    def report() -> None:
        visible = window.isVisible()
        print(f"interactive_at_unix_s {time.time():.6f} visible={visible}", flush=True)
        os._exit(0 if visible else 1)

    QTimer.singleShot(0, report)
    return app.exec()


def create_application(argv: Sequence[str] | None = None):
    """The QApplication with names, icon, log, crash hook and theme set up."""
    from PySide6.QtGui import QIcon
    from PySide6.QtWidgets import QApplication

    from hrt_gui.gui.crash import configure_logging, install_crash_hook
    from hrt_gui.gui.theme import apply_theme

    app = QApplication.instance() or QApplication([APP_NAME, *(argv or [])])
    app.setApplicationName(APP_NAME)  # matches packaging/hrt-gui.desktop
    app.setOrganizationName(ORGANISATION)
    app.setApplicationDisplayName("hrt-gui")
    app.setDesktopFileName(APP_NAME)
    icon = RESOURCES / "hrt-gui.svg"
    if icon.exists():
        app.setWindowIcon(QIcon(str(icon)))
    configure_logging()
    install_crash_hook()
    apply_theme(app)
    return app


def wait_for(runner, timeout_s: float = 300.0) -> None:
    """Process events until a :class:`TaskRunner` is idle (screenshot mode only)."""
    from PySide6.QtWidgets import QApplication

    deadline = time.monotonic() + timeout_s
    while runner.busy and time.monotonic() < deadline:
        QApplication.processEvents()
        time.sleep(0.01)
    QApplication.processEvents()


def prepare_showcase(window) -> None:
    """Open the demo and run every step once so each panel shows fitted overlays."""
    from hrt_gui.gui.demo import build_demo

    window.ask_before_close = False
    window.use_recovery = False
    window.load_demo(build_demo())
    for name in ("calibration", "shut-valve", "square-wave", "c1"):
        panel = window.panels[name]
        window.tabs.setCurrentWidget(panel)
        panel.fit()
        wait_for(panel.runner)
    iteration = window.panels["iteration"]
    window.tabs.setCurrentWidget(iteration)
    iteration.make_initial_drive()
    for _ in range(2):
        iteration.run_on_virtual_machine()
        wait_for(iteration.runner)
        iteration.fit()
        wait_for(iteration.runner)


def parse_sizes(text: str) -> list[tuple[int, int]]:
    """``"1366x768,1920x1080"`` → ``[(1366, 768), (1920, 1080)]``."""
    sizes = []
    for part in text.split(","):
        try:
            width, height = (int(v) for v in part.lower().split("x"))
        except ValueError:
            raise SystemExit(f"hrt-gui: error: --size: expected WxH, got {part!r}") from None
        sizes.append((width, height))
    return sizes


def take_screenshot(
    window,
    path: Path,
    panel: str | None,
    sizes: Sequence[tuple[int, int]] = ((1600, 940),),
    *,
    showcase: bool = True,
) -> int:
    """Render the window (or one panel, or every panel) into ``path``.

    With ``panel="all"`` ``path`` is a folder and each panel is saved as
    ``<panel>-<W>x<H>.png`` for every size (``main`` is the whole window); otherwise the
    first size is used. ``showcase``: open the demo and run every step first
    (:func:`prepare_showcase`); otherwise the start window is rendered as launched.
    """
    from PySide6.QtWidgets import QApplication

    window.resize(*sizes[0])
    window.warm_up_on_show = showcase
    window.show()
    if showcase:
        prepare_showcase(window)
    else:
        window.ask_before_close = False
        window.use_recovery = False
        window.new_project()
    jobs = (
        [
            (name, size, path / f"{name}-{size[0]}x{size[1]}.png")
            for name in ("main", *PANEL_NAMES)
            for size in sizes
        ]
        if panel == "all"
        else [(panel, sizes[0], path)]
    )
    ok = True
    for name, size, target_path in jobs:
        window.resize(*size)
        target = window
        if name == "parameters":
            target = window.parameters_dock
            window.tabs.setCurrentIndex(0)
        elif name not in (None, "main"):
            target = window.panels[name]
            window.tabs.setCurrentWidget(target)
        for _ in range(5):
            QApplication.processEvents()
        target_path.parent.mkdir(parents=True, exist_ok=True)
        if not target.grab().save(str(target_path)):
            ok = False
            hint = " (a folder: one panel is saved to a .png file)" if target_path.is_dir() else ""
            print(
                f"error: {target_path}: the screenshot could not be written{hint}", file=sys.stderr
            )
    window.close()
    return 0 if ok else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Start the application (see the module docstring for the options)."""
    args = build_parser().parse_args(argv)
    if args.screenshot is not None:
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    app = create_application()
    from PySide6.QtCore import QSettings

    from hrt_gui.gui.main_window import MainWindow

    if args.screenshot is not None:
        # Reproducible images: neither the user's window layout nor recent files, and
        # nothing written back to them.
        import tempfile

        QSettings.setDefaultFormat(QSettings.Format.IniFormat)
        QSettings.setPath(
            QSettings.Format.IniFormat,
            QSettings.Scope.UserScope,
            tempfile.mkdtemp(prefix="hrt-gui-screenshot-"),
        )

    window = MainWindow()
    if args.screenshot is not None:
        from hrt_gui.gui.crash import set_interactive

        set_interactive(False)
        return take_screenshot(
            window, args.screenshot, args.panel, parse_sizes(args.size), showcase=args.demo
        )
    if args.startup_probe:
        return run_startup_probe(app, window, demo=args.demo)
    window.show()
    settings = QSettings()
    first_start = not settings.value("first_start_done", False, type=bool)
    settings.setValue("first_start_done", True)
    recovered = False if args.no_recovery else window.offer_recovery()
    if args.project is not None:
        window.open_path(args.project)
    elif args.demo or (first_start and not recovered):
        window.open_demo()
    elif not recovered:
        window.new_project()
    return app.exec()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
