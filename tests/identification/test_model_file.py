"""The model file: JSON round trip and validation that names the offending key."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.identification import initial_model
from hrt_gui.io.model_file import SCHEMA_VERSION, model_to_dict, read_model, write_model
from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.model.parameters import load_reference_machine


@pytest.fixture
def model():
    table = CalibrationTable(np.array([-5.0, -0.1, 0.1, 5.0]), np.array([-9.0, 0.0, 0.0, 9.5]))
    return initial_model(load_reference_machine()).with_updates(
        calibration=table,
        c1=0.7,
        c1_by_velocity={2.5: 0.8, 5.0: 0.6},
        fits={"shut_valve": {"fit_percent": 91.0, "uncertainties": {"omega2": float("inf")}}},
        provenance={"records": {"shut_valve": [{"sha256": "ab" * 32}]}},
    )


def test_round_trip(tmp_path, model) -> None:
    path = tmp_path / "model.json"
    write_model(path, model)
    back = read_model(path)
    assert back.parameters() == model.parameters()
    assert np.array_equal(back.calibration.drive_V, model.calibration.drive_V)
    assert np.array_equal(back.calibration.velocity_m_s, model.calibration.velocity_m_s)
    assert back.c1_by_velocity == model.c1_by_velocity
    assert back.machine == model.machine
    assert back.provenance == model.provenance
    # inf is not JSON: an undetermined uncertainty is stored as null.
    assert back.fits["shut_valve"]["uncertainties"]["omega2"] is None


def test_the_spool_rate_limit_is_kept_and_left_out_when_there_is_none(tmp_path, model) -> None:
    path = tmp_path / "model.json"
    write_model(path, model)
    # No limit identified: JSON has no infinity, so the key is left out and reads as none.
    assert "spool_rate_per_s" not in json.loads(path.read_text())
    assert read_model(path).spool_rate_per_s == float("inf")
    write_model(path, model.with_updates(spool_rate_per_s=91.5))
    data = json.loads(path.read_text())
    assert data["spool_rate_per_s"] == 91.5
    assert data["units"]["spool_rate_per_s"] == "1/s"
    assert read_model(path).spool_rate_per_s == 91.5


@pytest.mark.parametrize("rate", [0.0, -1.0, float("nan"), True])
def test_a_spool_rate_that_is_not_a_positive_number_is_refused(model, rate) -> None:
    with pytest.raises(InputError, match="spool_rate_per_s"):
        model.with_updates(spool_rate_per_s=rate)


def test_file_layout_is_human_readable(tmp_path, model) -> None:
    path = tmp_path / "model.json"
    write_model(path, model)
    data = json.loads(path.read_text())
    assert data["schema_version"] == SCHEMA_VERSION
    for key in ("omega1", "zeta1", "delay", "omega2", "zeta20", "zeta21", "c1"):
        assert isinstance(data[key], float)
    assert set(data["calibration"]) == {"drive_V", "velocity_m_s"}
    assert data["machine"] == load_reference_machine().to_dict()
    assert data["c1_by_velocity"] == {"velocity_m_s": [2.5, 5.0], "c1": [0.8, 0.6]}
    assert path.read_text().count("\n") > 20  # indented


@pytest.mark.parametrize(
    ("change", "location"),
    [
        (lambda d: d.pop("omega2"), "key 'omega2'"),
        (lambda d: d.update(zeta1="0.7"), "key 'zeta1'"),
        (lambda d: d.update(delay=True), "key 'delay'"),
        (lambda d: d.update(c1=-0.1), "key 'c1'"),
        (lambda d: d.update(omega1=0.0), "key 'omega1'"),
        (lambda d: d.update(schema_version=99), "key 'schema_version'"),
        (lambda d: d.pop("schema_version"), "key 'schema_version'"),
        (lambda d: d.update(zeta_21=0.1), "key 'zeta_21'"),
        (lambda d: d["calibration"].pop("drive_V"), "key 'calibration.drive_V'"),
        (lambda d: d["calibration"].update(velocity_m_s=[3, 2, 1, 0]), "key 'calibration'"),
        (lambda d: d["calibration"].update(drive_V=[0, "x", 1, 2]), "key 'calibration.drive_V'"),
        (lambda d: d["machine"].pop("A1"), "key 'machine.A1'"),
        (lambda d: d["machine"].update(M=-1.0), "key 'machine.M'"),
        (lambda d: d.update(c1_by_velocity={"velocity_m_s": [1.0], "c1": []}), "c1_by_velocity"),
        (lambda d: d.update(fits=[]), "key 'fits'"),
        (lambda d: d.update(spool_rate_per_s=-5.0), "key 'spool_rate_per_s'"),
        (lambda d: d.update(spool_rate_per_s="90"), "key 'spool_rate_per_s'"),
        (lambda d: d["units"].update(spool_rate_per_s="Hz"), "key 'units.spool_rate_per_s'"),
    ],
)
def test_invalid_content_names_the_key(tmp_path, model, change, location) -> None:
    data = model_to_dict(model)
    change(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError) as info:
        read_model(path)
    assert location in str(info.value)
    assert "bad.json" in str(info.value)


def test_malformed_json_names_the_line(tmp_path) -> None:
    path = tmp_path / "broken.json"
    path.write_text('{\n  "schema_version": 1,\n  "omega1": ,\n}')
    with pytest.raises(InputError, match="line 3"):
        read_model(path)


def test_missing_file(tmp_path) -> None:
    with pytest.raises(InputError, match="file not found"):
        read_model(tmp_path / "none.json")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["units"].update(omgea2="rad/s"), "unknown key 'omgea2' in units"),
        (lambda d: d["units"].update(omega2="Hz"), "unit 'Hz' of omega2 differs"),
        (lambda d: d["calibration"].update(drive_v=[]), "did you mean 'drive_V'?"),
        (lambda d: d["machine"].update(Mass=23.0), "did you mean 'M'?"),
        (lambda d: d.update(zeta_21=0.1), "unknown key 'zeta_21' in the model file (did you"),
    ],
)
def test_unknown_keys_anywhere_are_refused_with_the_nearest_one(
    tmp_path, model, change, message
) -> None:
    data = model_to_dict(model)
    change(data)
    path = tmp_path / "m.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match=re.escape(message)):
        read_model(path)
