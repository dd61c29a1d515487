"""The compiled overlay kernels give the numbers of the reference implementations.

References: :func:`hrt_gui.model.linear_plant.simulate_linear` (Figure 3),
:func:`hrt_gui.signals.filters.zero_phase_lowpass` / ``velocity_from_position``
(scipy's ``sosfiltfilt``), :func:`hrt_gui.gui.backend.fit_percent` and the NumPy
envelope of :func:`hrt_gui.gui.plots.envelope`. The kernels repeat the references'
arithmetic operation for operation, so the tolerances are a few ulps, far below
anything a plot or a fit figure could show.
"""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.gui import backend, overlay_kernels
from hrt_gui.gui.plots import envelope
from hrt_gui.identification.physical import initial_model
from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.model.linear_plant import simulate_linear
from hrt_gui.model.parameters import load_reference_machine
from hrt_gui.record import Record
from hrt_gui.signals.filters import velocity_from_position, zero_phase_lowpass

pytestmark = pytest.mark.skipif(not overlay_kernels.AVAILABLE, reason="numba not available")

RTOL = 1e-12


def _close(actual, expected) -> None:
    scale = float(np.max(np.abs(expected))) or 1.0
    np.testing.assert_allclose(actual, expected, rtol=RTOL, atol=RTOL * scale)


@pytest.fixture(scope="module")
def base_model():
    return initial_model(load_reference_machine())


def _models(base):
    gain = float(base.calibration.velocity(1.0))
    deadband = CalibrationTable(
        np.array([-10.0, -3.0, -0.2, 0.3, 2.0, 10.0]),
        gain * np.array([-9.0, -2.5, 0.0, 0.0, 1.6, 9.5]),
    )
    return {
        "physical": base,
        "deadband, long delay": base.with_updates(calibration=deadband, delay=3e-3),
        "no delay, high damping": base.with_updates(delay=0.0, zeta20=1.4),
        "c1 by velocity": base.with_updates(c1=0.8, c1_by_velocity={2.0: 0.5, 6.0: 1.2}),
    }


@pytest.mark.parametrize("name", ["physical", "deadband, long delay", "no delay, high damping",
                                  "c1 by velocity"])  # fmt: skip
@pytest.mark.parametrize("with_force", [True, False])
def test_plant_kernel_matches_simulate_linear(base_model, name, with_force) -> None:
    model = _models(base_model)[name]
    rng = np.random.default_rng(3)
    n, ts = 20_000, 1e-4
    # Drive beyond the table's ends (extrapolation) and through the deadband.
    drive = 14.0 * np.sin(2 * np.pi * 7.0 * np.arange(n) * ts) + 0.05 * rng.standard_normal(n)
    force = np.abs(np.cumsum(rng.standard_normal(n))) * 4e3  # reaches stall: r clipped
    for initial in (None, 0.7):
        expected = simulate_linear(
            model,
            drive,
            force if with_force else np.zeros(n),
            ts,
            3.0,
            c1=None if name == "c1 by velocity" else 1.1,
            initial_drive_V=initial,
        )
        actual = overlay_kernels.simulate_linear_fast(
            model,
            drive,
            force if with_force else None,
            ts,
            3.0,
            c1=None if name == "c1 by velocity" else 1.1,
            initial_drive_V=initial,
        )
        _close(actual, expected)


@pytest.mark.parametrize(
    ("rate", "cutoff", "order"),
    [(1e4, 500.0, 4), (1e5, 500.0, 4), (2e3, 450.0, 4), (1e4, 100.0, 2), (1e4, 800.0, 6),
     (1e4, 300.0, 3)],
)  # fmt: skip
def test_in_place_zero_phase_filter_matches_sosfiltfilt(rate, cutoff, order) -> None:
    rng = np.random.default_rng(int(rate + cutoff))
    for n in (241, 5000, 123_457):
        x = np.cumsum(rng.standard_normal(n))
        _close(
            overlay_kernels.zero_phase_lowpass_fast(x, rate, cutoff, order),
            zero_phase_lowpass(x, rate, cutoff, order),
        )


