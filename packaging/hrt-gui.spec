# PyInstaller spec for a one-folder ("onedir") bundle of the hrt-gui desktop application.
#
#   pip install pyinstaller
#   pyinstaller --noconfirm --distpath dist --workpath build packaging/hrt-gui.spec
#   dist/hrt-gui/hrt-gui --demo
#
# One folder rather than one file: PySide6, SciPy and numba unpack to several hundred MB,
# which a one-file bundle would extract to a temporary folder on every start.
# -*- mode: python ; coding: utf-8 -*-
from pathlib import Path

from PyInstaller.utils.hooks import collect_data_files, collect_submodules

ROOT = Path(SPECPATH).resolve().parent  # noqa: F821 - SPECPATH is set by PyInstaller

datas = collect_data_files("hrt_gui")  # reference machine, VM truth files, JSON data
datas += [(str(p), "resources") for p in (ROOT / "resources").glob("*") if p.is_file()]
datas += [(str(p), "docs") for p in (ROOT / "docs").glob("user-guide.md")]
datas += [(str(p), "docs/images") for p in (ROOT / "docs" / "images").glob("*.png")]

hiddenimports = (
    collect_submodules("hrt_gui")  # panels and core modules are imported lazily
    + collect_submodules("pyqtgraph.exporters")
    + ["PySide6.QtSvg"]
)

a = Analysis(
    [str(ROOT / "packaging" / "hrt_gui_launcher.py")],
    pathex=[str(ROOT)],
    binaries=[],
    datas=datas,
    hiddenimports=hiddenimports,
    hookspath=[],
    runtime_hooks=[],
    # Only PySide6 is used; keep other Qt bindings and unused GUI stacks out.
    excludes=["PyQt5", "PyQt6", "PySide2", "tkinter", "matplotlib", "IPython", "pytest"],
    noarchive=False,
)
pyz = PYZ(a.pure)
exe = EXE(
    pyz,
    a.scripts,
    [],
    exclude_binaries=True,
    name="hrt-gui",
    console=False,
    icon=str(ROOT / "resources" / "hrt-gui-256.png"),
)
coll = COLLECT(exe, a.binaries, a.datas, strip=False, upx=False, name="hrt-gui")
