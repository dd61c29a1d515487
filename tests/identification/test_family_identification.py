"""Section 4.3 identification on every machine of the family, from its own datasheet.

For each shipped machine: its simulated Section 4.3 tests
(:func:`hrt_gui.machine.family.identification_set`: calibration, shut valve, square
waves, the machine's four specimen cases) and its operator's datasheet
(:func:`hrt_gui.datasheets.load_datasheet`) go through :func:`identify`. Checked:

* sanity, as the pipeline would be judged on a real machine: every parameter finite,
  every step's fit figure above a floor (calibration 97 %, shut valve 80 %, square
  waves 80 %, specimen 80 %);
* test side only, against the truth file: ω₂ within 3 % of the linearised truth
  sqrt(2 k A² / M), k = B / V at mid stroke (eq. 15); the valve ω₁ within 15 % and the
  delay within 3 samples (0.3 ms) of the truth (the VM's valve has slew limit,
  hysteresis and overlap that eq. 4 lacks); ζ₂₀ (a property of the linearised model with
  no single true value) between 0.005 and 0.2; the spool rate limit read from the
  calibration run-ups within 35 % of the truth's slew rate (measured: −30 % on compact25,
  whose 250 /s valve barely shows its limit, within 16 % on the others).

The floors and tolerances leave a margin over the worst machine measured when they were
set (docs/machine.md, "Identification across the family"). About 1 s per machine.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hrt_gui.datasheets import load_datasheet
from hrt_gui.identification import identify
from hrt_gui.machine import family
from hrt_gui.machine.truth import MachineTruth, shipped_truth_path

NAMES = [m.name for m in family.members()]
FIT_FLOORS_PERCENT = {
    "calibration": 97.0,
    "shut_valve": 80.0,
    "square_wave": 80.0,
    "specimen": 80.0,
}


@pytest.fixture(scope="module", params=NAMES)
def identified(request):
    name = request.param
    records = family.identification_set(name, seed=0)
    result = identify(
        load_datasheet(name),
        records["calibration"],
        records["shut_valve"][0],
        records["square_wave"],
        records["specimen"],
        specimen_velocities_m_s=records["specimen_velocities"],
    )
    return name, result


def test_fitted_parameters_are_sane(identified) -> None:
    name, result = identified
    model = result.model
    for key in ("omega2", "zeta20", "zeta21", "omega1", "zeta1", "delay", "c1"):
        value = getattr(model, key)
        assert np.all(np.isfinite(value)), (name, key, value)
    assert model.omega2 > 0 and model.omega1 > 0 and model.delay >= 0
    for step, floor in FIT_FLOORS_PERCENT.items():
        assert result.fits[step].fit_percent >= floor, (name, step, result.fits[step].fit_percent)


def test_close_to_the_truth(identified) -> None:
    name, result = identified
    truth = MachineTruth.from_toml(shipped_truth_path(name))
    model = result.model
    k = truth.B / (0.5 * (truth.V10 + truth.V20))
    omega2_true = math.sqrt(2.0 * k * truth.area**2 / truth.M)  # eq. 15
    assert model.omega2 == pytest.approx(omega2_true, rel=0.03), name
    assert model.omega1 == pytest.approx(truth.omega1, rel=0.15), name
    assert abs(model.delay - truth.delay) <= 3.0e-4 + 1e-12, (name, model.delay)
    assert 0.005 <= model.zeta20 <= 0.2, (name, model.zeta20)
    assert model.spool_rate_per_s == pytest.approx(truth.slew_rate, rel=0.35), name
    # The shut-valve test improves on the datasheet's ω₂ wherever that was off by > 3 %.
    initial = result.initial.omega2
    if abs(initial / omega2_true - 1.0) > 0.03:
        assert abs(model.omega2 - omega2_true) < abs(initial - omega2_true), name
