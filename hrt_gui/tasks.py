"""Progress reporting and cancellation for long computations, without Qt.

Core functions that take noticeable time accept ``progress`` (a plain callable
``progress(fraction, message)``) and ``cancel`` (a :class:`CancelToken`). The GUI's
worker wires both to Qt signals; the CLI prints progress or ignores it. The pattern
follows Orange3's ``TaskState``: the core only ever sees these two plain objects.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from hrt_gui.errors import Cancelled

ProgressCallback = Callable[[float, str], None]


class CancelToken:
    """A thread-safe flag that a long computation polls between steps."""

    def __init__(self) -> None:
        self._event = threading.Event()

    def cancel(self) -> None:
        """Ask the computation to stop at its next check."""
        self._event.set()

    @property
    def cancelled(self) -> bool:
        """Whether :meth:`cancel` has been called."""
        return self._event.is_set()

    def check(self) -> None:
        """Raise :class:`~hrt_gui.errors.Cancelled` if cancellation was requested."""
        if self._event.is_set():
            raise Cancelled("cancelled by the user")


def report(progress: ProgressCallback | None, fraction: float, message: str = "") -> None:
    """Call ``progress`` if one was given, clamping ``fraction`` to [0, 1]."""
    if progress is not None:
        progress(min(1.0, max(0.0, float(fraction))), message)


def check(cancel: CancelToken | None) -> None:
    """Raise :class:`~hrt_gui.errors.Cancelled` if ``cancel`` was triggered."""
    if cancel is not None:
        cancel.check()
