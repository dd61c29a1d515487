"""Benchmarks of the python-control linear model against the hand-written fast path it kept.

Each figure is printed beside a baseline measured in the same run:

* one pole-mapped second-order block (eq. 22/23): the closed-form coefficients of
  :func:`hrt_gui.model.discrete.pole_mapped` against python-control's
  ``sample_system(method="matched")`` as adapted by :func:`hrt_gui.model.lti.pole_mapped_tf`;
* the same against a whole linear simulation of a typical record (70 ms at 10 kHz,
  :func:`hrt_gui.model.linear_plant.simulate_linear`, two blocks per call): the share a
  python-control discretisation would add to every model evaluation of a fit;
* the frequency response of the plant ``D·V·slope·r·A`` (400 frequencies) and the whole
  convergence check (nominal plant and 16 uncertainty corners), python-control against the
  closed-form evaluation of the same eq. 22–25 on the unit circle.
"""

from __future__ import annotations

import numpy as np

from benchmarks.bench_model import _plant_model  # the same plausible identified model
from benchmarks.common import Result, best_time, ms_result
from hrt_gui.learning.model_based.forecast import convergence_curves, parameter_corners
from hrt_gui.model.discrete import delay_samples, pole_mapped
from hrt_gui.model.linear import (
    force_factor,
)
from hrt_gui.model.linear_plant import simulate_linear
from hrt_gui.model.lti import drive_to_velocity_tf, frequency_response_Hz, pole_mapped_tf
from hrt_gui.model.plant_model import PlantModel

TS = 1e-4
VELOCITY = 5.0  # m/s, the faster Table 1 case


def _us_result(
    name: str, seconds: float, baseline_name: str, baseline_s: float, note: str = ""
) -> Result:
    return Result(
        name=name,
        value=seconds * 1e6,
        unit="us",
        baseline_name=baseline_name,
        baseline_value=baseline_s * 1e6,
        note=note,
    )


def _closed_form_response(model: PlantModel, f: np.ndarray, **overrides: float) -> np.ndarray:
    values = {**model.parameters(), **overrides}
    z = np.exp(2j * np.pi * f * TS)
    slope = float(model.calibration.slope(model.calibration.drive(VELOCITY)))
    r = float(force_factor(0.0, model.c1, model.machine.area, model.machine.pressure_drop))
    v = pole_mapped(values["omega1"], values["zeta1"], TS)
    a = pole_mapped(values["omega2"], values["zeta21"] * VELOCITY + values["zeta20"], TS)
    valve = v.b / (1.0 + v.a1 / z + v.a2 / z**2)
    actuator = a.b / (1.0 + a.a1 / z + a.a2 / z**2)
    return z ** (-delay_samples(values["delay"], TS)) * valve * slope * r * actuator


def bench_discretisation() -> list[Result]:
    """Closed-form pole mapping vs python-control's matched discretisation, one block."""
    model = _plant_model()
    w, z = model.omega2, model.zeta2(VELOCITY)
    fast = best_time(lambda: pole_mapped(w, z, TS), repeat=7, number=2000)
    library = best_time(lambda: pole_mapped_tf(w, z, TS), repeat=7, number=200)
    n = 701
    drive = np.where(np.arange(n) * TS > 2e-3, 2.5, 0.0)
    force = np.where((np.arange(n) > 440) & (np.arange(n) < 466), 50e3, 0.0)
    simulation = best_time(
        lambda: simulate_linear(model, drive, force, TS, VELOCITY), repeat=7, number=50
    )
    return [
        _us_result(
            "pole-mapped 2nd-order block, fast path (eq. 22)",
            fast,
            "python-control matched",
            library,
        ),
        _us_result(
            "linear simulation 70 ms @10 kHz (2 fast-path blocks)",
            simulation,
            "same + 2 python-control matched",
            simulation - 2.0 * fast + 2.0 * library,
            note="one model evaluation of an identification fit",
        ),
    ]


def bench_frequency_response() -> list[Result]:
    """Plant frequency response and the convergence check, python-control vs closed form."""
    model = _plant_model()
    f = np.linspace(0.5 / TS / 400, 0.5 / TS * (1 - 1e-6), 400)

    def library_response() -> np.ndarray:
        return frequency_response_Hz(drive_to_velocity_tf(model, TS, VELOCITY, c1=model.c1), f)

    closed = best_time(lambda: _closed_form_response(model, f), repeat=7, number=50)
    library = best_time(library_response, repeat=7, number=20)
    corners = parameter_corners(model)

    def closed_check() -> None:
        g = _closed_form_response(model, f)
        update = 1.0 / g
        worst = np.abs(1.0 - update * g)
        for corner in corners:
            worst = np.maximum(
                worst, np.abs(1.0 - update * _closed_form_response(model, f, **corner))
            )

    closed_all = best_time(closed_check, repeat=5, number=5)
    library_all = best_time(
        lambda: convergence_curves(model, TS, VELOCITY, method="linear", c1=model.c1),
        repeat=5,
        number=2,
    )
    return [
        _us_result(
            "plant response, 400 frequencies (python-control)",
            library,
            "closed form",
            closed,
            note=f"python-control takes {library / closed:.0f}x as long",
        ),
        ms_result(
            "convergence check |1 - L G|, 17 plants (python-control)",
            library_all,
            baseline_name="closed form",
            baseline_s=closed_all,
            note=f"python-control takes {library_all / closed_all:.0f}x as long",
        ),
    ]


BENCHMARKS = [bench_discretisation, bench_frequency_response]
