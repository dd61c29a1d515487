"""The family of shipped machines: catalogue, physical ranges, datasheets, specimen cases.

Ranges are the ones the family is specified to span (docs/machine.md, "Machine family"):
moving mass 15-45 kg, valve 60-200 Hz with 0.8-3 ms dead time, supply 180-320 bar, load
cell/grip ringing 1.5-5 kHz with 2-30 % of critical damping. The ringing is the grip on
the load cell, sqrt(k_lc / m_grip) (the frame, ~10x slower and ~100x heavier, barely
moves at kHz).
"""

from __future__ import annotations

import math
import re
import tomllib

import pytest

from hrt_gui.cli import main
from hrt_gui.datasheets import datasheet_path, load_datasheet
from hrt_gui.errors import InputError
from hrt_gui.machine import VirtualMachine, family
from hrt_gui.machine.truth import MachineTruth, shipped_truth_path

NAMES = [m.name for m in family.members()]


def truth_of(name: str) -> MachineTruth:
    return MachineTruth.from_toml(shipped_truth_path(name))


def test_eight_machines_three_held_out_spread_over_the_family() -> None:
    members = family.members()
    assert len(members) >= 8 and len(set(NAMES)) == len(NAMES)
    assert {"table1", "figure2"} <= set(NAMES)
    held = family.held_out_members()
    assert len(held) >= 3
    assert not {"table1", "figure2"} & {m.name for m in held}  # both were fitted to the paper
    # Spread, not the extremes only: for mass and valve frequency, every held-out machine
    # has a development machine on either side of it.
    dev = family.development_members()
    for key in ("M", "omega1"):
        values = [getattr(truth_of(m.name), key) for m in dev]
        for m in held:
            value = getattr(truth_of(m.name), key)
            assert min(values) < value < max(values), (m.name, key, value)


def test_default_is_an_alias_of_table1() -> None:
    assert family.member("default") == family.member("table1")
    assert VirtualMachine.shipped("default").name == VirtualMachine.shipped("table1").name
    with pytest.raises(InputError, match="no shipped machine 'nope'"):
        family.member("nope")


@pytest.mark.parametrize("name", NAMES)
def test_truth_within_the_family_ranges(name: str) -> None:
    t = truth_of(name)
    assert 15.0 <= t.M <= 45.0
    assert 60.0 <= t.omega1 / (2 * math.pi) <= 200.0
    assert 0.8e-3 <= t.delay <= 3.0e-3
    assert 180e5 <= t.Ps0 <= 320e5
    ring_Hz = math.sqrt(t.load_cell_stiffness / t.grip_mass) / (2 * math.pi)
    zeta = t.load_cell_damping / (2 * math.sqrt(t.load_cell_stiffness * t.grip_mass))
    assert 1.4e3 <= ring_Hz <= 5.1e3, ring_Hz
    assert 0.02 <= zeta <= 0.3 + 1e-3, zeta
    assert 0.3e9 <= t.B <= 1.6e9 and t.slew_rate > 0


@pytest.mark.parametrize("name", NAMES)
def test_every_truth_value_says_why(name: str) -> None:
    """Each parameter line of the truth file carries a comment (its justification)."""
    lines = shipped_truth_path(name).read_text(encoding="utf-8").splitlines()
    values = [ln for ln in lines if re.match(r"^[A-Za-z_0-9]+\s*=", ln)]
    bare = [ln for ln in values if "#" not in ln and not ln.startswith(("name", "class"))]
    # Booleans of optional sensors and the held-out flag may stand alone.
    bare = [ln for ln in bare if not re.search(r"=\s*(true|false)\s*$", ln)]
    assert bare == []


