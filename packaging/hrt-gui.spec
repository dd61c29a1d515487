# PyInstaller spec for a one-folder ("onedir") bundle: the hrt-gui desktop application and
# the hrt command, sharing one _internal/ folder.
#
#   python packaging/build_aot.py --out build/aot   # optional: numba kernels compiled ahead of time
#   python packaging/build_icu.py --out build/icu   # optional: Qt's ICU data reduced to what it uses
#   HRT_AOT_DIR=build/aot HRT_ICU_DIR=build/icu pyinstaller --noconfirm --distpath dist \
#       --workpath build packaging/hrt-gui.spec
#   dist/hrt-gui/hrt-gui --demo
#
# One folder rather than one file: a one-file bundle would extract ~200 MB to a temporary
# folder on every start. With HRT_AOT_DIR pointing at the output of build_aot.py the kernels
# come from that extension module and numba/llvmlite (170 MB) stay out; without it numba is
# bundled and compiles the kernels on the first start (cached per user, see hrt_gui/_jit.py).
# What is left out, and why: bundle_config.py (and packaging/README.md).
# -*- mode: python ; coding: utf-8 -*-
import os
import subprocess
import sys
from pathlib import Path

from PyInstaller.utils.hooks import collect_data_files, collect_submodules

sys.path.insert(0, SPECPATH)  # noqa: F821 - SPECPATH is set by PyInstaller
import bundle_config  # noqa: E402 - packaging/bundle_config.py: what is left out, and why

ROOT = Path(SPECPATH).resolve().parent  # noqa: F821 - SPECPATH is set by PyInstaller
WORK = Path(workpath)  # noqa: F821 - workpath is set by PyInstaller
AOT_DIR = Path(os.environ["HRT_AOT_DIR"]).resolve() if os.environ.get("HRT_AOT_DIR") else None
# With HRT_ICU_DIR pointing at the output of build_icu.py, Qt's ICU data library is the
# reduced one (16 instead of 32 MB: only the data Qt Core reads).
ICU_DIR = Path(os.environ["HRT_ICU_DIR"]).resolve() if os.environ.get("HRT_ICU_DIR") else None

# The user guide as HTML, rendered now with Qt's Markdown reader; images stay beside it.
guide_html = WORK / "guide" / "user-guide.html"
subprocess.run(
    [sys.executable, "-m", "hrt_gui.gui.help", str(ROOT / "docs" / "user-guide.md"), str(guide_html)],
    check=True,
    env={**os.environ, "PYTHONPATH": str(ROOT), "QT_QPA_PLATFORM": "offscreen"},
)

# Reference machine, VM truth files, JSON data; not the numba cache of a source tree.
datas = [entry for entry in collect_data_files("hrt_gui") if "__pycache__" not in entry[0]]
datas += [(str(p), "resources") for p in (ROOT / "resources").glob("*") if p.is_file()]
datas += [(str(ROOT / "docs" / "user-guide.md"), "docs"), (str(guide_html), "docs")]
datas += [(str(p), "docs/images") for p in (ROOT / "docs" / "images").glob("*.png")]
# hrt_gui.gui.demo reads the demo's records from _internal/sample_data instead of simulating.
datas += [
    (str(p), str(p.parent.relative_to(ROOT)))
    for p in sorted((ROOT / "sample_data").rglob("*"))
    if p.is_file()
]

binaries = []
if AOT_DIR is not None:
    binaries += [(str(p), "hrt_gui") for p in AOT_DIR.glob("_aot_kernels*.so")]
    if not binaries or not (AOT_DIR / "_aot_kernels.json").is_file():
        raise SystemExit(f"{AOT_DIR}: no _aot_kernels extension (run packaging/build_aot.py)")
    datas += [(str(AOT_DIR / "_aot_kernels.json"), "hrt_gui")]

hiddenimports = (
    collect_submodules("hrt_gui", filter=lambda name: ".tests" not in name)
    + collect_submodules("pyqtgraph.exporters")
    + ["PySide6.QtSvg"]
)

excludes = list(bundle_config.EXCLUDES)
if AOT_DIR is not None:
    excludes += bundle_config.AOT_EXCLUDES


def analysis(script, hidden, excluded):
    return Analysis(  # noqa: F821 - provided by PyInstaller
        [str(ROOT / "packaging" / script)],
        pathex=[str(ROOT)],
        binaries=binaries,
        datas=datas,
        hiddenimports=hidden,
        hookspath=[],
        runtime_hooks=[str(ROOT / "packaging" / hook) for hook in bundle_config.RUNTIME_HOOKS],
        excludes=excluded,
        noarchive=False,
        # With numba bundled, the package's sources sit beside the archive: numba uses the
        # per-user cache folder (hrt_gui/_jit.py) only for functions whose file exists.
        module_collection_mode={} if AOT_DIR is not None else {"hrt_gui": "pyz+py"},
    )


