"""How far the model-based update trusts its model: the ratio test of a trust region.

After each shot the forecast made for it can be compared with what was measured. With
``before`` the e_max over the test (hit → break) of the run the drive was learnt from,
``forecast`` the e_max over the test the forecast gave for the new drive, and
``measured`` the e_max over the test of the shot, the agreement ratio

``ρ = (before − measured) / (before − forecast)``

is the share of the forecast improvement the machine delivered (the ratio test of a
trust-region method, e.g. Nocedal & Wright, *Numerical Optimization*, 2nd ed., 2006,
Algorithm 4.1). Here it sets the weight of the robustness filter's penalty ``λ_Q``
(:attr:`~.options.ModelBasedOptions.q_penalty`: the drive change above ``κ·ω₁``, where the
identified model is least sure): ``ρ < 1/4`` multiplies it by 4 for the next update (the
model promised more than the machine did), ``ρ > 3/4`` divides it by 4 (the model was
right: a sharper update is allowed), in between it stays. The factors multiply over the
history and are held between 1/64 and 64.

Measured on the development machines only (table1, figure2, compact25, heavy45, longhose;
four cases each, nominal, iterating from the latest run, e_max hit → break in % of the
initial run after iterations 1/2/3, mean / median / worst over the 20 cases), fixed λ_Q
→ ratio-tested λ_Q: sensor-noise seed 0 38.3/27.7/25.3 → 38.3/28.0/23.7,
26.7/21.0/17.3 → 26.7/19.4/19.5, 99/77/76 → 99/77/76; seed 1 43.5/36.9/29.2 →
43.5/31.1/24.4, 28.6/24.5/19.9 → 28.6/24.3/18.4, 100/100/100 → 100/101/100. Dividing
by 10 instead of 4 on agreement gave 38.3/28.3/23.5, 26.7/20.9/19.4, 99/78/76 and
43.5/31.2/23.2, 28.6/23.9/15.8, 100/101/100 (docs/beyond-the-paper.md §6).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

#: Below this agreement ratio the penalty grows, above :data:`RATIO_GOOD` it shrinks.
RATIO_POOR = 0.25
RATIO_GOOD = 0.75
#: Factor on the penalty after a poor forecast (its inverse after a good one).
PENALTY_STEP = 4.0
#: The scale stays within ``[1/SCALE_LIMIT, SCALE_LIMIT]``.
SCALE_LIMIT = 64.0
#: Forecast improvements smaller than this share of ``before`` count as none.
_RELATIVE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class ForecastOutcome:
    """One shot of a model-based drive: what it was learnt from, promised and gave (m/s).

    Attributes
    ----------
    before_m_s
        e_max over the test of the run the drive was learnt from.
    forecast_m_s
        e_max over the test the forecast gave for the drive
        (``result.details["forecast_e_max_test_m_s"]``).
    measured_m_s
        e_max over the test measured in the shot.
    """

    before_m_s: float
    forecast_m_s: float
    measured_m_s: float

    def ratio(self) -> float | None:
        """The agreement ratio ρ (module docstring); ``None`` if a figure is missing.

        When the forecast promised no improvement, ρ is 1 if the shot was no worse than
        the run it was learnt from and −1 if it was worse.
        """
        values = (self.before_m_s, self.forecast_m_s, self.measured_m_s)
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in values):
            return None
        promised = self.before_m_s - self.forecast_m_s
        delivered = self.before_m_s - self.measured_m_s
        if promised <= _RELATIVE_TOLERANCE * abs(self.before_m_s):
            return 1.0 if delivered >= 0.0 else -1.0
        return delivered / promised


def penalty_scale(outcomes: Sequence[ForecastOutcome]) -> float:
    """Factor on ``λ_Q`` for the next model-based update, from the shots so far, in order.

    Parameters
    ----------
    outcomes
        Every model-based shot of the history that has all three figures, oldest first.

    Returns
    -------
    float
        1 for an empty history (the first update uses the options as they are).
    """
    scale = 1.0
    for outcome in outcomes:
        rho = outcome.ratio()
        if rho is None:
            continue
        if rho < RATIO_POOR:
            scale *= PENALTY_STEP
        elif rho > RATIO_GOOD:
            scale /= PENALTY_STEP
        scale = min(max(scale, 1.0 / SCALE_LIMIT), SCALE_LIMIT)
    return scale
