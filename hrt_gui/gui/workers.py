"""One way to run core work off the GUI thread, with progress and cancel.

A :class:`TaskRunner` belongs to one panel and runs at most one task at a time: a new
request cancels the running one ("latest wins", as napari's thread workers do), and a
result that arrives from a superseded task is dropped. The core callable sees only the
plain ``progress(fraction, message)`` callback and a :class:`~hrt_gui.tasks.CancelToken`
(the Orange3 ``TaskState`` pattern); it never sees Qt. Results and errors come back as
signals, which Qt queues to the GUI thread because the runner lives there.

:class:`TaskBar` is the matching progress bar with a cancel button.
"""

from __future__ import annotations

import itertools
import logging
import threading
from collections.abc import Callable
from typing import Any

from PySide6.QtCore import QObject, QRunnable, QThreadPool, Signal
from PySide6.QtWidgets import QHBoxLayout, QLabel, QProgressBar, QPushButton, QWidget

from hrt_gui.errors import Cancelled
from hrt_gui.tasks import CancelToken, ProgressCallback

log = logging.getLogger(__name__)

#: A core callable as the runner calls it: ``fn(progress, cancel) -> result``.
TaskFunction = Callable[[ProgressCallback, CancelToken], Any]

_ids = itertools.count(1)


class _Relay(QObject):
    """Carries a task's events from the pool thread to the GUI thread."""

    progress = Signal(int, float, str)
    finished = Signal(int, object)
    failed = Signal(int, object)
    cancelled = Signal(int)


class _Running:
    """How many of one runner's jobs have not returned, counted in the pool threads.

    :meth:`TaskRunner.wait` blocks the GUI thread, so it cannot count on the relay's
    queued signals; the jobs report their end here directly.
    """

    def __init__(self) -> None:
        self._count = 0
        self._changed = threading.Condition()

    def begin(self) -> None:
        with self._changed:
            self._count += 1

    def end(self) -> None:
        with self._changed:
            self._count -= 1
            self._changed.notify_all()

    def wait_idle(self, timeout_s: float) -> bool:
        with self._changed:
            return self._changed.wait_for(lambda: self._count == 0, timeout_s)


class _Job(QRunnable):
    def __init__(
        self,
        task_id: int,
        fn: TaskFunction,
        token: CancelToken,
        relay: _Relay,
        running: _Running,
    ) -> None:
        super().__init__()
        self.setAutoDelete(True)
        self._id, self._fn, self._token, self._relay = task_id, fn, token, relay
        self._running = running

    def run(self) -> None:  # runs in a pool thread
        def progress(fraction: float, message: str = "") -> None:
            self._relay.progress.emit(self._id, float(fraction), str(message))

        try:
            result = self._fn(progress, self._token)
        except Cancelled:
            self._relay.cancelled.emit(self._id)
        except BaseException as exc:  # delivered to the GUI thread, shown there
            log.debug("task %s failed", self._id, exc_info=True)
            self._relay.failed.emit(self._id, exc)
        else:
            if self._token.cancelled:
                self._relay.cancelled.emit(self._id)
            else:
                self._relay.finished.emit(self._id, result)
        finally:
            self._running.end()


class _Call(QRunnable):
    """A pool job without result or signals (see :func:`start_once`)."""

    def __init__(self, fn: Callable[[], None]) -> None:
        super().__init__()
        self.setAutoDelete(True)
        self._fn = fn

    def run(self) -> None:  # runs in a pool thread
        try:
            self._fn()
        except Exception:  # a warm-up that fails only means the first real call is slower
            log.debug("background call failed", exc_info=True)


_started_once: set[str] = set()


def start_once(key: str, fn: Callable[[], None], pool: QThreadPool | None = None) -> bool:
    """Run ``fn()`` in the thread pool the first time ``key`` is seen in this process.

    For preparations without a result, such as loading compiled code before the
    operator's first action needs it. Returns whether it was started now.
    """
    if key in _started_once:
        return False
    _started_once.add(key)
    (pool or QThreadPool.globalInstance()).start(_Call(fn))
    return True