def _trim(toc):
    """The TOC without unused files; on Linux also without libraries nothing links."""
    if sys.platform.startswith("linux"):
        kept = bundle_config.prune(toc)
    else:
        kept = [entry for entry in toc if not bundle_config.unused(entry[0])]
    dropped = sorted({entry[0] for entry in toc} - {entry[0] for entry in kept})
    if dropped:
        print(f"left out {len(dropped)} files: {', '.join(dropped)}")
    return kept


# With the kernels compiled ahead of time, on Linux, the hrt command is a symbolic link to
# hrt-gui, whose launcher runs the command line when started as hrt: one archive of Python
# modules instead of two (10 MB). With numba bundled each executable keeps its own, because
# numba stamps a frozen application's cache entries with its executable.
ONE_EXECUTABLE = AOT_DIR is not None and sys.platform.startswith("linux")

gui = analysis("hrt_gui_launcher.py", hiddenimports, excludes)
analyses = [gui]
if not ONE_EXECUTABLE:
    # The hrt command is Qt-free: its archive leaves the GUI out (libraries are shared anyway).
    cli = analysis(
        "hrt_launcher.py",
        collect_submodules("hrt_gui", filter=lambda name: not name.startswith("hrt_gui.gui")),
        excludes + bundle_config.CLI_EXCLUDES,
    )
    analyses.append(cli)
for a in analyses:
    a.binaries = _trim(a.binaries)
    a.datas = [entry for entry in a.datas if not bundle_config.unused(entry[0])]
    a.pure = [entry for entry in a.pure if ".tests" not in entry[0]]
if ICU_DIR is not None:  # Qt, and with it ICU, is in the desktop application's part only
    gui.binaries = bundle_config.swap_libraries(gui.binaries, ICU_DIR)

executables = [
    EXE(  # noqa: F821
        PYZ(gui.pure),  # noqa: F821
        gui.scripts,
        [],
        exclude_binaries=True,
        name="hrt-gui",
        console=False,
        strip=False,
        icon=str(ROOT / "resources" / "hrt-gui-256.png"),
    )
]
if not ONE_EXECUTABLE:
    executables.append(
        EXE(  # noqa: F821
            PYZ(cli.pure),  # noqa: F821
            cli.scripts,
            [],
            exclude_binaries=True,
            name="hrt",
            console=True,
            strip=False,
        )
    )
coll = COLLECT(  # noqa: F821
    *executables,
    *[toc for a in analyses for toc in (a.binaries, a.datas)],
    # Stripped below, selectively: see _strip.
    strip=False,
    upx=False,
    name="hrt-gui",
)


def _strip(folder):
    """Strip the bundle's ELF files except those that auditwheel patched with patchelf.

    The wheels' vendored libraries (``numpy.libs``, ``scipy.libs``, ...) and the extension
    modules whose RPATH points at them no longer load once stripped ("ELF load command
    address/offset not page-aligned"); everything else (libpython alone: 23 -> 6 MB) is safe.
    """
    saved = 0
    for path in sorted(folder.rglob("*")):
        if path.is_symlink() or not path.is_file():
            continue
        if any(part.endswith(".libs") for part in path.relative_to(folder).parts):
            continue
        with path.open("rb") as handle:
            if handle.read(4) != b"\x7fELF":
                continue
        dynamic = subprocess.run(
            ["readelf", "-d", str(path)], capture_output=True, text=True, check=False
        ).stdout
        if ".libs" in dynamic:
            continue
        before = path.stat().st_size
        subprocess.run(["strip", "--strip-unneeded", str(path)], capture_output=True, check=False)
        saved += before - path.stat().st_size
    print(f"stripped {saved / 1e6:.0f} MB from {folder}")


_strip(Path(DISTPATH) / "hrt-gui")  # noqa: F821 - DISTPATH is set by PyInstaller
if sys.platform.startswith("linux"):
    _saved = bundle_config.link_duplicates(Path(DISTPATH) / "hrt-gui" / "_internal")  # noqa: F821
    print(f"linked duplicated libraries: {_saved / 1e6:.0f} MB")
if ONE_EXECUTABLE:
    (Path(DISTPATH) / "hrt-gui" / "hrt").symlink_to("hrt-gui")  # noqa: F821