def test_velocity_from_position_matches() -> None:
    rng = np.random.default_rng(5)
    for n, rate in ((300, 1e4), (100_001, 1e5)):
        position = np.cumsum(2.0 + rng.standard_normal(n)) / rate
        _close(
            overlay_kernels.velocity_from_position_fast(position, rate, 500.0),
            velocity_from_position(position, rate, 500.0),
        )
    assert not overlay_kernels.fits_fast_filter(240)  # the reference takes short signals
    assert overlay_kernels.fits_fast_filter(241)


def test_fit_figures_and_lazy_residual() -> None:
    rng = np.random.default_rng(7)
    measured = np.cumsum(rng.standard_normal(300_001))
    model = measured + rng.standard_normal(measured.size)
    expected = backend.fit_percent(measured, model)
    residual, fit = overlay_kernels.residual_and_fit(measured, model)
    assert fit == pytest.approx(expected, rel=1e-12)
    np.testing.assert_array_equal(residual, measured - model)
    assert overlay_kernels.fit_only(measured, model) == pytest.approx(expected, rel=1e-12)
    # As fit_percent: a constant measurement the model misses (hrt_gui.signals.fit).
    assert overlay_kernels.fit_only(np.ones(10), np.zeros(10)) == float("-inf")

    overlay = backend.make_overlay("x", np.arange(measured.size) * 1e-4, measured, model)
    lazy = overlay.residual
    assert isinstance(lazy, overlay_kernels.Difference)
    assert overlay.fit_percent == pytest.approx(expected, rel=1e-12)
    assert lazy.size == len(lazy) == measured.size and lazy.shape == (measured.size,)
    np.testing.assert_array_equal(lazy[1000:1010], (measured - model)[1000:1010])
    np.testing.assert_array_equal(np.asarray(lazy), measured - model)
    np.testing.assert_array_equal(lazy + 1.0, measured - model + 1.0)
    short = backend.make_overlay("y", np.arange(100.0), measured[:100], model[:100])
    assert isinstance(short.residual, np.ndarray)


@pytest.mark.parametrize("n", [1000, 250_001, 1_000_003])
@pytest.mark.parametrize("points", [7, 1000, 250_000])
def test_envelope_matches_numpy(n, points) -> None:
    rng = np.random.default_rng(n + points)
    x = np.arange(n) * 1e-5
    a, b = rng.standard_normal(n), np.cumsum(rng.standard_normal(n))
    for y in (a, overlay_kernels.Difference(a, b)):
        xs, ys = envelope(x, y, points)
        xr, yr = envelope(x, np.asarray(y), points, compiled=False)
        np.testing.assert_array_equal(xs, xr)
        np.testing.assert_array_equal(ys, yr)


def test_mean_speed_matches_numpy() -> None:
    v = np.random.default_rng(9).standard_normal(1_000_003)
    assert backend.mean_speed(v) == pytest.approx(float(np.mean(np.abs(v))), rel=1e-12)


@pytest.mark.parametrize("velocity_channel", [False, True])
@pytest.mark.parametrize("use_force", [False, True])
def test_overlay_path_matches_reference_path(base_model, monkeypatch, velocity_channel, use_force):
    """simulate_model_velocity with kernels equals the NumPy/scipy path it replaces."""
    rng = np.random.default_rng(11)
    n, rate = 30_000, 1e4
    t = np.arange(n) / rate
    drive = 1.3 * (1.0 + 0.2 * np.sign(np.sin(2 * np.pi * 40.0 * t)))
    velocity = 2.5 * (1.0 + 0.2 * np.sign(np.sin(2 * np.pi * 40.0 * (t - 0.004))))
    position = np.cumsum(velocity) / rate + 1e-6 * rng.standard_normal(n)
    force = np.where(t > 1.0, 3e4, 0.0)
    record = Record(t, drive, position, force, velocity_m_s=velocity if velocity_channel else None)
    fast = backend.simulate_model_velocity(base_model, record, use_force=use_force)
    measured_fast = backend.measured_velocity(record).copy()
    reference_record = Record(t, drive, position, force, velocity if velocity_channel else None)
    monkeypatch.setattr(overlay_kernels, "AVAILABLE", False)
    slow = backend.simulate_model_velocity(base_model, reference_record, use_force=use_force)
    _close(fast, slow)
    _close(measured_fast, backend.measured_velocity(reference_record))
