"""Undoable edits: every change of a parameter, point or window goes through here.

One command class covers all edits: it stores the old and new value and a function that
applies a value to the :class:`~hrt_gui.gui.state.Session`. Consecutive edits of the same
key (a spin box being stepped, a region being dragged) merge into one undo step, as a
text editor merges typing.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from PySide6.QtGui import QUndoCommand, QUndoStack

from hrt_gui.gui.state import Session
from hrt_gui.model.plant_model import PlantModel

_MERGE_IDS: dict[str, int] = {}


def _merge_id(key: str) -> int:
    return _MERGE_IDS.setdefault(key, 1000 + len(_MERGE_IDS))


class SetValueCommand(QUndoCommand):
    """Set a value through ``apply``; undo applies the old value.

    Parameters
    ----------
    text
        Shown in the Edit menu ("Undo set ω₂").
    apply
        ``apply(value)`` changes the session (and announces the change).
    old, new
        Values before and after.
    merge_key
        Consecutive commands with the same key merge (only the first old value is kept).
    """

    def __init__(
        self,
        text: str,
        apply: Callable[[Any], None],
        old: Any,
        new: Any,
        merge_key: str | None = None,
    ) -> None:
        super().__init__(text)
        self._apply, self.old, self.new = apply, old, new
        self._merge_key = merge_key

    def id(self) -> int:
        return -1 if self._merge_key is None else _merge_id(self._merge_key)

    def mergeWith(self, other: QUndoCommand) -> bool:
        if not isinstance(other, SetValueCommand) or other._merge_key != self._merge_key:
            return False
        self.new = other.new
        return True

    def redo(self) -> None:
        self._apply(self.new)

    def undo(self) -> None:
        self._apply(self.old)


def set_model_parameter(
    stack: QUndoStack, session: Session, key: str, value: float, merge: bool = True
) -> None:
    """Push an undoable change of one scalar model parameter."""
    old = session.model_parameter(key)
    if old == float(value):
        return
    session.model.with_updates(**{key: float(value)})  # raises InputError before any push
    stack.push(
        SetValueCommand(
            f"set {key} = {value:.6g}",
            lambda v: session.set_model_parameter(key, v),
            old,
            float(value),
            f"model.{key}" if merge else None,
        )
    )


def set_model(stack: QUndoStack, session: Session, model: PlantModel, text: str) -> None:
    """Push an undoable replacement of the whole model (applying a fit)."""
    stack.push(SetValueCommand(text, session.set_model, session.model, model))


def set_setting(
    stack: QUndoStack, session: Session, key: str, value: Any, text: str | None = None
) -> None:
    """Push an undoable change of a project setting (windows, shut instant, targets)."""
    old = session.setting(key)
    if old == value:
        return
    stack.push(
        SetValueCommand(
            text or f"set {key}",
            lambda v: session.set_setting(key, v),
            old,
            value,
            f"setting.{key}",
        )
    )


def set_shot_field(stack: QUndoStack, session: Session, index: int, key: str, value: Any) -> None:
    """Push an undoable change of one operator field of run ``index``'s shot log.

    The value is checked before anything is pushed (:meth:`Session.set_shot_field`
    raises :class:`~hrt_gui.errors.InputError` for a bad one).
    """
    from hrt_gui.io.runs import check_strength, check_text

    old = session.shot_field(index, key)
    value = (
        check_strength(value, None, key)
        if key == "nominal_strength_N"
        else check_text(value, None, key)
    )
    if old == value:
        return
    stack.push(
        SetValueCommand(
            f"set {key.replace('_', ' ')} of run {session.iterations[index].index}",
            lambda v: session.set_shot_field(index, key, v),
            old,
            value,
        )
    )
