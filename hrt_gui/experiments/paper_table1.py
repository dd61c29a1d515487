"""The paper's Table 1, packaged with the code that reproduces it.

Source: "Learning Control Strategies for High-Rate Materials Testing Machines", Section 6,
Table 1 ("Absolute velocity errors in (m/s) and relative errors compared to test with
constant drive signal"): simulated tests on a 100 kN / 20 m/s machine, velocity-independent
specimens, force threshold 1 kN (eq. 35). The same numbers are in
``shared/reference/table1.json`` of the workplace; a test checks that the two agree.

Rows are keyed ``(method, iteration)`` with iteration 0 for the initial run; columns are
the four cases of :data:`CASES`. The paper gives no third-iteration row for the plain
nonlinear method (it tried the two variants instead) and no rows for the variants before
the third iteration (they share the first two nonlinear iterations).
"""

from __future__ import annotations

#: (target velocity m/s, breaking force N) of the four columns.
CASES: tuple[tuple[float, float], ...] = ((2.5, 50e3), (2.5, 100e3), (5.0, 50e3), (5.0, 100e3))
CASE_LABELS = ("2.5 m/s, 50 kN", "2.5 m/s, 100 kN", "5 m/s, 50 kN", "5 m/s, 100 kN")

#: Method keys used here, in ``hrt bench table1 --json`` and in the GUI.
METHOD_KEYS = (
    "linear_c1_0",
    "linear_c1_0.5",
    "linear_c1_1",
    "nonlinear",
    "nonlinear_with_velocity",
    "nonlinear_then_linear",
)

_INITIAL_MAX = (1.45, 2.73, 1.63, 3.28)
_INITIAL_MEAN = (0.53, 1.10, 0.98, 2.10)

#: Table 1(a), maximum errors e_max (m/s).
E_MAX: dict[tuple[str, int], tuple[float, ...]] = {
    ("linear_c1_0", 1): (0.70, 1.60, 0.68, 1.60),
    ("linear_c1_0.5", 1): (0.67, 1.46, 0.64, 1.39),
    ("linear_c1_1", 1): (0.63, 1.28, 0.58, 1.05),
    ("nonlinear", 1): (0.70, 0.94, 0.59, 1.10),
    ("linear_c1_0", 2): (0.43, 1.02, 0.39, 0.97),
    ("linear_c1_0.5", 2): (0.40, 0.91, 0.36, 0.82),
    ("linear_c1_1", 2): (0.37, 0.75, 0.33, 0.61),
    ("nonlinear", 2): (0.87, 0.98, 0.59, 1.01),
    ("linear_c1_0", 3): (0.30, 0.70, 0.27, 0.67),
    ("linear_c1_0.5", 3): (0.29, 0.62, 0.27, 0.57),
    ("linear_c1_1", 3): (0.29, 0.53, 0.27, 0.45),
    ("nonlinear_with_velocity", 3): (0.82, 0.96, 0.65, 1.05),
    ("nonlinear_then_linear", 3): (0.84, 0.62, 0.46, 0.72),
}

#: Table 1(b), arithmetic mean errors e_mean (m/s).
E_MEAN: dict[tuple[str, int], tuple[float, ...]] = {
    ("linear_c1_0", 1): (0.24, 0.49, 0.27, 0.89),
    ("linear_c1_0.5", 1): (0.23, 0.42, 0.26, 0.71),
    ("linear_c1_1", 1): (0.23, 0.36, 0.26, 0.44),
    ("nonlinear", 1): (0.37, 0.45, 0.29, 0.49),
    ("linear_c1_0", 2): (0.17, 0.31, 0.19, 0.44),
    ("linear_c1_0.5", 2): (0.17, 0.30, 0.19, 0.32),
    ("linear_c1_1", 2): (0.17, 0.32, 0.20, 0.32),
    ("nonlinear", 2): (0.29, 0.38, 0.22, 0.34),
    ("linear_c1_0", 3): (0.13, 0.25, 0.16, 0.25),
    ("linear_c1_0.5", 3): (0.13, 0.25, 0.16, 0.24),
    ("linear_c1_1", 3): (0.13, 0.26, 0.16, 0.25),
    ("nonlinear_with_velocity", 3): (0.26, 0.34, 0.26, 0.46),
    ("nonlinear_then_linear", 3): (0.22, 0.29, 0.19, 0.31),
}


def paper_value(metric: str, method: str, iteration: int) -> tuple[float, ...] | None:
    """The paper's four values for a metric ("e_max"/"e_mean"), method and iteration.

    Iteration 0 is the initial run (the same for every method). The variants share the
    plain nonlinear method's first two iterations. ``None`` where the paper has no row.
    """
    if iteration == 0:
        return _INITIAL_MAX if metric == "e_max" else _INITIAL_MEAN
    table = E_MAX if metric == "e_max" else E_MEAN
    if method in ("nonlinear_with_velocity", "nonlinear_then_linear") and iteration < 3:
        method = "nonlinear"
    return table.get((method, iteration))
