"""Runtime hook of the bundle: placeholder modules for packages the bundle leaves out.

Two imports happen on every start but lead to code the application never runs:

* **matplotlib.** python-control (``hrt_gui.model.lti``) imports ``matplotlib``,
  ``matplotlib.pyplot``, ``matplotlib.transforms``, ``matplotlib.projections`` and
  ``mpl_toolkits.axisartist`` when it is imported, for its plotting functions, and defines
  one class on top of ``mpl_toolkits.axisartist.angle_helper.ExtremeFinderCycle``
  (``control/grid.py``). Nothing else of matplotlib is evaluated at import, and hrt_gui never
  plots with python-control (pyqtgraph draws every figure). Bundled, matplotlib costs about
  31 MB (with Pillow, fontTools, kiwisolver, contourpy and their libraries).
* **PySide6.QtOpenGL** (the 9 MB binding, not Qt's OpenGL library). pyqtgraph imports it
  at import (``PlotCurveItem``, ``Qt.OpenGLHelpers``, ``RawImageWidget``) and uses it only to
  draw through OpenGL (``useOpenGL`` / ``enableExperimental``), which hrt_gui never turns on
  (its plots draw with QPainter; ``QtOpenGLWidgets``, which pyqtgraph subclasses, is bundled).

``hrt-gui.spec`` leaves both out and lists this file as a runtime hook: PyInstaller's
bootloader runs it before the application, and only in the bundle — a source tree or an
installed package never executes it, and nothing named ``matplotlib`` exists in this
repository. :func:`install` puts a finder in front of ``sys.meta_path`` that answers those
imports with placeholder modules:

* any public attribute of a placeholder module is a placeholder class, so ``from
  matplotlib.transforms import Affine2D`` works and so does subclassing one;
* calling a placeholder (making an object, calling a function such as ``matplotlib.use``),
  reading one of its attributes, indexing or iterating it raises :class:`NotBundled`, an
  :class:`ImportError`: code that treats matplotlib as optional (``hrt_gui.experiments.plots``:
  PNGs only when matplotlib exists) takes its no-matplotlib branch, and anything else fails
  with one clear message naming what is missing.

A placeholder is installed only in a frozen application and only for a package that is not
there, so it never shadows a real one.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import os
import sys
import types
from collections.abc import Sequence

_MATPLOTLIB = (
    "matplotlib is not part of this bundle ({name}): the application draws with pyqtgraph; "
    "python-control's plotting functions need a source install with matplotlib"
)

#: Packages the placeholders stand in for (with their submodules), and the error message.
PLACEHOLDERS = {
    "matplotlib": _MATPLOTLIB,
    "mpl_toolkits": _MATPLOTLIB,
    "PySide6.QtOpenGL": (
        "PySide6.QtOpenGL is not part of this bundle ({name}): the application's plots draw "
        "without OpenGL"
    ),
}


class NotBundled(ImportError):
    """Raised when a placeholder of a package the bundle leaves out is used."""


def _package(fullname: str) -> str | None:
    for package in PLACEHOLDERS:
        if fullname == package or fullname.startswith(package + "."):
            return package
    return None


def _unavailable(name: str) -> NotBundled:
    package = _package(name) or name
    return NotBundled(PLACEHOLDERS.get(package, "{name}").format(name=name), name=package)


class _PlaceholderType(type):
    """Metaclass of the placeholders: defining a subclass works, using one raises."""

    def __call__(cls, *args: object, **kwargs: object) -> object:
        raise _unavailable(f"{cls.__module__}.{cls.__qualname__}")

    def __getattr__(cls, attribute: str) -> object:
        if attribute.startswith("__"):
            raise AttributeError(attribute)
        raise _unavailable(f"{cls.__module__}.{cls.__qualname__}.{attribute}")

    def __getitem__(cls, key: object) -> object:
        raise _unavailable(f"{cls.__module__}.{cls.__qualname__}[...]")

    def __iter__(cls) -> object:
        raise _unavailable(f"{cls.__module__}.{cls.__qualname__}")


class _PlaceholderModule(types.ModuleType):
    """A module of which every public attribute is a placeholder class."""

    def __getattr__(self, attribute: str) -> object:
        if attribute.startswith("__"):
            raise AttributeError(attribute)
        placeholder = _PlaceholderType(attribute, (), {"__module__": self.__name__})
        setattr(self, attribute, placeholder)
        return placeholder


class PlaceholderFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds and creates placeholder modules for the given packages and their submodules."""

    def __init__(self, packages: Sequence[str]) -> None:
        self.packages = tuple(packages)

    def find_spec(
        self,
        fullname: str,
        path: Sequence[str] | None = None,
        target: types.ModuleType | None = None,
    ) -> importlib.machinery.ModuleSpec | None:
        package = _package(fullname)
        if package not in self.packages:
            return None
        return importlib.machinery.ModuleSpec(fullname, self, is_package=True)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        module = _PlaceholderModule(spec.name, f"placeholder: {_package(spec.name)} is not bundled")
        module.__path__ = []
        return module

    def exec_module(self, module: types.ModuleType) -> None:
        """Nothing to run: the attributes appear on demand."""


def present(name: str) -> bool:
    """Whether module ``name`` can be found on ``sys.path``, without importing its parents.

    ``PathFinder`` consults the path hooks, so the bundle's own archive counts as well.
    """
    *parents, last = name.split(".")
    paths = [os.path.join(entry, *parents) for entry in sys.path if isinstance(entry, str)]
    try:
        return importlib.machinery.PathFinder.find_spec(last, paths) is not None
    except (ImportError, ValueError):
        return False


def install() -> list[str]:
    """Put a :class:`PlaceholderFinder` first in ``sys.meta_path`` for the missing packages.

    Returns
    -------
    list of str
        The packages that got a placeholder: those of :data:`PLACEHOLDERS` that are neither
        importable (:func:`present`) nor already answered by a placeholder.
    """
    answered = {
        package
        for finder in sys.meta_path
        if type(finder).__name__ == "PlaceholderFinder"
        for package in getattr(finder, "packages", ())
    }
    missing = [name for name in PLACEHOLDERS if name not in answered and not present(name)]
    if missing:
        sys.meta_path.insert(0, PlaceholderFinder(missing))
    return missing


if getattr(sys, "frozen", False):
    install()
