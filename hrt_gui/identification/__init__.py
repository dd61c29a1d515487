"""Model identification: the five steps of Section 4.3 as fitters with fit quality.

=====================  ==========================================================
step                   function (module)
=====================  ==========================================================
1 physical estimates   :func:`physical_estimates`, :func:`initial_model` (physical)
2 velocity calibration :func:`fit_calibration` (calibration)
3 shut-valve test      :func:`fit_shut_valve` (shut_valve)
4 square-wave tests    :func:`fit_square_wave` (square_wave)
5 specimen tests       :func:`fit_c1` (specimen)
all, in order          :func:`identify` (pipeline)
check on other records :func:`compare_square_wave`, :func:`compare_specimen`
=====================  ==========================================================

Every fitter returns a :class:`~hrt_gui.identification.results.FitResult` subclass with
parameters, uncertainties, the NRMSE fit figure and measured/model signals for overlays.
Nothing here reads the virtual machine's truth: only records and the operator's machine
description.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from hrt_gui._lazy import lazy_exports

if TYPE_CHECKING:
    from hrt_gui.identification.calibration import CalibrationFit, CalibrationPoint, fit_calibration
    from hrt_gui.identification.compare import compare_specimen, compare_square_wave
    from hrt_gui.identification.physical import initial_model, physical_estimates
    from hrt_gui.identification.pipeline import Identification, identify
    from hrt_gui.identification.results import FitResult, RecordFit, combined_fit, nrmse_fit
    from hrt_gui.identification.shut_valve import ShutValveFit, fit_shut_valve
    from hrt_gui.identification.specimen import C1Fit, fit_c1
    from hrt_gui.identification.square_wave import SquareWaveFit, fit_square_wave

#: Public name -> the submodule that defines it (imported on first use, PEP 562: the
#: GUI's start needs :mod:`~hrt_gui.identification.physical` without every fitter's scipy).
_HOME = {
    "CalibrationFit": "calibration",
    "CalibrationPoint": "calibration",
    "fit_calibration": "calibration",
    "compare_specimen": "compare",
    "compare_square_wave": "compare",
    "initial_model": "physical",
    "physical_estimates": "physical",
    "Identification": "pipeline",
    "identify": "pipeline",
    "FitResult": "results",
    "RecordFit": "results",
    "combined_fit": "results",
    "nrmse_fit": "results",
    "ShutValveFit": "shut_valve",
    "fit_shut_valve": "shut_valve",
    "C1Fit": "specimen",
    "fit_c1": "specimen",
    "SquareWaveFit": "square_wave",
    "fit_square_wave": "square_wave",
}


__getattr__, __dir__ = lazy_exports(__name__, globals(), _HOME)


__all__ = [
    "C1Fit",
    "CalibrationFit",
    "CalibrationPoint",
    "FitResult",
    "Identification",
    "RecordFit",
    "ShutValveFit",
    "SquareWaveFit",
    "combined_fit",
    "compare_specimen",
    "compare_square_wave",
    "fit_c1",
    "fit_calibration",
    "fit_shut_valve",
    "fit_square_wave",
    "identify",
    "initial_model",
    "nrmse_fit",
    "physical_estimates",
]
