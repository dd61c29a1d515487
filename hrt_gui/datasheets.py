"""The operator's datasheets of the shipped virtual machines.

Each shipped machine (``hrt simulate --machine NAME``) comes with the description an
operator would write from drawings and catalogues, in the format of
``hrt_gui/data/reference_machine.toml`` (the Table 1 machine's). Like a real datasheet
each is close to, not equal to, its machine's truth (nominal, rounded values, a few to
~20 % off, leakage unknown); they are hand-written files, not derived from the truth, so
identification and learning code may read them freely.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from hrt_gui.errors import InputError
from hrt_gui.model.parameters import MachineParameters, reference_machine_path

#: Machine names whose datasheet is not ``data/datasheets/NAME.toml``.
_SPECIAL = {"table1", "default"}


def datasheet_path(machine: str) -> Path:
    """Path of the operator's datasheet of the shipped machine ``machine``.

    Raises
    ------
    InputError
        If no datasheet of that name ships with hrt_gui.
    """
    if machine in _SPECIAL:
        return reference_machine_path()
    path = Path(str(resources.files("hrt_gui") / "data" / "datasheets" / f"{machine}.toml"))
    if not path.is_file():
        folder = path.parent
        known = sorted({"table1", *(p.stem for p in folder.glob("*.toml"))})
        raise InputError(f"no datasheet for machine {machine!r} (known: {', '.join(known)})")
    return path


def load_datasheet(machine: str) -> MachineParameters:
    """The operator's datasheet of the shipped machine ``machine``."""
    return MachineParameters.from_toml(datasheet_path(machine))
