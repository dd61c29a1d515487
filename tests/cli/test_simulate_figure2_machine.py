"""``hrt simulate specimen --machine FILE`` with the shipped Figure 2 machine file.

The command line must reproduce the library's Figure 2 look-alike
(:func:`hrt_gui.machine.procedures.figure2_test`) when given the same machine file,
velocity, hit time and specimen: same constant drive (from that machine's velocity
calibration), same slack, same record.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.io.csv_records import read_record_csv
from hrt_gui.machine import VirtualMachine
from hrt_gui.machine.procedures import FIGURE2_SPECIMEN, FIGURE2_VELOCITY_M_S, figure2_test
from hrt_gui.machine.truth import shipped_truth_path


def test_specimen_run_on_the_figure2_machine_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    machine = shipped_truth_path("figure2")
    out = tmp_path / "figure2.csv"
    specimen = FIGURE2_SPECIMEN
    args = ["simulate", "specimen", "--machine", str(machine), "-o", str(out)]
    args += ["--velocity", f"{FIGURE2_VELOCITY_M_S:g}", "--breaking-force", "15e3"]
    args += ["--hit-time", "0.0432", "--duration", "0.07"]
    for key in ("elongation_at_break_m", "stiffness_N_m", "yield_ratio"):
        args += ["--specimen-param", f"{key}={getattr(specimen, key)!r}"]
    assert main(args) == 0
    assert "wrote" in capsys.readouterr().out
    record = read_record_csv(out)
    assert record.metadata["machine"] == VirtualMachine.figure2().name
    expected = figure2_test(seed=0)
    np.testing.assert_allclose(record.drive_V, expected.drive_V, rtol=1e-9)
    # The CSV keeps enough digits for one sensor quantisation step to survive.
    np.testing.assert_allclose(record.position_m, expected.position_m, rtol=0, atol=1e-7)
    np.testing.assert_allclose(record.force_N, expected.force_N, rtol=0, atol=0.1)
    assert record.force_N.max() == pytest.approx(15e3, rel=0.1)


def test_shipped_machine_by_name_and_its_keys_match(tmp_path) -> None:
    from hrt_gui.cli import main
    from hrt_gui.cli.simulate_cmd import SHIPPED_MACHINE_NAMES
    from hrt_gui.io.csv_records import read_record_csv
    from hrt_gui.machine.truth import SHIPPED_MACHINES

    assert set(SHIPPED_MACHINE_NAMES) == set(SHIPPED_MACHINES)
    out = tmp_path / "r.csv"
    args = ["simulate", "specimen", "--velocity", "4", "--breaking-force", "15000"]
    assert main([*args, "--machine", "figure2", "--duration", "0.03", "-o", str(out)]) == 0
    assert read_record_csv(out).n_samples > 0
    with pytest.raises(SystemExit) as info:  # argparse usage error: one line, status 2
        main([*args, "--machine", "no-such-machine", "-o", str(out), "--force"])
    assert info.value.code == 2
