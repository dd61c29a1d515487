"""``hrt identify --machine``: a description file, or a shipped machine's operator datasheet."""

from __future__ import annotations

import argparse

import pytest

from hrt_gui.cli import main
from hrt_gui.cli.common import machine_description
from hrt_gui.datasheets import datasheet_path


def test_a_shipped_name_stands_for_its_datasheet_and_a_file_for_itself(tmp_path) -> None:
    assert machine_description("medium50") == datasheet_path("medium50")
    own = tmp_path / "medium50"  # a file of that name wins: it is what the operator named
    own.write_text("")
    assert machine_description(str(own)) == own


def test_an_unknown_name_lists_the_shipped_ones(tmp_path, capsys) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match="known: compact25, figure2"):
        machine_description("nosuch")
    record = tmp_path / "r.csv"
    record.write_text("time_s,drive_V,position_m,force_N\n0,0,0,0\n")
    argv = ["identify", "--machine", "nosuch", "--calibration", str(record),
            "--shut-valve", str(record), "--square-wave", str(record),
            "-o", str(tmp_path / "m.json")]  # fmt: skip
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    assert "no such file: nosuch, and no datasheet for machine 'nosuch'" in capsys.readouterr().err
