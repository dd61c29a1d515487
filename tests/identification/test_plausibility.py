"""Plausibility of identification inputs (records for the wrong step) and of fitted models.

Records come from ``sample_data/identification`` (made by the virtual machine's
procedures of :mod:`hrt_gui.machine.procedures`), or the same procedures in memory.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.identification import identify
from hrt_gui.identification.physical import physical_estimates
from hrt_gui.identification.plausibility import (
    PARAMETER_FACTORS,
    ImplausibleInputError,
    check_calibration_record,
    check_shut_valve_record,
    check_specimen_record,
    check_square_wave_record,
    model_findings,
)
from hrt_gui.io.model_file import read_model
from hrt_gui.io.records import read_record
from hrt_gui.model.parameters import load_reference_machine
from tests.conftest import REPO_ROOT

SAMPLE = REPO_ROOT / "sample_data" / "identification"
DEMO_MODEL = REPO_ROOT / "hrt_gui" / "data" / "demo_model.json"
CHECKS = {
    "calibration": check_calibration_record,
    "shut_valve": check_shut_valve_record,
    "square_wave": check_square_wave_record,
    "specimen": check_specimen_record,
}


@pytest.fixture(scope="module")
def sample_records() -> dict[str, list]:
    if not (SAMPLE / "shut_valve.csv").is_file():
        pytest.skip("sample_data/ is not in this checkout")
    return {
        "calibration": [read_record(p) for p in sorted((SAMPLE / "calibration").glob("*.csv"))],
        "shut_valve": [read_record(SAMPLE / "shut_valve.csv")],
        "square_wave": [read_record(p) for p in sorted((SAMPLE / "square_wave").glob("*.csv"))],
        "specimen": [read_record(p) for p in sorted((SAMPLE / "specimen").glob("*.csv"))],
    }


def test_each_record_passes_its_own_step_and_is_refused_by_every_other(sample_records) -> None:
    machine = load_reference_machine()
    for role, records in sample_records.items():
        for record in records:
            for step, check in CHECKS.items():
                if step == role:
                    check(record, machine)
                else:
                    with pytest.raises(ImplausibleInputError, match="does not look like"):
                        check(record, machine)


def test_shut_valve_record_as_calibration_names_the_drive_step(sample_records) -> None:
    record = sample_records["shut_valve"][0]
    # The shut instant the procedure logged in the file header (shut_time_s: 0.0834).
    shut_ms = float(record.metadata["shut_time_s"]) * 1e3
    level = float(record.metadata["drive_level_V"])
    with pytest.raises(ImplausibleInputError) as info:
        check_calibration_record(record, load_reference_machine())
    assert str(info.value) == (
        "shut_valve.csv does not look like a velocity calibration run: the drive is not"
        f" constant (steps from {level:.3g} V to 0 V at {shut_ms:.0f} ms)"
    )


def test_specimen_record_in_a_no_specimen_step_names_the_force_pulse(sample_records) -> None:
    record = sample_records["specimen"][0]  # initial_2.5m_s_100kN.csv: breaks at 100 kN
    with pytest.raises(ImplausibleInputError, match=r"a force pulse of 100 kN at \d+ ms"):
        check_calibration_record(record, load_reference_machine())


def test_shut_valve_without_an_oscillation_is_refused(sample_records) -> None:
    record = sample_records["shut_valve"][0]
    flat = type(record)(
        record.time_s,
        record.drive_V,
        np.where(record.drive_V == 0.0, 0.0, record.position_m),  # no ringing at all
        record.force_N,
        source="flat.csv",
    )
    with pytest.raises(ImplausibleInputError, match="no decaying oscillation"):
        check_shut_valve_record(flat, load_reference_machine())
    # A drive channel that hides the shut is accepted when the operator gives the instant.
    hidden = type(record)(
        record.time_s,
        np.full(record.n_samples, float(record.drive_V[0])),
        record.position_m,
        record.force_N,
    )
    with pytest.raises(ImplausibleInputError, match="does not step to 0 V"):
        check_shut_valve_record(hidden, load_reference_machine())
    check_shut_valve_record(hidden, load_reference_machine(), shut_time_given=True)


def test_identify_refuses_a_record_for_the_wrong_step_before_fitting(sample_records) -> None:
    with pytest.raises(ImplausibleInputError, match=r"shut_valve\.csv does not look like a velo"):
        identify(
            load_reference_machine(),
            sample_records["shut_valve"],
            sample_records["shut_valve"][0],
            sample_records["square_wave"],
        )


def test_hrt_identify_with_the_shut_valve_record_as_calibration_exits_2(
    sample_records, tmp_path, capsys
) -> None:
    out = tmp_path / "model.json"
    args = ["identify", "--calibration", str(SAMPLE / "shut_valve.csv")]
    args += ["--shut-valve", str(SAMPLE / "shut_valve.csv"), "--square-wave"]
    args += [*map(str, sorted((SAMPLE / "square_wave").glob("*.csv"))), "-o", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the drive is not constant (steps from" in err
    assert not out.exists()


def test_omega2_ten_times_the_datasheet_is_refused_and_twice_is_warned() -> None:
    model = read_model(DEMO_MODEL)
    estimate = physical_estimates(model.machine)["omega2"]  # eq. 15: 1 689 rad/s
    assert model_findings(model) == []  # the shipped model is plausible
    tenfold = model_findings(model.with_updates(omega2=9.684 * estimate))
    assert [f.severity for f in tenfold] == ["refusal"]
    assert tenfold[0].message.startswith(
        "ω₂ = 16 356 rad/s is 9.7× the datasheet estimate 1 689 rad/s"
    )
    twice = model_findings(model.with_updates(omega2=2.0 * estimate))
    assert [f.severity for f in twice] == ["warning"] and "2×" in twice[0].message
    warn, refuse = PARAMETER_FACTORS["omega2"]
    low = model_findings(model.with_updates(omega2=estimate / (0.5 * (warn + refuse))))
    assert [f.severity for f in low] == ["warning"] and "1/" in low[0].message
    assert model_findings(model.with_updates(omega2=0.9 * warn * estimate)) == []


def test_poor_fit_figure_and_short_table_are_warned() -> None:
    model = read_model(DEMO_MODEL)
    fits = {**model.fits, "shut_valve": {**model.fits["shut_valve"], "fit_percent": 12.0}}
    found = model_findings(model.with_updates(fits=fits))
    assert [f.message for f in found] == ["the shut-valve fit figure is 12.0 % (below 70 %)"]
    from hrt_gui.model.calibration import CalibrationTable

    short = CalibrationTable(np.array([0.0, 2.0]), np.array([0.0, 3.8]))
    found = model_findings(model.with_updates(calibration=short))
    assert any("only 2 points" in f.message for f in found)


def test_identify_warns_and_records_the_doubts_in_the_provenance(
    sample_records, tmp_path, capsys
) -> None:
    # A datasheet moving mass 100x too small puts eq. 15's ω₂ 10x above the fitted one.
    machine_file = tmp_path / "machine.toml"
    text = load_reference_machine().to_toml().replace("\nM = 23.0", "\nM = 0.23")
    assert "M = 0.23" in text
    machine_file.write_text(text)
    out = tmp_path / "model.json"
    args = ["identify", "--machine", str(machine_file)]
    args += ["--calibration", *map(str, sorted((SAMPLE / "calibration").glob("*.csv")))]
    args += ["--shut-valve", str(SAMPLE / "shut_valve.csv"), "--square-wave"]
    args += [*map(str, sorted((SAMPLE / "square_wave").glob("*.csv"))), "-o", str(out)]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "warning:" in err and "ω₂ = " in err and "1/" in err
    model = read_model(out)
    doubts = model.provenance["plausibility_warnings"]
    assert any(d.startswith("ω₂ = ") and "learning will refuse" in d for d in doubts)


def test_machine_description_typo_names_the_nearest_key(tmp_path: Path) -> None:
    path = tmp_path / "m.toml"
    path.write_text(load_reference_machine().to_toml().replace("\nM = ", "\nMas = "))
    from hrt_gui.errors import InputError
    from hrt_gui.model.parameters import MachineParameters

    with pytest.raises(InputError, match=r"unknown key 'Mas' in the machine description \(did"):
        MachineParameters.from_toml(path)
    with pytest.raises(InputError, match=r"did you mean 'M'\?"):
        MachineParameters.from_toml(path)
