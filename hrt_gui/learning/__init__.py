"""Learning control: iterated drive signals (Sections 4–6 of the paper).

* :mod:`~hrt_gui.learning.initial`: the first run's drive from the calibration table.
* :mod:`~hrt_gui.learning.methods`: :func:`iterate` with the linear method (Section 4.2),
  the nonlinear inverse (Section 5.2), its velocity-perturbed variant, and the
  nonlinear-then-linear combination.
* :mod:`~hrt_gui.learning.drive_record_check`: that a record was made with the drive it
  is learnt with, checked before every learning step.
* :mod:`~hrt_gui.learning.safety`: the checks every drive passes before it is written.
* :mod:`~hrt_gui.learning.output`: the writing gate, the one way a drive reaches the disk
  (checks the encoded bytes, then writes them).
* :mod:`~hrt_gui.learning.history`: the folder of iterations (drive, record, settings,
  metrics).
* :mod:`~hrt_gui.learning.table1`: the paper's Table 1 on the virtual machine.

Sign conventions and how records from other sources are aligned: ``docs/learning.md``.
"""

from hrt_gui.learning.initial import constant_drive, profile_drive
from hrt_gui.learning.methods import METHODS, iterate
from hrt_gui.learning.safety import DriveLimits, SafetyReport, check_drive, clip_drive
from hrt_gui.learning.settings import IterationResult, IterationSettings

__all__ = [
    "METHODS",
    "DriveLimits",
    "IterationResult",
    "IterationSettings",
    "SafetyReport",
    "check_drive",
    "clip_drive",
    "constant_drive",
    "iterate",
    "profile_drive",
]
