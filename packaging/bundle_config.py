"""What ``hrt-gui.spec`` leaves out of the bundle, as data and plain functions.

The spec imports this module (it runs inside PyInstaller); the tests in ``tests/packaging``
import it without PyInstaller. Every exclusion below was checked against what the bundle
really opens: ``strace -f -e trace=openat`` on the demo render (``hrt-gui --demo
--screenshot``), ``hrt identify``, ``hrt iterate`` (every method), ``hrt simulate`` and
``hrt convert`` of the built bundle (packaging/README.md, "What is left out").
"""

from __future__ import annotations

import re
import subprocess
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path, PurePosixPath

#: Python packages and modules kept out of both executables.
EXCLUDES = [
    # Only PySide6 is used; keep other Qt bindings and unused GUI stacks out.
    "PyQt5", "PyQt6", "PySide2", "tkinter", "IPython", "pytest",
    # Qt modules nothing imports at run time (pyqtgraph needs QtOpenGLWidgets, QtSvg, QtTest).
    # pyqtgraph imports QtOpenGL too but draws with it only when told to use OpenGL, which
    # hrt_gui never does: rthook_placeholders.py answers that import in the bundle.
    "PySide6.QtOpenGL",
    "PySide6.QtNetwork", "PySide6.QtQml", "PySide6.QtQuick", "PySide6.QtQuickWidgets",
    "PySide6.QtPrintSupport", "PySide6.QtDBus", "PySide6.QtMultimedia", "PySide6.QtWebEngineCore",
    "PySide6.QtPdf", "PySide6.Qt3DCore", "PySide6.QtCharts", "PySide6.QtDataVisualization",
    "PySide6.QtSql", "PySide6.QtXml", "PySide6.QtConcurrent", "PySide6.QtHelp",
    "PySide6.QtDesigner", "PySide6.QtUiTools", "PySide6.QtBluetooth", "PySide6.QtSerialPort",
    # matplotlib and what only it uses: python-control imports it but hrt_gui never plots
    # with it; rthook_placeholders.py answers those imports in the bundle.
    "matplotlib", "mpl_toolkits", "PIL", "fontTools", "kiwisolver", "contourpy", "cycler",
    # TLS and OpenSSL's hashes (libssl, libcrypto): no network use; hashlib's sha256 (the only
    # hash the package uses) comes from Python's own _sha256 without _hashlib.
    "ssl", "_ssl", "_hashlib",
    # Test suites and tooling of the scientific stack.
    # (numpy.f2py stays: scipy's array-API layer touches it on import.)
    "numpy.tests", "scipy.tests", "lib2to3", "setuptools", "distutils", "pkg_resources",
]  # fmt: skip

#: Also left out of the ``hrt`` command's archive (its libraries are shared anyway).
CLI_EXCLUDES = ["PySide6", "shiboken6", "pyqtgraph"]

#: Left out when the kernels are compiled ahead of time (packaging/build_aot.py).
AOT_EXCLUDES = ["numba", "llvmlite"]

#: Runtime hooks, relative to packaging/.
RUNTIME_HOOKS = ["rthook_placeholders.py"]

#: Qt plugin folders of which nothing is used (TLS, network information, EGLFS devices,
#: generic input, input methods).
UNUSED_PLUGIN_FOLDERS = frozenset(
    {"tls", "networkinformation", "egldeviceintegrations", "generic", "platforminputcontexts"}
)

#: Qt plugins kept from folders that are otherwise left out, by file name prefix.
KEPT_PLUGINS = {
    # X11, Wayland and the offscreen platform (screenshots, tests).
    "platforms": ("libqxcb", "libqwayland", "libqoffscreen"),
    # The desktop portal theme (file dialogs on Flatpak/GNOME/KDE). The GTK 3 theme is left
    # out: it alone pulls in GTK, GDK, Pango, Cairo, ATK and their libraries (about 20 MB).
    "platformthemes": ("libqxdgdesktopportal",),
    # SVG icons and pictures; PNG is built into Qt Gui. The application opens no other
    # image format (plot export writes PNG, SVG or CSV).
    "imageformats": ("libqsvg",),
}

#: Shared libraries kept even when no other bundled file links them: none is loaded with
#: dlopen by name in what the application runs (checked with strace, see above).
DLOPENED: frozenset[str] = frozenset()

_EXTENSION = re.compile(r"\.(cpython-[^.]+|abi3)\.(so|pyd)$")
_ELF_NEEDED = re.compile(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]")


def unused(dest: str) -> bool:
    """Whether a collected file (bundle-relative ``dest``) is one the application never loads.

    Translations, ``tests`` folders, Qt plugins outside :data:`KEPT_PLUGINS` in the folders it
    names or inside :data:`UNUSED_PLUGIN_FOLDERS`, and the EGLFS platform libraries.
    """
    parts = PurePosixPath(dest.replace("\\", "/")).parts
    if "tests" in parts:
        return True
    if parts[:3] == ("PySide6", "Qt", "translations"):
        return True
    if parts[:3] == ("PySide6", "Qt", "plugins") and len(parts) > 4:
        folder = parts[3]
        if folder in KEPT_PLUGINS:
            return not parts[-1].startswith(KEPT_PLUGINS[folder])
        return folder in UNUSED_PLUGIN_FOLDERS
    # Only the EGLFS platform plugins (embedded, no window system) load these.
    return parts[-1].startswith(("libQt6EglFs", "libQt6EglFS"))


