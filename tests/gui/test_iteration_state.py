"""The iteration panel's state and controller without widgets.

:class:`~hrt_gui.gui.iteration_state.IterationState` is read with a plain stand-in for the
session; :class:`~hrt_gui.gui.panels.iteration_controller.IterationController` talks to
a recording stand-in for its view (the ``IterationView`` interface), so what it asks of
the panel is all a test sees.
"""

from __future__ import annotations

import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from hrt_gui.gui import iteration_state
from hrt_gui.gui.iteration_state import DEFAULTS, IterationState
from hrt_gui.gui.panels.iteration_controller import IterationController
from hrt_gui.gui.state import IterationRun
from hrt_gui.record import DriveSignal


class FakeSession:
    """The parts of the session the state and controller read."""

    def __init__(self, runs=(), settings=None, model=None):
        self.iterations = list(runs)
        self.model = model
        self.settings = {"iteration": settings} if settings else {}

    def setting(self, key):
        return self.settings.get(key)


class FakeView:
    """Records every call of the controller on its view."""

    def __init__(self):
        self.calls: list[tuple] = []

    def __getattr__(self, name):
        return lambda *args, **kwargs: self.calls.append((name, *args))


def _drive(n=100):
    return DriveSignal(np.arange(n) * 1e-4, np.full(n, 2.5))


def _run(index, e_max=None, **settings):
    record = None if e_max is None else SimpleNamespace(name=f"record {index}")
    return IterationRun(
        index,
        _drive(),
        record=record,
        e_max_m_s=np.nan if e_max is None else e_max,
        settings=settings,
    )


