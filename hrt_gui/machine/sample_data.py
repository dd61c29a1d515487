"""Regenerate the ``sample_data/`` folder: a complete identification set and the Table 1 runs.

``hrt simulate sample-data -o sample_data`` calls :func:`write_sample_data`. The output is
deterministic for a given seed and machine (same numbers, same bytes), so the shipped
folder can be checked against a fresh run.
"""

from __future__ import annotations

from pathlib import Path

from hrt_gui.io.atomic import atomic_write_text
from hrt_gui.io.csv_records import write_record_csv
from hrt_gui.machine.procedures import (
    FIGURE2_SPECIMEN,
    TABLE1_CASES,
    calibration_runs,
    figure2_test,
    initial_specimen_test,
    shut_valve_test,
    square_wave_tests,
)
from hrt_gui.machine.virtual_machine import VirtualMachine
from hrt_gui.tasks import CancelToken, ProgressCallback, check, report

#: The steel strip ``figure2_steel_4m_s.csv`` was made with on the default machine (8 mm
#: elongation at break, from before the Figure 2 machine existed). Kept so the shipped file
#: stays reproducible byte for byte; :func:`figure2_test` itself now defaults to the
#: Figure 2 machine and the 11 mm strip of :data:`FIGURE2_SPECIMEN`.
SAMPLE_FIGURE2_SPECIMEN = FIGURE2_SPECIMEN.with_changes(elongation_at_break_m=0.008)

README = """\
# Sample data (virtual machine)

Records simulated on hrt_gui's virtual 100 kN / 20 m/s high-rate machine, as its
controller would log them: `time_s` from 0, the commanded `drive_V`, LVDT `position_m`
(noise and 16-bit quantisation) and load-cell `force_N` (noise, quantisation, ringing).
There is no velocity channel: velocity is derived from the LVDT like on a real machine
(`hrt_gui.signals.filters.velocity_from_position`, 500 Hz zero-phase Butterworth).
Sample rate 10 kHz. Each file's `# key: value` header says which procedure made it,
the seed and the specimen.

Regenerate (deterministic, seed {seed}):

    hrt simulate sample-data -o sample_data

## Identification set (Section 4.3 of the paper)

- `identification/calibration/calibration_NN_±D.DDDV.csv` — step 2: constant drive of
  D volts without specimen, both directions (negative drives start at the other end of
  the stroke); each run ends before the far bump stop.
- `identification/shut_valve.csv` — step 3: accelerate to about 1 m/s; the drive is set
  to 0 V when the LVDT passes mid stroke (`shut_time_s` in the header) and the piston
  rings on the oil columns.
- `identification/square_wave/square_wave_NN_±U.UUm_s.csv` — step 4: 15 ms at the mean
  drive for U m/s, then a ±20 % square wave at 40 Hz.
- `identification/specimen/` — step 5: the four initial runs below, to fit c1.

## Table 1 initial runs (Section 6)

`table1/initial_VVVm_s_FFFkN.csv`: the initial run (constant drive from the velocity
calibration) of each Table 1 case, 2.5 and 5 m/s with 50 and 100 kN breaking-force
elastic-plastic specimens; the grips take the specimen at about 42 ms.

## Figure 2 look-alike

`figure2_steel_4m_s.csv`: a 4 m/s tensile test of a steel-like specimen (about 15 kN),
constant drive: run-up settled well before the impact at ~43 ms, a few ms of loading and
load-cell ringing after the fracture.
"""


def write_sample_data(
    directory: str | Path,
    vm: VirtualMachine | None = None,
    *,
    seed: int = 0,
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
) -> list[Path]:
    """Write the sample data set into ``directory``; returns the files written."""
    vm = VirtualMachine.default() if vm is None else vm
    root = Path(directory)
    ident = root / "identification"
    for sub in ("calibration", "square_wave", "specimen"):
        (ident / sub).mkdir(parents=True, exist_ok=True)
    (root / "table1").mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def save(path: Path, record) -> None:
        write_record_csv(path, record)
        written.append(path)

    report(progress, 0.0, "calibration runs")
    for i, record in enumerate(calibration_runs(vm, seed=seed, cancel=cancel)):
        level = float(record.metadata["drive_level_V"])
        save(ident / "calibration" / f"calibration_{i:02d}_{level:+.3f}V.csv", record)
    check(cancel)
    report(progress, 0.4, "shut-valve test")
    save(ident / "shut_valve.csv", shut_valve_test(vm, seed=seed + 100))
    report(progress, 0.5, "square-wave tests")
    for i, record in enumerate(square_wave_tests(vm, seed=seed + 200, cancel=cancel)):
        velocity = float(record.metadata["mean_velocity_m_s"])
        save(ident / "square_wave" / f"square_wave_{i:02d}_{velocity:+.2f}m_s.csv", record)
    for i, (velocity, force) in enumerate(TABLE1_CASES):
        check(cancel)
        report(progress, 0.6 + 0.08 * i, f"Table 1 case {i + 1}")
        record = initial_specimen_test(vm, velocity, force, seed=seed + 300 + i)
        name = f"initial_{velocity:.1f}m_s_{force / 1e3:.0f}kN.csv"
        save(root / "table1" / name, record)
        save(ident / "specimen" / name, record)
    report(progress, 0.95, "Figure 2 test")
    record = figure2_test(vm, specimen=SAMPLE_FIGURE2_SPECIMEN, seed=seed + 400)
    save(root / "figure2_steel_4m_s.csv", record)
    readme = root / "README.md"
    atomic_write_text(readme, README.format(seed=seed))
    written.append(readme)
    report(progress, 1.0, "done")
    return written
