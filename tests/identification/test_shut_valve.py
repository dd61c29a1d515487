"""Step 3: ω₂ and ζ₂₀ from the free oscillation after the valve shuts (closed-form data)."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.errors import RecordContentError
from hrt_gui.identification import fit_shut_valve, initial_model
from hrt_gui.identification.shut_valve import find_shut_instant
from hrt_gui.model.parameters import load_reference_machine

from .synthetic import FS_HZ, record

OMEGA2, ZETA20 = 1250.0, 0.04


def shut_record(seed: int = 0, shut_s: float = 0.03, n: int = 900, source: str = "shut.csv"):
    """1.2 m/s, drive to 0 V at ``shut_s``; from 5 ms later a damped cosine of ω₂, ζ₂₀.

    (The 5 ms stand for the valve closing; the fit starts only once the modelled spool
    is closed.)
    """
    t = np.arange(n) / FS_HZ
    drive = np.where((t > 1e-3) & (t < shut_s), 0.6, 0.0)
    tau = t - (shut_s + 5e-3)
    wd = OMEGA2 * np.sqrt(1 - ZETA20**2)
    free = 0.8 * np.exp(-ZETA20 * OMEGA2 * tau) * np.cos(wd * tau + 0.3)
    velocity = np.where(tau < 0, 1.2 * (t > 1e-3), free)
    return record(drive, velocity, seed=seed, source=source)


@pytest.fixture(scope="module")
def model():
    return initial_model(load_reference_machine())


@pytest.mark.parametrize("which", ["velocity", "position"])
def test_recovers_omega2_and_zeta20(model, which) -> None:
    fit = fit_shut_valve(shut_record(), model, signal=which)
    assert fit.omega2 == pytest.approx(OMEGA2, rel=2e-3)
    assert fit.zeta20 == pytest.approx(ZETA20, abs=2e-3)
    assert fit.shut_time_s == pytest.approx(0.03, abs=1.5 / FS_HZ)
    assert fit.shut_detected_from == "drive"
    assert fit.fit_window_s[0] > fit.shut_time_s + 5e-3
    assert fit.fit_percent > 90.0
    assert fit.model_response.shape == fit.measured.shape == fit.time_s.shape


def test_uncertainties_are_of_the_right_size(model) -> None:
    # Over 12 noise realisations the scatter must be comparable with the quoted σ: not
    # hidden by the correlation of filtered-LVDT residuals, nor much inflated (the
    # correlation correction is conservative: measured here ≈ 2.6x for ω₂, 1x for ζ₂₀).
    fits = [fit_shut_valve(shut_record(seed=s), model) for s in range(12)]
    for key in ("omega2", "zeta20"):
        scatter = np.std([f.parameters[key] for f in fits], ddof=1)
        quoted = np.median([f.uncertainties[key] for f in fits])
        assert quoted / 4 < scatter < 2 * quoted


def test_shut_instant_from_motion_when_the_drive_does_not_show_it(model) -> None:
    rec = shut_record()
    rec.drive_V = np.full(rec.n_samples, 0.6)  # a drive channel that never returns to 0
    index, how = find_shut_instant(rec, "x")
    assert how == "motion"
    assert 0.03 < rec.time_s[index] < 0.04
    fit = fit_shut_valve(rec, model, fit_start_s=0.04)
    assert fit.omega2 == pytest.approx(OMEGA2, rel=5e-3)


def test_record_without_shut_instant_is_named(model) -> None:
    t = np.arange(900) / FS_HZ
    rec = record(np.full(t.size, 0.6), np.full(t.size, 1.2), source="still_moving.csv")
    with pytest.raises(RecordContentError, match=r"still_moving\.csv.*no shut instant"):
        fit_shut_valve(rec, model)
    late = shut_record(shut_s=0.088, source="late.csv")
    with pytest.raises(RecordContentError, match=r"late\.csv.*record ends"):
        fit_shut_valve(late, model)
