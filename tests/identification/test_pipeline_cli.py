"""``identify`` (all steps in order) and ``hrt identify`` on a sample-data folder."""

from __future__ import annotations

from pathlib import Path

import pytest

from hrt_gui.cli import main
from hrt_gui.errors import Cancelled, InputError
from hrt_gui.identification import identify
from hrt_gui.io.csv_records import write_record_csv
from hrt_gui.io.model_file import read_model
from hrt_gui.model.parameters import load_reference_machine
from hrt_gui.tasks import CancelToken

REPO_ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def sample_dir(standard_set, tmp_path_factory) -> Path:
    """The bundled ``sample_data/identification`` if present, else the same layout in tmp."""
    bundled = REPO_ROOT / "sample_data" / "identification"
    if (bundled / "shut_valve.csv").is_file():
        return bundled
    root = tmp_path_factory.mktemp("sample") / "identification"
    for sub in ("calibration", "square_wave", "specimen"):
        (root / sub).mkdir(parents=True)
    for i, rec in enumerate(standard_set["calibration"]):
        write_record_csv(root / "calibration" / f"calibration_{i:02d}.csv", rec)
    write_record_csv(root / "shut_valve.csv", standard_set["shut_valve"][0])
    for i, rec in enumerate(standard_set["square_wave"]):
        write_record_csv(root / "square_wave" / f"square_wave_{i:02d}.csv", rec)
    for i, rec in enumerate(standard_set["specimen"]):
        write_record_csv(root / "specimen" / f"specimen_{i:02d}.csv", rec)
    return root


def _args(folder: Path, output: Path) -> list[str]:
    return [
        "identify",
        "--calibration",
        *map(str, sorted((folder / "calibration").glob("*.csv"))),
        "--shut-valve",
        str(folder / "shut_valve.csv"),
        "--square-wave",
        *map(str, sorted((folder / "square_wave").glob("*.csv"))),
        "--specimen",
        *map(str, sorted((folder / "specimen").glob("*.csv"))),
        "-o",
        str(output),
    ]


def test_hrt_identify_on_the_sample_data(sample_dir, identified, tmp_path, capsys) -> None:
    out = tmp_path / "model.json"
    assert main(_args(sample_dir, out)) == 0
    text = capsys.readouterr().out
    for key in ("omega1", "zeta1", "delay", "omega2", "zeta20", "zeta21", "c1", "fit %"):
        assert key in text
    model = read_model(out)
    # The same virtual machine as the in-memory identification (same records, unless the
    # bundled folder was made with other seeds): the same model within a few per cent.
    for key, value in identified.model.parameters().items():
        assert getattr(model, key) == pytest.approx(value, rel=0.05, abs=1e-4), key
    assert model.c1 > 0.0
    assert set(model.fits) >= {"calibration", "shut_valve", "square_wave", "specimen"}
    sources = [r["source"] for r in model.provenance["records"]["calibration"]]
    assert all(s.endswith(".csv") for s in sources)
    assert all(r["of"] == "file" for r in model.provenance["records"]["shut_valve"])
    # An existing model file is kept unless --force is given.
    assert main(_args(sample_dir, out)) == 2
    assert "--force" in capsys.readouterr().err
    assert main([*_args(sample_dir, out), "--force"]) == 0


def test_record_lacking_what_its_step_needs_exits_2(sample_dir, tmp_path, capsys) -> None:
    args = _args(sample_dir, tmp_path / "m.json")
    calibration_file = sorted((sample_dir / "calibration").glob("*.csv"))[0]
    # A calibration run given as a specimen test: no force above the threshold.
    cut = args.index("--specimen") + 1
    args = [*args[:cut], str(calibration_file), *args[cut + 4 :]]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and calibration_file.name in err and "no force pulse" in err
    # ... and as a square wave: its drive is constant.
    args = _args(sample_dir, tmp_path / "m2.json")
    cut = args.index("--square-wave") + 1
    args = [*args[:cut], str(calibration_file), *args[cut + 3 :]]
    assert main(args) == 2
    assert "not a square wave (the drive is constant" in capsys.readouterr().err


def test_identify_reports_progress_and_can_be_cancelled(standard_set) -> None:
    seen: list[tuple[float, str]] = []
    token = CancelToken()

    def progress(fraction: float, message: str) -> None:
        seen.append((fraction, message))
        if "square-wave" in message:
            token.cancel()

    with pytest.raises(Cancelled):
        identify(
            load_reference_machine(),
            standard_set["calibration"],
            standard_set["shut_valve"],
            standard_set["square_wave"],
            progress=progress,
            cancel=token,
        )
    fractions = [f for f, _ in seen]
    assert fractions == sorted(fractions) and 0.1 <= fractions[-1] < 0.8


def test_identify_needs_exactly_one_shut_valve_record(standard_set) -> None:
    with pytest.raises(InputError, match="one shut-valve record"):
        identify(
            load_reference_machine(), standard_set["calibration"], [], standard_set["square_wave"]
        )


def test_specimen_velocity_count_must_match(sample_dir, tmp_path, capsys) -> None:
    args = [*_args(sample_dir, tmp_path / "m.json"), "--specimen-velocity", "2.5", "5"]
    assert main(args) == 2
    assert "--specimen-velocity" in capsys.readouterr().err


def test_shipped_demo_model_is_valid_and_made_from_the_sample_data() -> None:
    from hrt_gui.identification._records import record_sha256
    from hrt_gui.io.records import read_record

    path = REPO_ROOT / "hrt_gui" / "data" / "demo_model.json"
    model = read_model(path)
    assert model.c1 > 0 and set(model.fits) >= {"calibration", "shut_valve", "square_wave"}
    shut = REPO_ROOT / "sample_data" / "identification" / "shut_valve.csv"
    if not shut.is_file():
        pytest.skip("sample_data/ is not in this checkout")
    recorded = model.provenance["records"]["shut_valve"][0]["sha256"]
    assert recorded == record_sha256(read_record(shut))["sha256"], (
        "hrt_gui/data/demo_model.json is older than sample_data/: regenerate it with"
        " `hrt identify` on sample_data/identification (see docs/identification.md)"
    )
