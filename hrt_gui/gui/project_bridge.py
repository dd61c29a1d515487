"""Between the GUI session and the project file of :mod:`hrt_gui.io.project` (Qt-free).

The session's iteration runs are the project file's (:class:`hrt_gui.io.runs.IterationRun`,
shot log included), so a project saved by the GUI opens in the CLI and vice versa.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hrt_gui.gui.state import Session


def session_to_project(session: Session) -> Any:
    """A :class:`hrt_gui.io.project.Project` holding the session's content."""
    from hrt_gui.io.project import Project

    return Project(
        machine=session.machine,
        records=dict(session.records),
        model=session.model,
        iterations=list(session.iterations),
        settings={**session.settings, "record_order": list(session.records)},
    )


def save_session(session: Session, path: str | Path) -> Path:
    """Write the session to a project file (atomically, by the IO package)."""
    from hrt_gui.io.project import save_project

    path = Path(path)
    save_project(path, session_to_project(session))
    return path


def load_project_parts(path: str | Path) -> dict[str, Any]:
    """Read a project file into the keyword arguments of :meth:`Session.replace`.

    Raises
    ------
    InputError
        For a missing, foreign or malformed file (from :func:`load_project`).
    """
    from hrt_gui.io.project import load_project

    path = Path(path)
    return project_parts(load_project(path), path)


def salvage_project_parts(path: str | Path) -> tuple[dict[str, Any], list[str]]:
    """The intact parts of a damaged project file, and what could not be read.

    Raises
    ------
    InputError
        If nothing can be salvaged (not an HDF5 project at all).
    """
    from hrt_gui.io.project import salvage_project

    path = Path(path)
    project, problems = salvage_project(path)
    return project_parts(project, path), problems


def project_parts(project: Any, path: Path) -> dict[str, Any]:
    """The keyword arguments of :meth:`Session.replace` for a loaded project."""
    from hrt_gui.model.parameters import load_reference_machine

    runs = list(project.iterations)
    settings = dict(project.settings or {})
    # HDF5 lists groups alphabetically; the GUI shows records in the order they came.
    order = [n for n in settings.pop("record_order", []) if n in project.records]
    records = {n: project.records[n] for n in order}
    records.update({n: v for n, v in project.records.items() if n not in records})
    machine = project.machine
    if machine is None and project.model is not None:
        machine = project.model.machine
    return {
        "machine": machine if machine is not None else load_reference_machine(),
        "records": records,
        "model": project.model,
        "iterations": runs,
        "settings": settings,
        "path": path,
    }


def is_project_file(path: str | Path) -> bool:
    """Whether ``path`` is an HDF5 file whose root says ``file_kind = "project"``."""
    path = Path(path)
    if path.suffix.lower() not in (".h5", ".hdf5", ".hrt"):
        return False
    try:
        import h5py

        with h5py.File(path, "r") as handle:
            kind = handle.attrs.get("file_kind", "")
    except (OSError, ValueError):
        return path.suffix.lower() == ".hrt"  # let the loader report what is wrong
    if isinstance(kind, bytes):
        kind = kind.decode("utf-8", "replace")
    return str(kind) == "project"
