"""The worker: results, errors, progress and "latest wins" cancellation in the GUI thread."""

from __future__ import annotations

import threading

import pytest
from PySide6.QtCore import QThread
from PySide6.QtWidgets import QApplication

from hrt_gui.errors import InputError
from hrt_gui.gui.workers import TaskBar, TaskRunner


def test_result_arrives_in_the_gui_thread(qtbot):
    runner = TaskRunner()
    seen_threads = []

    def work(progress, cancel):
        seen_threads.append(QThread.currentThread())
        progress(0.5, "half")
        return 42

    got = []
    with qtbot.waitSignal(runner.finished, timeout=10000) as blocker:
        runner.start(work, "answer", on_result=lambda r: got.append((r, QThread.currentThread())))
    assert blocker.args == [42]
    assert got[0][0] == 42
    assert got[0][1] is QApplication.instance().thread()
    assert seen_threads[0] is not QApplication.instance().thread()
    assert not runner.busy


def test_error_is_delivered_not_raised(qtbot):
    runner = TaskRunner()

    def work(progress, cancel):
        raise InputError("bad record", "x.csv")

    with qtbot.waitSignal(runner.failed, timeout=10000) as blocker:
        runner.start(work, "failing")
    assert isinstance(blocker.args[0], InputError)
    assert "bad record" in str(blocker.args[0])


def test_new_request_cancels_the_old_one(qtbot):
    runner = TaskRunner()
    release = threading.Event()
    results = []

    def slow(progress, cancel):
        # Stops only when cancelled (or released): the second start must cancel it.
        while not cancel.cancelled and not release.wait(0.01):
            pass
        cancel.check()
        return "slow"

    runner.finished.connect(results.append)
    runner.start(slow, "slow")
    with qtbot.waitSignal(runner.finished, timeout=10000):
        runner.start(lambda p, c: "fast", "fast")
    release.set()
    qtbot.waitUntil(lambda: runner.pending == 0, timeout=10000)
    assert results == ["fast"]


def test_cancel_button_stops_the_task(qtbot):
    runner = TaskRunner()
    bar = TaskBar(runner)
    qtbot.addWidget(bar)
    bar.show()
    started = threading.Event()

    def endless(progress, cancel):
        started.set()
        while True:
            progress(0.1, "working")
            cancel.check()
            threading.Event().wait(0.005)

    runner.start(endless, "endless")
    assert started.wait(5)
    qtbot.waitUntil(lambda: bar.bar.value() == 100, timeout=5000)
    assert bar.cancel_button.isVisible()
    with qtbot.waitSignal(runner.cancelled, timeout=5000):
        bar.cancel_button.click()
    qtbot.waitUntil(lambda: runner.pending == 0, timeout=10000)
    assert not bar.cancel_button.isVisible()


@pytest.mark.parametrize("fraction, expected", [(0.0, 0), (0.25, 250), (1.0, 1000)])
def test_progress_reaches_the_bar(qtbot, fraction, expected):
    runner = TaskRunner()
    bar = TaskBar(runner)
    qtbot.addWidget(bar)
    gate = threading.Event()

    def work(progress, cancel):
        progress(fraction, "step")
        gate.wait(5)
        return None

    runner.start(work, "progress")
    qtbot.waitUntil(lambda: "step" in bar.label.text(), timeout=5000)
    assert bar.bar.value() == expected
    with qtbot.waitSignal(runner.finished, timeout=10000):
        gate.set()


def test_wait_is_for_the_runners_own_tasks_not_the_rest_of_the_pool(qtbot):
    # Closing the window waits for the project runner; a warm-up in the same pool
    # (start_once) must not hold the window open.
    from PySide6.QtCore import QThreadPool

    from hrt_gui.gui.workers import start_once

    foreign_gate, own_gate = threading.Event(), threading.Event()
    foreign_started = threading.Event()

    def foreign():
        foreign_started.set()
        foreign_gate.wait(30)

    runner = TaskRunner()
    try:
        assert start_once("test: a long warm-up in the shared pool", foreign)
        assert foreign_started.wait(10)
        assert runner.wait(10000), "an idle runner waited for another job of the pool"

        runner.start(lambda p, c: own_gate.wait(30), "own")
        assert not runner.wait(50), "the runner's own running task was not waited for"
        runner.start(lambda p, c: "second", "second")  # supersedes the first
        own_gate.set()
        assert runner.wait(10000)
        assert runner.wait(0)
    finally:
        foreign_gate.set()
        own_gate.set()
        QThreadPool.globalInstance().waitForDone(10000)
    qtbot.waitUntil(lambda: runner.pending == 0, timeout=10000)
