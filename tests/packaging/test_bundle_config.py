"""What the bundle leaves out: ``packaging/bundle_config.py`` and its use by the spec."""

from __future__ import annotations

import ast
import importlib.util
import shutil
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGING = ROOT / "packaging"
SPEC = PACKAGING / "hrt-gui.spec"


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"_packaging_{name}", PACKAGING / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


config = _load("bundle_config")
hooks = _load("rthook_placeholders")


@pytest.mark.parametrize(
    ("dest", "left_out"),
    [
        ("PySide6/Qt/plugins/platforms/libqxcb.so", False),
        ("PySide6/Qt/plugins/platforms/libqwayland.so", False),
        ("PySide6/Qt/plugins/platforms/libqoffscreen.so", False),
        ("PySide6/Qt/plugins/platforms/libqvnc.so", True),
        ("PySide6/Qt/plugins/platformthemes/libqgtk3.so", True),
        ("PySide6/Qt/plugins/platformthemes/libqxdgdesktopportal.so", False),
        ("PySide6/Qt/plugins/imageformats/libqsvg.so", False),
        ("PySide6/Qt/plugins/imageformats/libqjpeg.so", True),
        ("PySide6/Qt/plugins/iconengines/libqsvgicon.so", False),
        ("PySide6/Qt/plugins/xcbglintegrations/libqxcb-glx-integration.so", False),
        ("PySide6/Qt/plugins/tls/libqopensslbackend.so", True),
        ("PySide6/Qt/translations/qtbase_de.qm", True),
        ("PySide6/Qt/lib/libQt6EglFSDeviceIntegration.so.6", True),
        ("scipy/optimize/tests/test_minimize.py", True),
        ("hrt_gui/_aot_kernels.cpython-311-x86_64-linux-gnu.so", False),
        ("libQt6Core.so.6", False),
    ],
)
def test_unused_names_what_the_application_never_loads(dest: str, left_out: bool) -> None:
    assert config.unused(dest) is left_out


#: A miniature bundle: destination -> (typecode, DT_NEEDED of the file).
_TOC = {
    "numpy/_core/_multiarray_umath.cpython-311-x86_64-linux-gnu.so": (
        "EXTENSION",
        ["libscipy_openblas64_-32a4b2a6.so", "libc.so.6"],
    ),
    "numpy.libs/libscipy_openblas64_-32a4b2a6.so": ("BINARY", ["libgfortran-0.so.5"]),
    "numpy.libs/libgfortran-0.so.5": ("BINARY", []),
    "PySide6/QtCore.abi3.so": ("BINARY", ["libQt6Core.so.6"]),
    "PySide6/Qt/lib/libQt6Core.so.6": ("BINARY", ["libicuuc.so.73", "libglib-2.0.so.0"]),
    "PySide6/Qt/lib/libicuuc.so.73": ("BINARY", []),
    "PySide6/Qt/lib/libQt6Network.so.6": ("BINARY", ["libgssapi_krb5.so.2"]),
    "libgssapi_krb5.so.2": ("BINARY", ["libkrb5.so.3"]),
    "libkrb5.so.3": ("BINARY", []),
    "libglib-2.0.so.0": ("BINARY", []),
    "PySide6/Qt/plugins/platforms/libqxcb.so": ("BINARY", ["libQt6XcbQpa.so.6"]),
    "PySide6/Qt/lib/libQt6XcbQpa.so.6": ("BINARY", ["libX11.so.6", "libglib-2.0.so.0"]),
    "libX11.so.6": ("BINARY", []),
    "PySide6/Qt/plugins/platformthemes/libqgtk3.so": ("BINARY", ["libgtk-3.so.0"]),
    "libgtk-3.so.0": ("BINARY", ["libcairo.so.2", "libglib-2.0.so.0"]),
    "libcairo.so.2": ("BINARY", []),
    "libpython3.11.so.1.0": ("BINARY", []),
    # Loaded with ctypes (numba variant): a root because it sits in its package's folder.
    "llvmlite/binding/libllvmlite.so": ("BINARY", ["libz.so.1"]),
    "libz.so.1": ("BINARY", []),
}
_LINKS = [
    ("libQt6XcbQpa.so.6", "PySide6/Qt/lib/libQt6XcbQpa.so.6", "SYMLINK"),
    ("libQt6Network.so.6", "PySide6/Qt/lib/libQt6Network.so.6", "SYMLINK"),
]


def test_prune_drops_what_only_dropped_files_link() -> None:
    toc = [(dest, f"/src/{dest}", typecode) for dest, (typecode, _) in _TOC.items()] + _LINKS

    def needed(source: str) -> list[str]:
        return _TOC[source.removeprefix("/src/")][1]

    kept = {entry[0] for entry in config.prune(toc, needed)}
    # GTK and Cairo only for the GTK theme plugin, Kerberos only for QtNetwork (which no
    # binding links): all gone, with the link to QtNetwork. glib stays: Qt Core links it.
    assert kept == {
        "numpy/_core/_multiarray_umath.cpython-311-x86_64-linux-gnu.so",
        "numpy.libs/libscipy_openblas64_-32a4b2a6.so",
        "numpy.libs/libgfortran-0.so.5",
        "PySide6/QtCore.abi3.so",
        "PySide6/Qt/lib/libQt6Core.so.6",
        "PySide6/Qt/lib/libicuuc.so.73",
        "libglib-2.0.so.0",
        "PySide6/Qt/plugins/platforms/libqxcb.so",
        "PySide6/Qt/lib/libQt6XcbQpa.so.6",
        "libX11.so.6",
        "libpython3.11.so.1.0",
        "libQt6XcbQpa.so.6",
        "llvmlite/binding/libllvmlite.so",
        "libz.so.1",
    }