def test_state_and_controller_import_no_widgets():
    """The state imports no Qt at all; the controller no widget module."""
    code = (
        "import sys\n"
        "import hrt_gui.gui.iteration_state\n"
        "assert not [m for m in sys.modules if m.startswith('PySide6')], 'state imports Qt'\n"
        "import hrt_gui.gui.panels.iteration_controller\n"
        "bad = [m for m in sys.modules if m.split('.')[-1] in ('QtWidgets', 'pyqtgraph')]\n"
        "assert not bad, bad\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


def test_settings_have_defaults_filled_in():
    state = IterationState(FakeSession(settings={"method": "linear", "use_model_c1": True}))
    values = state.values()
    assert values["method"] == "linear"
    assert values["p"] == DEFAULTS["p"]
    assert state.c1_setting() is None  # the model's c₁(U) is ticked
    assert IterationState(FakeSession()).c1_setting() == DEFAULTS["c1"]


def test_learn_from_latest_or_best_and_the_pending_drive():
    runs = [_run(0, 1.6), _run(1, 0.5, learned_from=0), _run(2, 0.9, learned_from=1), _run(3)]
    state = IterationState(FakeSession(runs))
    assert state.pending() is runs[3] and state.next_index() == 4
    assert state.latest_measured() is runs[2]
    assert state.base_run() is runs[2]  # the paper: the newest run
    state.session.settings["iteration"] = {"learn_from": "best"}
    assert state.base_run() is runs[1]  # the smallest e_max so far
    assert state.source_run(runs[3]) is runs[1]  # no parent recorded: the base run


def test_window_is_the_loading_widened(monkeypatch):
    monkeypatch.setattr(iteration_state.backend, "loading_span", lambda record: (0.040, 0.046))
    state = IterationState(FakeSession([_run(0, 1.0)]))
    before, after = DEFAULTS["window_before_s"], DEFAULTS["window_after_s"]
    assert state.window() == pytest.approx((0.040 - before, 0.046 + after))
    values = state.window_values(0.035, 0.049)
    assert values["window_before_s"] == pytest.approx(0.005)
    assert values["window_after_s"] == pytest.approx(0.003)
    assert IterationState(FakeSession()).window_values(0.0, 1.0) is None


def test_pending_summary_leaves_the_warnings_to_the_banner():
    pending = _run(1, safety="safe", check_before_shot=["trusted up to 787 Hz", "WARNING: x"])
    state = IterationState(FakeSession([_run(0, 1.0), pending]))
    assert state.pending_summary().splitlines() == [
        "newest drive 1: safe",
        "check before the shot:",
        "trusted up to 787 Hz",
    ]
    assert IterationState(FakeSession([_run(0, 1.0)])).pending_summary() == ""


def test_check_view_follows_the_pending_drive_and_the_model():
    model = object()
    pending = _run(1, check_before_shot=["stored line"])
    session = FakeSession([_run(0, 1.0), pending], model=model)
    state = IterationState(session)
    # A project opened from file: only the stored text.
    assert state.check_view().lines == ["stored line"] and state.check_view().check is None
    forecast = np.linspace(4.0, 5.0, pending.drive.time_s.size)
    check = SimpleNamespace(forecast_velocity_m_s=forecast)
    state.shot = (pending.drive, model, check)
    view = state.check_view()
    assert view.check is check and not view.stale
    np.testing.assert_array_equal(view.forecast[1], forecast)
    pending.predicted_velocity_m_s = forecast  # the update's own prediction: one curve
    assert state.check_view().forecast is None
    session.model = object()  # the model was edited after the check
    assert state.check_view().stale
    state.shot = (_drive(), model, check)  # made for another drive
    assert state.check_view().check is None


@pytest.mark.parametrize(
    ("action", "title"),
    [
        ("run_on_virtual_machine", "Nothing to run"),
        ("fit", "Nothing to learn from"),
        ("check_pending", "Nothing to check"),
        ("make_initial_drive", "No model"),
    ],
)
def test_controller_explains_what_is_missing_through_its_view(action, title):
    view = FakeView()
    session = FakeSession([_run(0, 1.0)])
    controller = IterationController(session, None, IterationState(session), view)
    getattr(controller, action)()
    assert [call[:2] for call in view.calls] == [("show_error", title)]
    assert len(session.iterations) == 1  # the history is untouched


def test_controller_refuses_a_window_without_loading():
    view = FakeView()
    session = FakeSession()
    controller = IterationController(session, None, IterationState(session), view)
    controller.set_window(0.0, 0.1)
    assert view.calls == [
        ("set_status", "the profiling window needs a run with loading (force > 1 kN)")
    ]


def test_penalty_scale_follows_how_the_forecasts_came_true():
    """Each measured model-based run with its forecast is one outcome of the ratio test."""

    def run(index, test, parent=None, forecast=None):
        settings = {} if parent is None else {"learned_from": parent}
        if forecast is not None:
            settings["forecast_e_max_test_m_s"] = forecast
        r = _run(index, e_max=test, **settings)
        r.e_max_to_fracture_m_s = test
        return r

    assert IterationState(FakeSession([run(0, 1.0)])).q_penalty_scale() == 1.0
    # Promised 1.0 → 0.2, delivered 0.9: the model promised too much, λ_Q × 4.
    poor = [run(0, 1.0), run(1, 0.9, parent=0, forecast=0.2)]
    assert IterationState(FakeSession(poor)).q_penalty_scale() == 4.0
    # Then promised 0.9 → 0.5 and delivered 0.45: back to 1.
    good = [*poor, run(2, 0.45, parent=1, forecast=0.5)]
    assert IterationState(FakeSession(good)).q_penalty_scale() == 1.0
    # A pending drive (no record yet) and a drive without a forecast do not count.
    pending = [*poor, run(2, None, parent=1, forecast=0.5), run(3, 0.1, parent=1)]
    assert IterationState(FakeSession(pending)).q_penalty_scale() == 4.0
    # Nor does a forecast the history could not store: a flag, a negative speed (the
    # CLI's history reads them the same way, io.runs.run_forecast).
    for unreadable in (True, -0.2):
        odd = [*poor, run(2, 0.45, parent=1, forecast=unreadable)]
        assert IterationState(FakeSession(odd)).q_penalty_scale() == 4.0
        assert IterationState(FakeSession(odd)).forecast_pair(odd[2]) is None


def test_best_run_is_judged_over_the_test_not_by_eq35_as_written():
    """The headline figure (hit → break) picks the best run; eq. 35 only without a break."""
    run0, run1 = _run(0, e_max=2.0), _run(1, e_max=1.0, learned_from=0)
    # By eq. 35 as written run 1 is better (its ringing after the break was shorter); over
    # the test itself run 0 is.
    run0.e_max_to_fracture_m_s, run1.e_max_to_fracture_m_s = 0.5, 0.8
    state = IterationState(FakeSession([run0, run1], settings={"learn_from": "best"}))
    assert state.base_run() is run0
    # A record whose break was not found is judged by eq. 35 as written.
    run0.e_max_to_fracture_m_s = np.nan
    assert state.base_run() is run1


def test_the_forecast_plant_holds_once_a_shot_chose_it_and_the_pair_needs_both_records():
    """The lineage keeps a plant a drive was computed with; the rule asks about a shot
    only when its drive's parent is measured and its forecast is known."""
    runs = [
        _run(0, 1.0),
        _run(1, 0.8, learned_from=0, forecast_e_max_test_m_s=0.2),
        _run(2, None, learned_from=1, forecast_e_max_test_m_s=0.3),
        _run(3, 0.5, learned_from=1),
    ]
    state = IterationState(FakeSession(runs))
    assert state.forecast_plant(runs[3]) == "auto"
    parent, forecast = state.forecast_pair(runs[1])
    assert parent is runs[0] and forecast == 0.2
    assert state.forecast_pair(runs[0]) is None  # no parent
    assert state.forecast_pair(runs[2]) is None  # not measured yet
    assert state.forecast_pair(runs[3]) is None  # no forecast kept with its drive
    runs.append(_run(4, 0.3, learned_from=3, forecast_plant="linear"))
    runs.append(_run(5, 0.2, learned_from=4))
    state = IterationState(FakeSession(runs))
    # Held along the lineage (5 ← 4 ← 3 ← 1 ← 0), not on a branch that never had it.
    assert state.forecast_plant(runs[5]) == "linear"
    assert state.forecast_plant(runs[3]) == "auto" and state.forecast_plant(runs[1]) == "auto"


def test_an_update_from_a_shot_whose_change_was_foreseen_worse_than_none_is_cautious():
    """λ_Q × 4 on top of the ratio test for the update learnt from that shot only."""

    def run(index, test, parent=None, residual=None):
        settings = {} if parent is None else {"learned_from": parent}
        if residual is not None:
            settings["forecast_change_residual"] = residual
        r = _run(index, e_max=test, **settings)
        r.e_max_to_fracture_m_s = test
        return r

    runs = [run(0, 1.0), run(1, 0.5, parent=0, residual=1.6), run(2, 0.4, parent=1, residual=0.4)]
    state = IterationState(FakeSession(runs))
    assert state.q_penalty_scale() == 1.0  # no forecasts stored: the ratio test says nothing
    assert state.q_penalty_scale(runs[1]) == 4.0
    assert state.q_penalty_scale(runs[2]) == 1.0
    assert state.q_penalty_scale(runs[0]) == 1.0
    # A residual the project file holds as something else than a number counts as none.
    runs[1].settings["forecast_change_residual"] = "large"
    assert state.q_penalty_scale(runs[1]) == 1.0


def test_the_change_residual_needs_the_forecast_the_record_and_the_parents_record():
    runs = [_run(0, 1.0), _run(1, 0.5, learned_from=0)]
    state = IterationState(FakeSession(runs))
    assert state.change_residual(runs[1]) is None  # no forecast velocity kept
    runs[1].forecast_velocity_m_s = np.zeros(100)
    assert state.change_residual(runs[1]) is None  # no forecast e_max: not a model-based drive
