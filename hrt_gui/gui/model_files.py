"""File → Import model… / Export model…: the model file shared with the CLI.

The GUI keeps its model inside the project; the CLI's commands take ``--model`` (a
``model.json`` written by ``hrt identify``, or a project ``.h5``). Exporting writes the
session's model with :func:`hrt_gui.io.model_file.write_model` (atomically, the same
JSON ``hrt iterate --model`` reads); importing reads a model file or a project's model
with :func:`hrt_gui.io.model_file.read_model` and replaces the session's model through
an undoable command.
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtGui import QUndoStack
from PySide6.QtWidgets import QFileDialog, QWidget

from hrt_gui.errors import InputError
from hrt_gui.gui.commands import set_model
from hrt_gui.gui.state import Session
from hrt_gui.model.plant_model import PlantModel

MODEL_FILTER = "Model files (*.json);;Project files (*.h5 *.hdf5);;All files (*)"


def export_model(session: Session, path: Path) -> None:
    """Write the session's model to ``path`` (JSON).

    Raises
    ------
    InputError
        No model yet, or the file cannot be written (naming it).
    """
    from hrt_gui.io.model_file import write_model

    if session.model is None:
        raise InputError("the project has no model yet: identify one first")
    write_model(path, session.model)


def import_model(stack: QUndoStack, session: Session, path: Path) -> PlantModel:
    """Read a model file (or a project's model) and make it the session's model (undoable).

    Raises
    ------
    InputError
        The file is not a valid model file or project with a model.
    """
    from hrt_gui.io.model_file import read_model

    model = read_model(path)
    set_model(stack, session, model, f"import model from {Path(path).name}")
    return model


def export_model_dialog(parent: QWidget, session: Session) -> Path | None:
    """Ask for a file and export the model to it; the path written, or None."""
    from hrt_gui.gui.crash import show_error

    path, _ = QFileDialog.getSaveFileName(parent, "Export model", "model.json", MODEL_FILTER)
    if not path:
        return None
    try:
        export_model(session, Path(path))
    except InputError as exc:
        show_error(parent, "Cannot export the model", exc)
        return None
    return Path(path)


def import_model_dialog(parent: QWidget, stack: QUndoStack, session: Session) -> Path | None:
    """Ask for a model file or project and import its model; the path read, or None."""
    from hrt_gui.gui.crash import show_error

    path, _ = QFileDialog.getOpenFileName(parent, "Import model", "", MODEL_FILTER)
    if not path:
        return None
    try:
        import_model(stack, session, Path(path))
    except InputError as exc:
        show_error(parent, "Cannot import the model", exc)
        return None
    return Path(path)
