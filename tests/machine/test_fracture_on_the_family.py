"""The fracture detector against the simulator's true hit and break, on every machine.

Truth: :meth:`VirtualMachine.run_with_truth`, from the specimen state (the break is
where the fracture damage passes one half, the hit where the specimen first carries
force). Records are logged at 50 kHz with the machine's sensor noise, then resampled to
10 and 2 kHz by keeping every 5th / 25th sample (a logger without an anti-alias filter,
the worst case for the ringing), at several sample phases. All four specimen cases of
each machine (45 % and 90 % of the stall force, short and long elongation).

Tolerances: 0.2 ms for break and hit at 50 and 10 kHz. At 2 kHz (0.5 ms between
samples) the instant between two samples cannot be known better than half an interval:
0.25 ms plus 0.1 ms of load-cell lag for the long specimens; a short specimen's loading
spans one or two samples, and the free ringing after the break aliases at this rate,
so one interval plus 0.1 ms, and 2.5 intervals on the seal80 machine, whose grip rings
at 3.5 kHz with 2 % of critical damping (its post-break swings read as load).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hrt_gui.machine import family
from hrt_gui.signals.fracture import detect_fracture

RATES_HZ = (50_000.0, 10_000.0, 2_000.0)
NAMES = [m.name for m in family.members()]
#: Machines whose grip is so lightly damped that at 2 kHz the post-break ringing of a
#: short specimen aliases into apparent load (see the module docstring).
LIGHTLY_DAMPED = {"seal80"}


@pytest.fixture(scope="module")
def runs() -> dict[tuple[str, str], tuple]:
    out = {}
    for i, m in enumerate(family.members()):
        vm = m.machine()
        for j, case in enumerate(m.cases):
            drive, specimen = family.case_drive_and_specimen(vm, case)
            record, truth = vm.run_with_truth(
                drive, specimen, seed=40 + 4 * i + j, log_rate_Hz=50_000.0
            )
            out[(m.name, case.name)] = (record, truth, case)
    return out


def tolerance_s(name: str, case: str, rate_Hz: float) -> float:
    if rate_Hz >= 10_000.0:
        return 0.2e-3
    dt = 1.0 / rate_Hz
    if case.endswith("long"):
        return 0.5 * dt + 0.1e-3
    return (2.5 if name in LIGHTLY_DAMPED else 1.0) * dt + 0.1e-3


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("rate_Hz", RATES_HZ)
def test_break_and_hit_found_within_tolerance(runs, name: str, rate_Hz: float) -> None:
    step = round(50_000.0 / rate_Hz)
    worst = {}
    for case in family.member(name).cases:
        record, truth, _ = runs[(name, case.name)]
        assert math.isfinite(truth.break_s) and truth.break_s > truth.hit_s  # it broke
        for phase in range(0, step, max(1, step // 5)):
            t, f = record.time_s[phase::step], record.force_N[phase::step]
            events = detect_fracture(t, f)
            err_break = abs(events.break_s - truth.break_s)
            err_hit = abs(events.hit_s - truth.hit_s)
            worst[case.name] = max(worst.get(case.name, 0.0), err_break)
            assert err_break <= tolerance_s(name, case.name, rate_Hz), (case.name, phase, err_break)
            assert err_hit <= max(0.2e-3, 0.6 / rate_Hz), (case.name, phase, err_hit)
            assert events.confidence > 0.4, (case.name, phase, events.confidence)
    assert worst  # every case ran


@pytest.mark.parametrize("name", NAMES)
def test_peak_is_the_specimen_not_the_ringing(runs, name: str) -> None:
    """At 50 kHz the median peak of a long (ductile) specimen is its breaking force."""
    for case in family.member(name).cases:
        if not case.name.endswith("long"):
            continue
        record, _, _ = runs[(name, case.name)]
        events = detect_fracture(record.time_s, record.force_N)
        assert events.peak_N == pytest.approx(case.breaking_force_N, rel=0.05)
        assert np.max(record.force_N) >= events.peak_N
