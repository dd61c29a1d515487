"""Optional compilation of the integrator loops: just in time (numba) or ahead of time.

The forward models are integrated with fixed-step loops over scalar state (see
:mod:`hrt_gui.model.nonlinear`); numba compiles them to machine code, which is what makes a
70 ms test simulate in about a millisecond. Without numba the very same functions run as
plain Python, so correctness never depends on it. ``HRT_DISABLE_JIT=1`` forces the
fallback (useful for debugging and coverage).

A bundle built by ``packaging/hrt-gui.spec`` may instead carry ``hrt_gui/_aot_kernels``, an
extension module that ``packaging/build_aot.py`` compiled with ``numba.pycc`` for the argument
types the application uses, and the manifest ``_aot_kernels.json`` beside it. In a frozen
application (or with ``HRT_AOT=1`` from a source tree) :func:`njit` then returns a wrapper
that checks the arguments against each compiled signature and calls the first that matches;
other arguments, and kernels missing from the manifest, run the Python function (numba is
not in such a bundle). The check is done
here because the extension's own argument conversion accepts an array of any dtype or layout.

In a frozen application that does use numba, its cache goes to a per-user folder
(:func:`user_cache_dir`, one subfolder per executable), set before numba is imported, so a
bundle compiles once per user rather than once per working directory. numba honours that
folder only for functions whose source file exists, so such a bundle carries the package's
``.py`` files (``packaging/hrt-gui.spec``).

numba is imported on the first call of a kernel, not when a module defining one is
imported: :func:`njit` returns a :class:`LazyKernel`, which builds numba's dispatcher
(``numba.njit(cache=True)``, loading the compiled code from the disk cache when it is
there) when it is first called. Importing numba takes about half a second, and more in the
GUI, where PySide6 inspects every module imported after it; the start window and the
commands that never run a kernel (``hrt metrics``, for one) do not pay for it. A kernel
that calls another compiles as before: numba types a :class:`LazyKernel` as its
dispatcher. On first use the defining module's name is rebound to numba's dispatcher, so
tools that look for numba dispatchers in modules (``packaging/build_aot.py``) find every
kernel that has run.

numba checks a cached kernel against its own source file only. A kernel that calls a
kernel of another file (the coupled plants of ``learning/model_based`` share
``coupled_linear.specimen_force``) keeps the old callee compiled in until its own file
changes. After editing a kernel that others call, delete the ``*.nbi`` / ``*.nbc`` files
in the ``__pycache__`` folders (or point ``NUMBA_CACHE_DIR`` to an empty folder). pip
writes every file of an installation with a new time stamp, so an upgrade is not affected.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import json
import numbers
import os
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

F = TypeVar("F", bound=Callable[..., Any])

AOT_MODULE = "hrt_gui._aot_kernels"


def frozen() -> bool:
    """Whether this runs from a PyInstaller bundle."""
    return bool(getattr(sys, "frozen", False))


def user_cache_dir(platform: str | None = None, env: dict[str, str] | None = None) -> Path:
    """The per-user folder for numba's cache: ``<cache>/hrt_gui/numba``.

    ``<cache>`` is ``$XDG_CACHE_HOME`` (else ``~/.cache``) on Linux, ``~/Library/Caches`` on
    macOS and ``%LOCALAPPDATA%`` on Windows.
    """
    platform = sys.platform if platform is None else platform
    env = dict(os.environ) if env is None else env
    if platform.startswith("win"):
        base = Path(env.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    elif platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(env.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "hrt_gui" / "numba"


def export_name(module: str, qualname: str, index: int) -> str:
    """The symbol of signature ``index`` of kernel ``module.qualname`` in the AOT extension."""
    return f"{module.replace('.', '_')}__{qualname.replace('.', '_')}__{index}"


if frozen() and not os.environ.get("NUMBA_CACHE_DIR"):
    # numba reads this when it is first imported (on the first kernel call). One folder per
    # executable: a frozen application's cache entries are stamped with its executable, so
    # hrt and hrt-gui sharing one folder would invalidate each other's kernels.
    os.environ["NUMBA_CACHE_DIR"] = str(user_cache_dir() / Path(sys.executable).stem)

#: numba is installed and not disabled by ``HRT_DISABLE_JIT``; it is imported on the first
#: kernel call (:class:`LazyKernel`), so finding it here costs no import.
HAVE_NUMBA = not os.environ.get("HRT_DISABLE_JIT") and importlib.util.find_spec("numba") is not None


def _load_aot() -> tuple[Any, dict[str, Any]] | None:
    """The AOT extension and its manifest, when they are to be used and present."""
    if os.environ.get("HRT_DISABLE_JIT"):
        return None
    if not (frozen() or os.environ.get("HRT_AOT")):
        return None
    try:
        module = importlib.import_module(AOT_MODULE)
        manifest_path = Path(module.__file__ or "").with_name("_aot_kernels.json")
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    except (ImportError, OSError, ValueError):
        return None
    return module, manifest


_AOT = _load_aot()
#: Compiled loops are available: numba, or the ahead-of-time extension of a bundle.
HAVE_COMPILED = HAVE_NUMBA or _AOT is not None


def _accepts(spec: str) -> Callable[[Any], bool]:
    """A test of one argument against one manifest type (``f8``, ``i8``, ``b1``, ``f8[2,C]``)."""
    if spec == "f8":
        return lambda x: isinstance(x, numbers.Real)
    if spec == "i8":
        return lambda x: isinstance(x, numbers.Integral)
    if spec == "b1":
        return lambda x: isinstance(x, (bool, np.bool_))
    dtype, rest = spec.split("[", 1)
    ndim_text, layout = rest.rstrip("]").split(",")
    expected = np.dtype({"f8": np.float64, "i8": np.int64, "b1": np.bool_}[dtype])
    ndim = int(ndim_text)

    def check(x: Any) -> bool:
        # Writeable: the signatures are of mutable arrays, and some kernels write in place.
        return (
            isinstance(x, np.ndarray)
            and x.dtype == expected
            and x.ndim == ndim
            and (layout != "C" or x.flags.c_contiguous)
            and x.flags.writeable
            and x.flags.aligned
        )

    return check


def aot_dispatch(func: F, compiled: Sequence[tuple[Callable[..., Any], Sequence[str]]]) -> F:
    """Call the first compiled form whose argument types match, else ``func`` itself.

    Parameters
    ----------
    func
        The Python kernel (the reference semantics).
    compiled
        ``(function, argument types)`` pairs; the types as in the AOT manifest.
    """
    table = [(fn, [_accepts(s) for s in specs]) for fn, specs in compiled]

    @functools.wraps(func)
    def call(*args: Any, **kwargs: Any) -> Any:
        if not kwargs:
            for fn, checks in table:
                if len(args) == len(checks) and all(
                    c(a) for c, a in zip(checks, args, strict=True)
                ):
                    return fn(*args)
        return func(*args, **kwargs)

    call.py_func = func  # type: ignore[attr-defined]
    return call  # type: ignore[return-value]


def njit(func: F) -> F:
    """Compile ``func``: its ahead-of-time form in a bundle, else ``numba.njit(cache=True)``."""
    if _AOT is not None:
        module, manifest = _AOT
        entries = manifest.get("kernels", {}).get(f"{func.__module__}.{func.__qualname__}")
        if entries:
            compiled = [(getattr(module, name), specs) for name, specs in entries]
            return aot_dispatch(func, compiled)
        # Not compiled ahead of time: plain Python, since numba could not compile a kernel
        # that calls one of the AOT wrappers above.
        return func
    if not HAVE_NUMBA:
        return func
    if frozen() and not os.path.isabs(func.__code__.co_filename):
        # PyInstaller stores module paths relative to the bundle; numba's cache folder is
        # derived from the absolute path, which would then depend on the working directory.
        absolute = os.path.join(getattr(sys, "_MEIPASS", ""), func.__code__.co_filename)
        func.__code__ = func.__code__.replace(co_filename=absolute)
    return LazyKernel(func)  # type: ignore[return-value]


#: Held while LazyKernel is registered with numba and while a built dispatcher is stored;
#: never while numba works (a compilation holds numba's own lock and may type another
#: LazyKernel, which would then wait on this one).
_LOCK = threading.Lock()
_numba_ready = False


def _import_numba() -> Any:
    """``numba``, with :class:`LazyKernel` made known to its type inference (once)."""
    global _numba_ready
    import numba

    with _LOCK:
        if not _numba_ready:
            from numba.core import types
            from numba.extending import typeof_impl

            @typeof_impl.register(LazyKernel)
            def _typeof_lazy_kernel(value: LazyKernel, context: Any) -> Any:
                # A kernel calling another sees the callee's global: type it as the dispatcher.
                return types.Dispatcher(value.dispatcher())

            _numba_ready = True
    return numba


class LazyKernel:
    """A kernel whose numba dispatcher is built on its first call (module docstring).

    Calls, and any attribute numba's dispatcher has (``stats``, ``signatures``,
    ``_cache``), go to the dispatcher; ``py_func`` is the Python function, available
    without numba.

    Parameters
    ----------
    func
        The kernel's Python function.
    """

    def __init__(self, func: Callable[..., Any]) -> None:
        functools.update_wrapper(self, func)
        self.py_func = func
        self._dispatcher: Any = None

    def dispatcher(self) -> Any:
        """numba's dispatcher (``numba.njit(cache=True, nogil=True)``), built on first use."""
        if self._dispatcher is not None:
            return self._dispatcher
        try:
            numba = _import_numba()
        except ImportError:  # pragma: no cover - a broken numba installation
            # As when numba is missing: the kernel runs as plain Python.
            built: Any = self.py_func
        else:
            # Two threads calling a kernel first may both build a dispatcher (cheap: it
            # compiles nothing yet); the first stored is the one every caller uses.
            built = numba.njit(cache=True, nogil=True)(self.py_func)
        with _LOCK:
            if self._dispatcher is None:
                self._dispatcher = built
                module = sys.modules.get(self.py_func.__module__)
                name = self.py_func.__name__
                if module is not None and vars(module).get(name) is self:
                    setattr(module, name, built)
        return self._dispatcher

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.dispatcher()(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name in ("_dispatcher", "py_func"):
            raise AttributeError(name)
        return getattr(self.dispatcher(), name)

    def __repr__(self) -> str:
        state = "built" if self._dispatcher is not None else "not built yet"
        return f"<LazyKernel {self.py_func.__module__}.{self.py_func.__qualname__} ({state})>"