def needed_libraries(path: str | Path) -> list[str]:
    """The ``DT_NEEDED`` entries of an ELF file (``readelf -d``); [] for other files."""
    with open(path, "rb") as handle:
        if handle.read(4) != b"\x7fELF":
            return []
    dynamic = subprocess.run(
        ["readelf", "-d", str(path)], capture_output=True, text=True, check=False
    ).stdout
    return _ELF_NEEDED.findall(dynamic)


def is_root(dest: str, typecode: str) -> bool:
    """Whether a binary is loaded for its own sake rather than as another one's dependency.

    Extension modules (Python imports them), every file a package keeps in its own folders:
    Qt plugins (Qt loads them by folder), libraries loaded with ``ctypes`` (llvmlite's, in
    the numba variant), and ``libpython`` (the bootloader loads it). Not roots: what
    PyInstaller collected as a dependency — the top-level libraries, the wheels' ``*.libs``
    folders and Qt's own libraries in ``PySide6/Qt/lib`` (a binding or a plugin links each
    one that is used).
    """
    parts = PurePosixPath(dest.replace("\\", "/")).parts
    if typecode == "EXTENSION" or _EXTENSION.search(parts[-1]) is not None:
        return True
    if parts[-1].startswith("libpython") or parts[-1] in DLOPENED:
        return True
    dependency_folder = (
        len(parts) == 1 or parts[0].endswith(".libs") or parts[:3] == ("PySide6", "Qt", "lib")
    )
    return not dependency_folder


def reachable(
    binaries: Iterable[tuple[str, str, str]],
    needed: Callable[[str], list[str]] = needed_libraries,
) -> set[str]:
    """Destinations of the binaries that a root (:func:`is_root`) links, directly or not.

    Parameters
    ----------
    binaries
        PyInstaller TOC entries ``(dest, source, typecode)``.
    needed
        ``DT_NEEDED`` names of a source file.

    A library is found by its file name, as the dynamic linker finds it by its soname in
    the folders of the bundle (``_internal``, ``PySide6/Qt/lib``, the wheels' ``*.libs``).
    """
    entries = list(binaries)
    by_name: dict[str, list[str]] = {}
    for dest, _source, _typecode in entries:
        by_name.setdefault(PurePosixPath(dest.replace("\\", "/")).name, []).append(dest)
    sources: Mapping[str, str] = {dest: source for dest, source, _ in entries}
    todo = [dest for dest, _source, typecode in entries if is_root(dest, typecode)]
    seen = set(todo)
    while todo:
        dest = todo.pop()
        for name in needed(sources[dest]):
            for target in by_name.get(name, []):
                if target not in seen:
                    seen.add(target)
                    todo.append(target)
    return seen


def prune(
    binaries: Iterable[tuple[str, str, str]],
    needed: Callable[[str], list[str]] = needed_libraries,
) -> list[tuple[str, str, str]]:
    """The TOC without files :func:`unused` names and without libraries nothing links.

    A library left behind once its only users are dropped (GTK's for the GTK theme plugin,
    Kerberos for QtNetwork) goes too; symbolic links follow their target.
    """
    kept = [entry for entry in binaries if not unused(entry[0])]
    links = [entry for entry in kept if entry[2] == "SYMLINK"]
    files = [entry for entry in kept if entry[2] != "SYMLINK"]
    alive = reachable(files, needed)
    result = [entry for entry in files if entry[0] in alive]
    for dest, target, typecode in links:
        resolved = (PurePosixPath(dest).parent / target).as_posix()
        if _normalise(resolved) in alive:
            result.append((dest, target, typecode))
    return result


def _normalise(path: str) -> str:
    parts: list[str] = []
    for part in PurePosixPath(path).parts:
        if part == "..":
            if parts:
                parts.pop()
        elif part != ".":
            parts.append(part)
    return "/".join(parts)


def link_duplicates(folder: Path) -> int:
    """Replace copies of the same library in the wheels' ``*.libs`` folders by symbolic links.

    numpy's and scipy's wheels vendor byte-identical ``libgfortran`` and ``libquadmath``
    (same hashed file name, same contents): each later copy becomes a relative link to the
    first, so the file is on disk once; the loader reads it once anyway (same soname).

    Returns
    -------
    int
        Bytes saved.
    """
    originals: dict[str, list[Path]] = {}
    saved = 0
    for path in sorted(folder.glob("*.libs/*")):
        if path.is_symlink() or not path.is_file():
            continue
        same_name = originals.setdefault(path.name, [])
        content = path.read_bytes()
        original = next((other for other in same_name if other.read_bytes() == content), None)
        if original is None:
            same_name.append(path)
            continue
        size = len(content)
        link = path.with_name(path.name + ".link")
        link.symlink_to(Path("..") / original.parent.name / original.name)
        link.replace(path)
        saved += size
    return saved


def swap_libraries(
    binaries: Iterable[tuple[str, str, str]], folder: Path
) -> list[tuple[str, str, str]]:
    """The TOC with each library that ``folder`` holds under the same name taken from there.

    For the reduced ICU data library of ``packaging/build_icu.py`` (``HRT_ICU_DIR``).

    Raises
    ------
    FileNotFoundError
        When no library of ``folder`` replaces one of the TOC.
    """
    replacements = {path.name: path for path in folder.glob("*.so*") if path.is_file()}
    result = []
    swapped = set()
    for dest, source, typecode in binaries:
        name = PurePosixPath(dest.replace("\\", "/")).name
        if typecode != "SYMLINK" and name in replacements:
            source = str(replacements[name])
            swapped.add(name)
        result.append((dest, source, typecode))
    if not swapped:
        raise FileNotFoundError(f"{folder}: no library that replaces one of the bundle")
    return result
