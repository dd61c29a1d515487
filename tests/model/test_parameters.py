"""Machine description loading and validation."""

from __future__ import annotations

import math

import pytest

from hrt_gui.errors import InputError
from hrt_gui.model.parameters import MachineParameters, load_reference_machine


def test_reference_machine_loads_and_round_trips() -> None:
    params = load_reference_machine()
    again = MachineParameters.from_toml_text(params.to_toml())
    assert again == params


def test_reference_machine_is_a_100kN_20m_s_class_machine() -> None:
    params = load_reference_machine()
    stall_force = params.area * params.pressure_drop
    # A machine rated 100 kN stalls above that: the rated force must leave useful velocity.
    assert 100e3 <= stall_force <= 160e3
    no_load_velocity = params.Kv * math.sqrt(params.pressure_drop / 2) / params.area  # eq. 7, F = 0
    assert 18.0 <= no_load_velocity <= 25.0


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        ({"A1": -1.0}, "key 'A1'"),
        ({"Ps0": 1e5}, "key 'Ps0'"),
        ({"cl": float("nan")}, "key 'cl'"),
        ({"M": "heavy"}, "key 'M'"),
    ],
)
def test_invalid_value_names_the_key(edit: dict, fragment: str) -> None:
    data = load_reference_machine().to_dict() | edit
    with pytest.raises(InputError, match=fragment):
        MachineParameters.from_dict(data, "m.toml")


def test_unknown_and_missing_keys(tmp_path) -> None:
    data = load_reference_machine().to_dict()
    with pytest.raises(InputError, match=r"key 'Mass'"):
        MachineParameters.from_dict(data | {"Mass": 1.0})
    del data["Kv"]
    with pytest.raises(InputError, match="missing key"):
        MachineParameters.from_dict(data)


def test_malformed_toml_names_the_file(tmp_path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("A1 = = 3\n")
    with pytest.raises(InputError, match=r"bad\.toml: malformed TOML"):
        MachineParameters.from_toml(path)