@pytest.mark.parametrize("name", NAMES)
def test_datasheet_is_off_the_truth_like_a_real_one(name: str) -> None:
    t = truth_of(name)
    sheet = load_datasheet(name)
    truth_slope = t.polytropic_exponent * t.Ps0 * t.area / t.gas_volume  # linearised eq. 31
    pairs = {
        "M": (sheet.M, t.M),
        "B": (sheet.B, t.B),
        "V10": (sheet.V10, t.V10),
        "Ps0": (sheet.Ps0, t.Ps0),
        "Kv": (sheet.Kv, t.Kv),
        "delay": (sheet.delay, t.delay),
        "omega1": (sheet.omega1, t.omega1),
        "d_acc": (sheet.d_acc, truth_slope),
        "A1": (sheet.A1, t.A1),
    }
    off = {k: abs(a / b - 1.0) for k, (a, b) in pairs.items()}
    assert max(off.values()) <= 0.25, off  # a datasheet, not a guess
    assert sum(v > 0.02 for v in off.values()) >= 3, off  # ... and not the truth either
    assert sheet.cl == 0.0  # leakage is not on data sheets


def test_datasheets_are_hand_written_files_not_the_truth() -> None:
    for name in NAMES:
        text = datasheet_path(name).read_text(encoding="utf-8")
        assert "held_out" not in text and "[valve]" not in text
    with pytest.raises(InputError, match="no datasheet"):
        datasheet_path("nope")


@pytest.mark.parametrize("name", NAMES)
def test_specimen_cases_at_45_and_90_percent_of_stall(name: str) -> None:
    t = truth_of(name)
    stall = t.Ps0 * t.area
    cases = family.member(name).cases
    assert [c.name for c in cases] == ["45%-short", "45%-long", "90%-short", "90%-long"]
    for c in cases:
        share = 0.45 if c.name.startswith("45") else 0.9
        assert c.breaking_force_N == pytest.approx(share * stall, rel=0.02)
        assert 1.0 <= c.velocity_m_s <= 8.0
    assert cases[0].elongation_at_break_m < cases[1].elongation_at_break_m
    assert family.specimen_case(name, "90%-long") == cases[3]


def test_catalogue_keys_are_checked(tmp_path) -> None:
    from hrt_gui.machine.truth import machine_catalogue_entry

    text = shipped_truth_path("compact25").read_text(encoding="utf-8")
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("held_out = false", 'held_out = "no"'), encoding="utf-8")
    with pytest.raises(InputError, match="true or false"):
        machine_catalogue_entry(bad)
    MachineTruth.from_toml(bad)  # the physics is unaffected by the catalogue keys
    plain = tomllib.loads(text)
    assert plain["class"] and plain["held_out"] is False


def test_cli_lists_the_machines(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "machines"]) == 0
    out = capsys.readouterr().out
    for m in family.members():
        row = next(line for line in out.splitlines() if line.startswith(m.name + " "))
        assert ("yes" if m.held_out else "no") in row.split()[1]
    assert "90%-long" in out


@pytest.mark.parametrize("name", NAMES)
def test_cli_simulates_each_machine_by_name(name: str, tmp_path) -> None:
    from hrt_gui.io.csv_records import read_record_csv

    out = tmp_path / "r.csv"
    args = ["simulate", "specimen", "--machine", name, "--velocity", "2.5"]
    args += ["--breaking-force", "15e3", "--duration", "0.05", "-o", str(out)]
    assert main(args) == 0
    record = read_record_csv(out)
    assert record.metadata["machine"] == VirtualMachine.shipped(name).name
    assert record.force_N.max() > 10e3  # the specimen was hit and loaded


#: ω₂ (rad/s) quoted in each new truth file's V10 comment (eq. 15 at mid stroke).
QUOTED_OMEGA2 = {
    "compact25": 1200.0,
    "medium50": 1310.0,
    "seal80": 1520.0,
    "slowvalve": 990.0,
    "heavy45": 890.0,
    "longhose": 630.0,
}


@pytest.mark.parametrize("name", sorted(QUOTED_OMEGA2))
def test_quoted_omega2_matches_eq_15(name: str) -> None:
    from hrt_gui.model.linear import actuator_omega2

    from .test_figure2_machine import core_parameters

    text = shipped_truth_path(name).read_text(encoding="utf-8")
    assert f"w2 = {QUOTED_OMEGA2[name]:.0f} rad/s" in text
    omega2 = actuator_omega2(core_parameters(truth_of(name)))
    assert omega2 == pytest.approx(QUOTED_OMEGA2[name], rel=0.01)
