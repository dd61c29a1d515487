"""Plausibility before a drive is computed: the model, the target's table range, the stroke.

Through the API (:mod:`hrt_gui.learning.plausibility`) and the commands that write drives
(``hrt drive``, ``hrt iterate``, ``hrt warm-start``): a refusal exits 2 with one line and
writes nothing, a warning goes to stderr and the drive is written.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.identification.physical import physical_estimates
from hrt_gui.identification.plausibility import ImplausibleInputError
from hrt_gui.io.model_file import read_model, write_model
from hrt_gui.learning.plausibility import (
    check_constant_target,
    check_model_for_learning,
    check_profile_target,
    check_target_in_table,
    stroke_m,
)
from tests.conftest import REPO_ROOT

DEMO_MODEL = REPO_ROOT / "hrt_gui" / "data" / "demo_model.json"
SPECIMEN_RECORD = REPO_ROOT / "sample_data" / "table1" / "initial_2.5m_s_50kN.csv"


@pytest.fixture(scope="module")
def demo():
    return read_model(DEMO_MODEL)


def _drive(model_path, out, *extra: str) -> list[str]:
    return [
        "drive", "constant", "--model", str(model_path), "--rate", "10000", "-o", str(out),
        *extra,
    ]  # fmt: skip


def test_target_beyond_the_calibration_table_is_refused(demo) -> None:
    # The demo table ends at +11.43 m/s (+6 V) and -11.43 m/s (-6 V).
    high = float(demo.calibration.velocity_m_s[-1])
    check_target_in_table(demo, high)
    with pytest.raises(ImplausibleInputError, match=r"target 15 m/s is beyond .* to 11\.43 m/s"):
        check_target_in_table(demo, 15.0)
    with pytest.raises(ImplausibleInputError, match="extrapolate the table"):
        check_profile_target(demo, np.array([0.0, 0.02]), np.array([0.0, -12.0]))


def test_hrt_drive_beyond_the_table_exits_2_and_writes_nothing(tmp_path, capsys) -> None:
    out = tmp_path / "d.csv"
    assert main(_drive(DEMO_MODEL, out, "--velocity", "15", "--duration", "0.02")) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "beyond the calibration table's range" in err
    assert not out.exists()
    assert main(_drive(DEMO_MODEL, out, "--velocity", "11", "--duration", "0.02")) == 0


def test_hrt_iterate_and_warm_start_beyond_the_table_exit_2(tmp_path, capsys) -> None:
    out = tmp_path / "next.csv"
    common = ["--model", str(DEMO_MODEL), "--drive", str(SPECIMEN_RECORD)]
    common += ["--record", str(SPECIMEN_RECORD), "--velocity", "15", "-o", str(out)]
    assert main(["iterate", *common]) == 2
    assert "target 15 m/s is beyond" in capsys.readouterr().err
    assert main(["warm-start", *common, "--breaking-force", "70e3"]) == 2
    assert "target 15 m/s is beyond" in capsys.readouterr().err
    assert not out.exists()


def test_duration_beyond_the_stroke_is_refused_with_a_milliseconds_hint(
    demo, tmp_path, capsys
) -> None:
    # eq. 30 with the reference machine: V10/A1 + V20/A2 = 2 x 1.2e-3 / 54e-4 = 0.444 m.
    assert stroke_m(demo.machine) == pytest.approx(2 * 1.2e-3 / 54e-4)
    out = tmp_path / "d.csv"
    assert main(_drive(DEMO_MODEL, out, "--velocity", "2.5", "--duration", "75")) == 2
    err = capsys.readouterr().err
    assert "75 s at 2.5 m/s travels 187.5 m" in err
    assert "stroke of 0.444 m" in err and "75 ms is 0.075 s" in err
    assert not out.exists()
    # 0.3 s at 2.5 m/s (0.75 m) is too long as well, but not a unit slip: no hint.
    with pytest.raises(ImplausibleInputError) as info:
        check_constant_target(demo, 2.5, 0.3)
    assert "travels 0.75 m" in str(info.value) and "milliseconds" not in str(info.value)
    assert main(_drive(DEMO_MODEL, out, "--velocity", "2.5", "--duration", "0.075")) == 0


def test_model_file_with_omega2_hand_edited_is_refused_or_warned(demo, tmp_path, capsys) -> None:
    estimate = physical_estimates(demo.machine)["omega2"]
    tenfold = tmp_path / "tenfold.json"
    data = json.loads(DEMO_MODEL.read_text(encoding="utf-8"))
    data["omega2"] *= 10
    tenfold.write_text(json.dumps(data))
    with pytest.raises(ImplausibleInputError, match=r"ω₂ = 16 356 rad/s is 9\.7×"):
        check_model_for_learning(read_model(tenfold), tenfold)
    out = tmp_path / "d.csv"
    assert main(_drive(tenfold, out, "--velocity", "2.5", "--duration", "0.075")) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "model refused for learning" in err and "factor 3" in err
    assert not out.exists()
    for command in ("iterate", "warm-start"):
        args = [command, "--model", str(tenfold), "--drive", str(SPECIMEN_RECORD), "--record"]
        args += [str(SPECIMEN_RECORD), "--velocity", "2.5", "-o", str(out)]
        args += ["--breaking-force", "70e3"] if command == "warm-start" else []
        assert main(args) == 2
        assert "model refused for learning" in capsys.readouterr().err
    # Within the factor: a warning on stderr and the drive is written.
    doubled = tmp_path / "doubled.json"
    write_model(doubled, demo.with_updates(omega2=2.0 * estimate))
    assert main(_drive(doubled, out, "--velocity", "2.5", "--duration", "0.075")) == 0
    err = capsys.readouterr().err
    assert err.startswith(f"warning: {doubled}: ω₂ = ") and "2×" in err
    assert out.exists()


def test_model_file_typo_inside_units_is_refused_with_the_nearest_key(tmp_path, capsys) -> None:
    data = json.loads(DEMO_MODEL.read_text(encoding="utf-8"))
    data["units"]["omgea2"] = data["units"].pop("omega2")
    path = tmp_path / "typo.json"
    path.write_text(json.dumps(data))
    out = tmp_path / "d.csv"
    assert main(_drive(path, out, "--velocity", "2.5", "--duration", "0.075")) == 2
    err = capsys.readouterr().err
    assert "unknown key 'omgea2' in units (did you mean 'omega2'?)" in err
    assert err.count("\n") == 1 and not out.exists()