@pytest.mark.skipif(
    not sys.platform.startswith("linux") or shutil.which("readelf") is None,
    reason="reads ELF files with readelf (Linux)",
)
def test_needed_libraries_reads_the_dynamic_section(tmp_path: Path) -> None:
    libraries = config.needed_libraries(sys.executable)
    assert any(name.startswith(("libc.so", "libpython")) for name in libraries), libraries
    text = tmp_path / "notes.txt"
    text.write_text("not a library", encoding="utf-8")
    assert config.needed_libraries(text) == []


def test_link_duplicates_keeps_one_copy_of_identical_libraries(tmp_path: Path) -> None:
    for folder, content in (("numpy.libs", b"A" * 100), ("scipy.libs", b"A" * 100)):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "libgfortran-1.so.5").write_bytes(content)
    (tmp_path / "scipy.libs" / "libquadmath-2.so.0").write_bytes(b"B" * 10)
    (tmp_path / "h5py.libs").mkdir()
    (tmp_path / "h5py.libs" / "libgfortran-1.so.5").write_bytes(b"C" * 100)  # same name only

    assert config.link_duplicates(tmp_path) == 100

    linked = tmp_path / "scipy.libs" / "libgfortran-1.so.5"
    assert linked.is_symlink() and linked.read_bytes() == b"A" * 100
    assert Path(linked.readlink()) == Path("..") / "numpy.libs" / "libgfortran-1.so.5"
    assert not (tmp_path / "numpy.libs" / "libgfortran-1.so.5").is_symlink()
    assert not (tmp_path / "h5py.libs" / "libgfortran-1.so.5").is_symlink()
    assert config.link_duplicates(tmp_path) == 0


def test_every_placeholder_stands_in_for_an_excluded_package() -> None:
    # A placeholder for a package the bundle kept would never be used (install() checks),
    # and an excluded package that the application imports needs one.
    assert set(hooks.PLACEHOLDERS) <= set(config.EXCLUDES)
    for package in ("PIL", "fontTools", "kiwisolver", "contourpy"):
        assert package in config.EXCLUDES  # matplotlib's own dependencies go with it


def _spec_tree() -> ast.Module:
    return ast.parse(SPEC.read_text(encoding="utf-8"), filename=str(SPEC))


def test_spec_takes_its_exclusions_and_hooks_from_bundle_config() -> None:
    tree = _spec_tree()
    source = SPEC.read_text(encoding="utf-8")
    keywords = {
        node.arg: ast.get_source_segment(source, node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.keyword)
    }
    assert "bundle_config.RUNTIME_HOOKS" in keywords["runtime_hooks"]
    assigned = {
        target.id: ast.get_source_segment(source, node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Assign)
        for target in node.targets
        if isinstance(target, ast.Name)
    }
    assert assigned["excludes"] == "list(bundle_config.EXCLUDES)"
    calls = {
        ast.get_source_segment(source, node.func)
        for node in ast.walk(tree)
        if isinstance(node, ast.Call)
    }
    assert {
        "bundle_config.prune",
        "bundle_config.unused",
        "bundle_config.link_duplicates",
        "bundle_config.swap_libraries",
    } <= calls
    # No package name is excluded in the spec itself, beside the list of bundle_config.
    literals = {
        node.value
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and isinstance(node.value, str)
    }
    assert not literals & {"matplotlib", "PIL", "PySide6.QtOpenGL", "PySide6.QtNetwork"}
    for hook in config.RUNTIME_HOOKS:
        assert (PACKAGING / hook).is_file(), hook


def test_swap_libraries_takes_the_reduced_library_by_name(tmp_path: Path) -> None:
    (tmp_path / "libicudata.so.73").write_bytes(b"reduced")
    toc = [
        ("PySide6/Qt/lib/libicudata.so.73", "/wheel/libicudata.so.73", "BINARY"),
        ("libicudata.so.73", "PySide6/Qt/lib/libicudata.so.73", "SYMLINK"),
        ("PySide6/Qt/lib/libicuuc.so.73", "/wheel/libicuuc.so.73", "BINARY"),
    ]
    assert config.swap_libraries(toc, tmp_path) == [
        ("PySide6/Qt/lib/libicudata.so.73", str(tmp_path / "libicudata.so.73"), "BINARY"),
        toc[1],
        toc[2],
    ]
    with pytest.raises(FileNotFoundError, match="no library that replaces"):
        config.swap_libraries(toc[2:], tmp_path)
