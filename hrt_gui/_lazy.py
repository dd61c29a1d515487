"""Package attributes loaded on first use (PEP 562), so importing one submodule stays cheap.

``from hrt_gui.learning import iterate`` must not make ``hrt --help`` or the start window
import scipy, python-control and matplotlib: a package lists which submodule defines each
public name, and the name is imported when it is first looked up.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any


def lazy_exports(
    package: str, namespace: dict[str, Any], home: dict[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` of ``package`` for the names of ``home``.

    Parameters
    ----------
    package
        The package's ``__name__``.
    namespace
        The package's ``globals()``: a name once loaded is stored there, so later look-ups
        do not come back here.
    home
        Public name -> the submodule (relative to ``package``) that defines it.
    """

    def __getattr__(name: str) -> Any:
        module = home.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted({*namespace, *home})

    return __getattr__, __dir__
