"""Learning control: iterated drive signals (Sections 4–6 of the paper).

Method families, one subpackage each:

* :mod:`~hrt_gui.learning.paper`: the paper's methods — the linear method (Section 4.2),
  the nonlinear inverse (Section 5.2) and its velocity-perturbed variant, and the first
  run's drive from the calibration table.
* :mod:`~hrt_gui.learning.model_based`: the model-based method (beyond the paper): a
  regularised update through the identified model coupled to the measured specimen, the
  check before the shot and the warm start.
* :mod:`~hrt_gui.learning.alignment`: a record from any source onto the drive's grid, on
  the clock or on the test's events.

Shared by all of them:

* :mod:`~hrt_gui.learning.settings`: :class:`IterationSettings`, the one source of the
  iteration defaults; the default method is "model-based"
  (:data:`~hrt_gui.learning.settings.DEFAULT_METHOD`).
* :mod:`~hrt_gui.learning.methods`: the :class:`~hrt_gui.learning.methods.IterationMethod`
  registry and :func:`iterate` ("model-based", "linear", "nonlinear",
  "nonlinear-velocity", "nonlinear-then-linear").
* :mod:`~hrt_gui.learning.drive_record_check`: that a record was made with the drive it
  is learnt with, checked before every learning step.
* :mod:`~hrt_gui.learning.safety.checks`: the checks every drive passes before it is written.
* :mod:`~hrt_gui.learning.safety.gate`: the writing gate, the one way a drive reaches the disk
  (checks the encoded bytes, then writes them).
* :mod:`~hrt_gui.learning.history`: the folder of iterations (drive, record, settings,
  metrics); :mod:`~hrt_gui.learning.base_run`: which earlier run to learn from.

The paper's Table 1 and the other experiments on the virtual machine are in
:mod:`hrt_gui.experiments`. Sign conventions and how records from other sources are
aligned: ``docs/learning.md``.

The names below are imported on first use (PEP 562): importing one submodule, say
:mod:`~hrt_gui.learning.base_run`, does not import every method with scipy.signal and
python-control behind it, which keeps the start of ``hrt`` and ``hrt-gui`` short.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from hrt_gui._lazy import lazy_exports

if TYPE_CHECKING:
    from hrt_gui.learning.methods import METHODS, iterate
    from hrt_gui.learning.paper.initial import constant_drive, profile_drive
    from hrt_gui.learning.safety.checks import DriveLimits, SafetyReport, check_drive, clip_drive
    from hrt_gui.learning.settings import IterationResult, IterationSettings

#: Public name -> the submodule that defines it.
_HOME = {
    "METHODS": "methods",
    "iterate": "methods",
    "constant_drive": "paper.initial",
    "profile_drive": "paper.initial",
    "DriveLimits": "safety.checks",
    "SafetyReport": "safety.checks",
    "check_drive": "safety.checks",
    "clip_drive": "safety.checks",
    "IterationResult": "settings",
    "IterationSettings": "settings",
}


__getattr__, __dir__ = lazy_exports(__name__, globals(), _HOME)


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
