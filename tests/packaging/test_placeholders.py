"""The bundle's placeholder modules (``packaging/rthook_placeholders.py``) and its launcher.

Each check runs in a fresh interpreter: a placeholder finder, once installed, shadows the
real package for the rest of that process. "Left out of the bundle" is simulated by making
the hook's :func:`present` answer False, as it does in a bundle built by ``hrt-gui.spec``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HOOK = ROOT / "packaging" / "rthook_placeholders.py"
LAUNCHER = ROOT / "packaging" / "hrt_gui_launcher.py"
SAMPLES = ROOT / "sample_data"

_PRELUDE = f"""
import importlib.util, sys
spec = importlib.util.spec_from_file_location("rthook_placeholders", {str(HOOK)!r})
hook = importlib.util.module_from_spec(spec)
spec.loader.exec_module(hook)
"""


def _run(code: str, *args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "QT_QPA_PLATFORM": "offscreen"}
    return subprocess.run(
        [sys.executable, "-c", _PRELUDE + textwrap.dedent(code), *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=timeout,
        check=False,
    )


def _ok(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout


def test_hook_is_inert_outside_a_frozen_application() -> None:
    out = _ok(
        _run("""
        print(getattr(sys, "frozen", False))
        print(any(type(f).__name__ == "PlaceholderFinder" for f in sys.meta_path))
        """)
    )
    assert out.split() == ["False", "False"]


def test_placeholder_never_shadows_a_real_package() -> None:
    pytest.importorskip("matplotlib")
    out = _ok(
        _run("""
        print(hook.present("matplotlib"), hook.present("PySide6.QtOpenGL"))
        print("PySide6" in sys.modules)  # present() imports no parent package
        print(hook.present("no_such_package_anywhere"))
        print(hook.install())
        import matplotlib
        print(type(matplotlib).__name__, matplotlib.__file__.endswith("__init__.py"))
        """)
    )
    assert out.splitlines() == ["True True", "False", "False", "[]", "module True"]


def test_no_placeholder_package_in_the_source_tree() -> None:
    # The stand-in exists only as the bundle's runtime hook: nothing a source tree or an
    # installed package could import under the real names.
    names = {"matplotlib", "mpl_toolkits", "matplotlib.py", "mpl_toolkits.py"}
    skip = {".git", ".venv", "node_modules", "build", "dist"}
    found = [
        path
        for path in ROOT.rglob("*")
        if path.name in names and not skip & set(path.relative_to(ROOT).parts)
    ]
    assert found == []


def test_python_control_computes_and_refuses_to_plot_with_placeholder_matplotlib() -> None:
    out = _ok(
        _run("""
        hook.present = lambda name: name != "matplotlib" and name != "mpl_toolkits"
        print(hook.install())
        import control
        import numpy as np
        from hrt_gui.model.lti import second_order_tf
        w, zeta = 2 * np.pi * 124.0, 0.69
        g = second_order_tf(w, zeta)
        # |G(jw)| at the eigenfrequency is 1/(2 zeta) for w^2/(s^2 + 2 zeta w s + w^2).
        print(round(float(abs(g(1j * w))) * 2 * zeta, 12))
        print(round(float(control.sample_system(g, 1e-4, method="zoh").dcgain()), 12))
        try:
            control.bode_plot(g)
        except ImportError as error:
            print(type(error).__name__, "|", error)
        try:
            import matplotlib
            matplotlib.use("Agg")  # hrt_gui.experiments.plots: PNGs only with matplotlib
        except ImportError as error:
            print("optional", error.name)
        """)
    )
    lines = out.splitlines()
    assert lines[0] == "['matplotlib', 'mpl_toolkits']"
    assert lines[1:3] == ["1.0", "1.0"]
    assert lines[3].startswith("NotBundled | matplotlib is not part of this bundle")
    assert lines[4] == "optional matplotlib"


def test_identify_and_iterate_run_with_placeholder_matplotlib(tmp_path: Path) -> None:
    model = tmp_path / "model.json"
    drive = tmp_path / "drive.csv"
    initial = SAMPLES / "table1" / "initial_5.0m_s_50kN.csv"
    ident = SAMPLES / "identification"
    identify = [
        "identify",
        "--calibration",
        *map(str, sorted((ident / "calibration").glob("*.csv"))),
        "--shut-valve",
        str(ident / "shut_valve.csv"),
        "--square-wave",
        *map(str, sorted((ident / "square_wave").glob("*.csv"))),
        "--specimen",
        *map(str, sorted((ident / "specimen").glob("*.csv"))),
        "-o",
        str(model),
    ]
    iterate = ["iterate", "--model", str(model), "--drive", str(initial), "--record"]
    iterate += [str(initial), "--velocity", "5", "-o", str(drive)]
    out = _ok(
        _run(
            """
            import json
            hook.present = lambda name: name != "matplotlib" and name != "mpl_toolkits"
            hook.install()
            from hrt_gui.cli import main
            args = json.loads(sys.argv[1])
            print(main(args[0]), main(args[1]))
            print(type(sys.modules.get("matplotlib")).__name__)
            """,
            __import__("json").dumps([identify, iterate]),
        )
    )
    # The check before the shot no longer imports python-control (hrt_gui.model.frequency):
    # matplotlib is then not imported at all; where it is, it is the placeholder.
    assert out.splitlines()[-2] == "0 0"
    assert out.splitlines()[-1] in ("_PlaceholderModule", "NoneType")
    assert model.is_file() and drive.is_file()


def test_pyqtgraph_plots_with_placeholder_qtopengl() -> None:
    out = _ok(
        _run("""
        hook.present = lambda name: name != "PySide6.QtOpenGL"
        print(hook.install())
        import numpy as np
        import pyqtgraph as pg
        from PySide6 import QtOpenGL
        app = pg.mkQApp()
        plot = pg.PlotWidget()
        plot.plot(np.arange(100.0), np.sin(np.arange(100.0) / 10))
        plot.resize(200, 150)
        image = plot.grab().toImage()
        print(image.width(), image.height(), len({image.pixel(x, 75) for x in range(200)}) > 2)
        try:  # what pyqtgraph's OpenGL drawing does first (PlotCurveItem.OpenGLState)
            QtOpenGL.QOpenGLBuffer(QtOpenGL.QOpenGLBuffer.Type.VertexBuffer)
        except ImportError as error:
            print(type(error).__name__, "|", error)
        """)
    )
    lines = out.splitlines()
    assert lines[0] == "['PySide6.QtOpenGL']"
    assert lines[1] == "200 150 True"
    assert lines[2].startswith("NotBundled | PySide6.QtOpenGL is not part of this bundle")


def test_launcher_runs_the_command_line_as_hrt_without_qt() -> None:
    result = subprocess.run(
        [
            sys.executable,
            "-c",
            textwrap.dedent(f"""
            import importlib.util, sys
            spec = importlib.util.spec_from_file_location("launcher", {str(LAUNCHER)!r})
            launcher = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(launcher)
            sys.argv = ["/opt/hrt-gui/hrt", "--version"]
            try:
                launcher.run(sys.argv[0])
            except SystemExit as exit:
                print("exit", exit.code)
            print(sorted(m for m in sys.modules if m.split(".")[0] in ("PySide6", "pyqtgraph")))
            """),
        ],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        timeout=300,
        check=False,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stdout.splitlines()[-2:] == ["exit 0", "[]"]
    assert result.stdout.startswith("hrt ")
