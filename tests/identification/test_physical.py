"""Step 1: physical estimates (eq. 4, 7, 13, 15) from the operator's datasheet."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from hrt_gui.identification import initial_model, physical_estimates
from hrt_gui.model.parameters import load_reference_machine, reference_machine_path


def test_estimates_follow_eq_15_and_eq_13() -> None:
    m = load_reference_machine()
    est = physical_estimates(m)
    # Closed forms typed out independently, from the datasheet file read as plain TOML.
    d = tomllib.loads(reference_machine_path().read_text(encoding="utf-8"))
    k = d["B"] / (0.5 * (d["V10"] + d["V20"]))
    area, drop = 0.5 * (d["A1"] + d["A2"]), d["Ps0"] - d["Pr"]
    assert est["omega2"] == pytest.approx(math.sqrt(2 * k * area**2 / d["M"]), rel=1e-12)
    assert est["zeta21"] == pytest.approx(math.sqrt(k * d["M"] / 8.0) / drop, rel=1e-12)
    zeta20 = math.sqrt(k * d["M"] * d["cl"] ** 2 / (2 * area**2))
    assert est["zeta20"] == pytest.approx(zeta20, abs=1e-15)
    gain = d["Kv"] * math.sqrt(drop / 2.0) / area / d["drive_full_scale"]
    assert est["calibration_gain_m_s_per_V"] == pytest.approx(gain, rel=1e-12)
    assert (est["omega1"], est["zeta1"], est["delay"]) == (d["omega1"], d["zeta1"], d["delay"])


def test_initial_model_uses_the_linear_table() -> None:
    m = load_reference_machine()
    model = initial_model(m)
    gain = physical_estimates(m)["calibration_gain_m_s_per_V"]
    assert np.allclose(
        model.calibration.velocity([-10.0, 2.0, 10.0]), gain * np.array([-10, 2, 10])
    )
    assert model.machine == m
    assert model.omega2 == pytest.approx(physical_estimates(m)["omega2"])
