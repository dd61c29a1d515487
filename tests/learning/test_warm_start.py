"""Warm start of a new specimen from the last converged drive."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.learning import IterationSettings, constant_drive
from hrt_gui.learning.model_based.iteration import model_based_iteration
from hrt_gui.learning.model_based.warm_start import reference_force, warm_start
from hrt_gui.learning.safety.checks import window_mask
from tests.learning.helpers import e_max_test, rig_record

TARGET = 3.0
RATE = 10_000.0


def _run(drive, model, force_N):
    return rig_record(drive, model, rate_Hz=RATE, pretrigger_s=0.0, breaking_force_N=force_N)


@pytest.fixture(scope="module")
def converged(model):
    """Two model-based iterations on a 60 kN specimen of the independent rig."""
    drive = constant_drive(model, TARGET, 0.08, RATE)
    initial = drive
    record = _run(drive, model, 60e3)
    for _ in range(2):
        drive = model_based_iteration(model, drive, record, TARGET, IterationSettings()).drive
        record = _run(drive, model, 60e3)
    return initial, drive, record


@pytest.mark.parametrize("mode", ["model", "scale"])
def test_warm_start_beats_the_constant_drive_for_a_stronger_specimen(
    model, converged, mode
) -> None:
    initial, drive, record = converged
    result = warm_start(model, drive, record, TARGET, 75e3, mode=mode)
    assert result.safety.ok, result.safety.summary()
    assert result.method == "warm-start"
    assert result.details["force_ratio"] == pytest.approx(75e3 / reference_force(record))
    outside = ~window_mask(drive.time_s, result.window)
    assert np.array_equal(result.drive.drive_V[outside], drive.drive_V[outside])
    # Judged over the test itself (hit → break), the figure the update minimises.
    cold = e_max_test(TARGET, _run(initial, model, 75e3))
    warm = e_max_test(TARGET, _run(result.drive, model, 75e3))
    reused = e_max_test(TARGET, _run(drive, model, 75e3))
    assert warm < 0.5 * cold, (warm, cold)
    if mode == "model":
        # Scaling by the expected force must do better than replaying the old drive.
        assert warm < reused, (warm, reused)


def test_warm_start_for_the_same_force_keeps_the_drive(model, converged) -> None:
    _, drive, record = converged
    result = warm_start(model, drive, record, TARGET, 1.0, reference_force_N=1.0, mode="scale")
    assert np.array_equal(result.drive.drive_V, drive.drive_V)


def test_warm_start_refuses_bad_input(model, converged) -> None:
    _, drive, record = converged
    with pytest.raises(InputError):
        warm_start(model, drive, record, TARGET, -5.0)
    with pytest.raises(InputError):
        warm_start(model, drive, record, TARGET, 50e3, mode="guess")


def test_reference_force_ignores_the_impact_ringing() -> None:
    # Closed form: a 50 kN plateau for 4 ms with a decaying 2.6 kHz ring of +25 kN
    # amplitude at the impact, then a fracture. The raw peak is ~75 kN; the specimen's
    # strength is 50 kN.
    from hrt_gui.record import Record

    fs = 10_000.0
    t = np.arange(700) / fs
    loaded = (t >= 0.040) & (t < 0.044)
    ring = 25e3 * np.exp(-(t - 0.040) / 3e-4) * np.cos(2 * np.pi * 2600 * (t - 0.040))
    force = np.where(loaded, 50e3 + np.where(t >= 0.040, ring, 0.0), 0.0)
    record = Record(t, np.zeros_like(t), np.zeros_like(t), force)
    assert force.max() > 70e3
    assert reference_force(record) == pytest.approx(50e3, rel=0.03)


@pytest.mark.parametrize("rate_Hz", [10_000.0, 50_000.0])
def test_reference_force_of_a_specimen_loaded_until_it_breaks(rate_Hz) -> None:
    # Closed form: the force rises linearly to 60 kN in 2.6 ms and the specimen breaks
    # (a brittle specimen); the load cell then rings about zero at 3 kHz. The strength is
    # the force at the break: the ringing median must not reach past the break into the
    # unloaded samples (it read 44 kN at 10 kHz before it stopped at the fracture).
    from hrt_gui.record import Record

    t = np.arange(round(0.07 * rate_Hz)) / rate_Hz
    hit, test_s = 0.040, 2.6e-3
    ramp = (t >= hit) & (t <= hit + test_s)
    force = np.where(ramp, 60e3 * (t - hit) / test_s, 0.0)
    after = t > hit + test_s
    force[after] = (
        30e3
        * np.exp(-(t[after] - hit - test_s) / 6e-4)
        * np.sin(2 * np.pi * 3000 * (t[after] - hit - test_s))
    )
    record = Record(t, np.zeros_like(t), np.zeros_like(t), force)
    assert reference_force(record) == pytest.approx(60e3, rel=0.03)
