"""Step 1 of Section 4.3: model parameters estimated from the machine description.

"Valve spool dynamics (4) can be estimated from data sheets, and approximate actuator
model parameters can be calculated with equation (15)." These are the starting values
that the later steps tune against measured records.
"""

from __future__ import annotations

from hrt_gui import __version__
from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.model.linear import (
    actuator_omega2,
    actuator_zeta20,
    actuator_zeta21,
    calibration_gain,
)
from hrt_gui.model.parameters import MachineParameters
from hrt_gui.model.plant_model import PlantModel

#: Starting value of the load influence factor c₁ (eq. 19) before any specimen test:
#: the middle of the range 0–1 the paper explores (Table 1 uses 0, 0.5 and 1).
INITIAL_C1 = 0.5


def physical_estimates(machine: MachineParameters) -> dict[str, float]:
    """Closed-form model parameters from the machine description.

    Returns
    -------
    dict
        ``omega2`` (rad/s) = sqrt(2kA²/M) and ``zeta20``, ``zeta21`` (s/m) by eq. 15;
        ``calibration_gain_m_s_per_V``, the zero-load velocity per drive volt by
        eq. 7/11/13 (``Kv·sqrt((Ps−Pr)/2) / A / drive_full_scale``); the valve's
        ``omega1``, ``zeta1`` and ``delay`` from its data sheet (eq. 4); and the
        starting ``c1``.
    """
    return {
        "omega2": actuator_omega2(machine),  # eq. 15, ω₂² = 2kA²/M
        "zeta20": actuator_zeta20(machine),  # eq. 15, leakage term
        "zeta21": actuator_zeta21(machine),  # eq. 15, velocity term
        "calibration_gain_m_s_per_V": calibration_gain(machine),  # eq. 7, 11, 13
        "omega1": float(machine.omega1),  # eq. 4, data sheet
        "zeta1": float(machine.zeta1),
        "delay": float(machine.delay),
        "c1": INITIAL_C1,
    }


def initial_model(machine: MachineParameters) -> PlantModel:
    """The plant model of Figure 3 built from :func:`physical_estimates` alone.

    Its calibration table is the constant gain of eq. 13 over ±full-scale drive.
    """
    est = physical_estimates(machine)
    table = CalibrationTable.linear(est["calibration_gain_m_s_per_V"], machine.drive_full_scale)
    return PlantModel(
        omega1=est["omega1"],
        zeta1=est["zeta1"],
        delay=est["delay"],
        omega2=est["omega2"],
        zeta20=est["zeta20"],
        zeta21=est["zeta21"],
        c1=est["c1"],
        calibration=table,
        machine=machine,
        fits={"physical": {"parameters": est}},
        provenance={"software": f"hrt_gui {__version__}", "steps": ["physical"]},
    )
