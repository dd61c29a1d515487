"""Optional just-in-time compilation of the integrator loops.

The forward models are integrated with fixed-step loops over scalar state (see
:mod:`hrt_gui.model.nonlinear`); numba compiles them to machine code, which is what makes a
70 ms test simulate in about a millisecond. Without numba the very same functions run as
plain Python, so correctness never depends on it. ``HRT_DISABLE_JIT=1`` forces the
fallback (useful for debugging and coverage).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

try:  # pragma: no cover - depends on the environment
    if os.environ.get("HRT_DISABLE_JIT"):
        raise ImportError("disabled by HRT_DISABLE_JIT")
    from numba import njit as _njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    _njit = None
    HAVE_NUMBA = False


def njit(func: F) -> F:
    """Compile ``func`` with ``numba.njit(cache=True)`` when numba is available."""
    if _njit is None:
        return func
    return _njit(cache=True, nogil=True)(func)