class TaskRunner(QObject):
    """Runs one core task at a time in a thread pool for one panel.

    Signals
    -------
    started(str)
        A task with this description started.
    progress(float, str)
        Fraction done (0–1) and a message from the current task.
    finished(object)
        The current task's result.
    failed(object)
        The exception the current task raised.
    cancelled()
        The current task stopped on request.
    busy_changed(bool)
        Whether a task of this runner is running.
    """

    started = Signal(str)
    progress = Signal(float, str)
    finished = Signal(object)
    failed = Signal(object)
    cancelled = Signal()
    busy_changed = Signal(bool)

    def __init__(self, parent: QObject | None = None, pool: QThreadPool | None = None) -> None:
        super().__init__(parent)
        self._pool = pool or QThreadPool.globalInstance()
        self._relay = _Relay(self)
        self._relay.progress.connect(self._on_progress)
        self._relay.finished.connect(self._on_finished)
        self._relay.failed.connect(self._on_failed)
        self._relay.cancelled.connect(self._on_cancelled)
        self._current: int | None = None
        self._token: CancelToken | None = None
        self._callbacks: dict[int, tuple[Callable[[Any], None] | None, Any]] = {}
        self._pending = 0
        self._running = _Running()
        self.description = ""

    @property
    def busy(self) -> bool:
        """Whether the current task is still running."""
        return self._current is not None

    @property
    def pending(self) -> int:
        """Tasks of this runner (current or superseded) that have not yet returned."""
        return self._pending

    def start(
        self,
        fn: TaskFunction,
        description: str = "",
        on_result: Callable[[Any], None] | None = None,
        on_error: Callable[[BaseException], None] | None = None,
    ) -> int:
        """Run ``fn(progress, cancel)`` in the pool, cancelling any running task.

        ``on_result`` / ``on_error`` are called in the GUI thread for this task only
        (in addition to the :attr:`finished` / :attr:`failed` signals).
        """
        self.cancel()
        task_id = next(_ids)
        token = CancelToken()
        self._current, self._token = task_id, token
        self._callbacks[task_id] = (on_result, on_error)
        self._pending += 1
        self.description = description
        self.started.emit(description)
        self.busy_changed.emit(True)
        self._running.begin()
        self._pool.start(_Job(task_id, fn, token, self._relay, self._running))
        return task_id

    def cancel(self) -> None:
        """Ask the running task to stop; its result, if any, is dropped."""
        if self._token is not None:
            self._token.cancel()
        if self._current is not None:
            self._current = None
            self.cancelled.emit()
            self.busy_changed.emit(False)
        self._token = None

    def wait(self, msecs: int = 30000) -> bool:
        """Block until this runner's tasks (current and superseded) have returned.

        Other work in the same pool (another panel's task, a warm-up started with
        :func:`start_once`) is not waited for: closing the window waits for the project
        being saved, not for a warm-up that only makes a first plot faster. Their results
        reach the runner's signals once the GUI thread processes events again. Returns
        whether they returned within ``msecs``.
        """
        return self._running.wait_idle(msecs / 1000.0)

    # -- relay slots (GUI thread) ------------------------------------------------------
    def _settle(self, task_id: int) -> tuple[bool, Callable[[Any], None] | None, Any]:
        self._pending = max(0, self._pending - 1)
        callbacks = self._callbacks.pop(task_id, (None, None))
        is_current = task_id == self._current
        if is_current:
            self._current, self._token = None, None
        return is_current, *callbacks

    def _on_progress(self, task_id: int, fraction: float, message: str) -> None:
        if task_id == self._current:
            self.progress.emit(fraction, message)

    def _on_finished(self, task_id: int, result: object) -> None:
        is_current, on_result, _ = self._settle(task_id)
        if not is_current:
            return
        self.busy_changed.emit(False)
        if on_result is not None:
            on_result(result)
        self.finished.emit(result)

    def _on_failed(self, task_id: int, exc: object) -> None:
        is_current, _, on_error = self._settle(task_id)
        if not is_current:
            return
        self.busy_changed.emit(False)
        if on_error is not None:
            on_error(exc)
        self.failed.emit(exc)

    def _on_cancelled(self, task_id: int) -> None:
        is_current, _, _ = self._settle(task_id)
        if is_current:
            self.busy_changed.emit(False)
            self.cancelled.emit()


class TaskBar(QWidget):
    """Progress bar, message and cancel button bound to a :class:`TaskRunner`."""

    def __init__(self, runner: TaskRunner, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.runner = runner
        layout = QHBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.label = QLabel("")
        self.bar = QProgressBar()
        self.bar.setRange(0, 1000)
        self.bar.setTextVisible(False)
        self.bar.setMaximumHeight(14)
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.setToolTip("Stop the running computation (Esc)")
        self.cancel_button.clicked.connect(runner.cancel)
        layout.addWidget(self.label, 1)
        layout.addWidget(self.bar, 2)
        layout.addWidget(self.cancel_button)
        runner.started.connect(self._on_started)
        runner.progress.connect(self._on_progress)
        runner.busy_changed.connect(self._on_busy)
        self._on_busy(False)

    def _on_started(self, description: str) -> None:
        self.label.setText(description)
        self.bar.setValue(0)

    def _on_progress(self, fraction: float, message: str) -> None:
        self.bar.setValue(round(1000 * fraction))
        if message:
            self.label.setText(f"{self.runner.description}: {message}")

    def _on_busy(self, busy: bool) -> None:
        self.bar.setVisible(busy)
        self.cancel_button.setVisible(busy)
        if not busy:
            self.label.setText("")
