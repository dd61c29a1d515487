"""Session events and undoable commands (no windows needed)."""

from __future__ import annotations

import pytest
from PySide6.QtGui import QUndoStack

from hrt_gui.errors import InputError
from hrt_gui.gui.commands import set_model_parameter, set_setting
from hrt_gui.gui.state import Session
from hrt_gui.identification.physical import initial_model
from hrt_gui.model.parameters import load_reference_machine


@pytest.fixture
def session():
    machine = load_reference_machine()
    s = Session(machine)
    s.replace(machine, {}, initial_model(machine))
    return s


def test_parameter_edit_undo_redo_and_events(session):
    stack = QUndoStack()
    seen = []
    session.model_changed.connect(lambda m: seen.append(m.omega2))
    old = session.model.omega2
    set_model_parameter(stack, session, "omega2", 1000.0)
    assert session.model.omega2 == 1000.0 and session.dirty
    stack.undo()
    assert session.model.omega2 == old
    stack.redo()
    assert session.model.omega2 == 1000.0
    assert seen == [1000.0, old, 1000.0]


def test_consecutive_edits_of_one_key_merge(session):
    stack = QUndoStack()
    old = session.model.zeta20
    for value in (0.01, 0.02, 0.03):
        set_model_parameter(stack, session, "zeta20", value)
    assert stack.count() == 1
    stack.undo()
    assert session.model.zeta20 == old


def test_invalid_value_is_refused_without_a_command(session):
    stack = QUndoStack()
    with pytest.raises(InputError):
        set_model_parameter(stack, session, "omega2", -5.0)
    assert stack.count() == 0


def test_setting_command(session):
    stack = QUndoStack()
    set_setting(stack, session, "calibration_windows", {"a": [0.1, 0.2]})
    set_setting(stack, session, "calibration_windows", {"a": [0.1, 0.3]})
    assert session.setting("calibration_windows") == {"a": [0.1, 0.3]}
    stack.undo()
    assert session.setting("calibration_windows") is None
