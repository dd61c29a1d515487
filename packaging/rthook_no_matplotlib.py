"""Runtime hook of the bundle: placeholder modules for matplotlib, which the bundle leaves out.

python-control (``hrt_gui.model.lti``) imports ``matplotlib``, ``matplotlib.pyplot``,
``matplotlib.transforms``, ``matplotlib.projections`` and ``mpl_toolkits.axisartist`` when it
is imported, for its plotting functions, and defines one class on top of
``mpl_toolkits.axisartist.angle_helper.ExtremeFinderCycle`` (``control/grid.py``). Nothing
else of matplotlib is evaluated at import, and hrt_gui never plots with python-control
(pyqtgraph draws every figure). Bundling matplotlib would add about 31 MB (matplotlib,
Pillow, fontTools, kiwisolver, contourpy and their libraries), so ``hrt-gui.spec`` leaves it
out and lists this file as a runtime hook: PyInstaller's bootloader runs it before the
application, and only in the bundle — a source tree or an installed package never executes
it, and nothing named ``matplotlib`` exists in this repository.

:func:`install` puts a finder in front of ``sys.meta_path`` that answers ``import
matplotlib...`` and ``import mpl_toolkits...`` with placeholder modules:

* any public attribute of a placeholder module is a placeholder class, so ``from
  matplotlib.transforms import Affine2D`` works and so does subclassing one;
* calling a placeholder (making an object, calling a function such as
  ``matplotlib.use``), reading one of its attributes, indexing or iterating it raises
  :class:`MatplotlibUnavailable`, an :class:`ImportError`: code that treats matplotlib as
  optional (``hrt_gui.experiments.plots``: PNGs only when matplotlib exists) takes its
  no-matplotlib branch, and a python-control plot function fails with one clear message.

The finder is installed only in a frozen application and only when no real matplotlib is
importable, so it never shadows one.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import sys
import types
from collections.abc import Sequence

#: Top-level packages the placeholder answers for.
PACKAGES = ("matplotlib", "mpl_toolkits")

MESSAGE = (
    "matplotlib is not part of this bundle ({name}): the application draws with pyqtgraph; "
    "python-control's plotting functions need a source install with matplotlib"
)


class MatplotlibUnavailable(ImportError):
    """Raised when a placeholder of the bundle's missing matplotlib is used."""


def _unavailable(name: str) -> MatplotlibUnavailable:
    return MatplotlibUnavailable(MESSAGE.format(name=name), name=name.split(".")[0])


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
    """A matplotlib module of which every public attribute is a placeholder class."""

    def __getattr__(self, attribute: str) -> object:
        if attribute.startswith("__"):
            raise AttributeError(attribute)
        placeholder = _PlaceholderType(attribute, (), {"__module__": self.__name__})
        setattr(self, attribute, placeholder)
        return placeholder


class PlaceholderFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds and creates placeholder modules for :data:`PACKAGES` and their submodules."""

    def find_spec(
        self,
        fullname: str,
        path: Sequence[str] | None = None,
        target: types.ModuleType | None = None,
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname.split(".")[0] not in PACKAGES:
            return None
        return importlib.machinery.ModuleSpec(fullname, self, is_package=True)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        module = _PlaceholderModule(spec.name, "placeholder: matplotlib is not bundled")
        module.__path__ = []
        return module

    def exec_module(self, module: types.ModuleType) -> None:
        """Nothing to run: the attributes appear on demand."""


def _importable(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


def install() -> bool:
    """Put :class:`PlaceholderFinder` first in ``sys.meta_path``, unless matplotlib exists.

    Returns
    -------
    bool
        True when the finder was installed; False when a real matplotlib (or a finder of
        this hook) is already there.
    """
    if any(isinstance(finder, PlaceholderFinder) for finder in sys.meta_path):
        return False
    if any(_importable(name) for name in PACKAGES):
        return False
    sys.meta_path.insert(0, PlaceholderFinder())
    return True


if getattr(sys, "frozen", False):
    install()
