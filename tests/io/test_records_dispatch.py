"""read_record / write_record by extension, TDMS import, and the convert command."""

from __future__ import annotations

import builtins

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.errors import InputError
from hrt_gui.io.drives import read_drive
from hrt_gui.io.records import read_record, write_record
from tests.io.conftest import make_record


@pytest.mark.parametrize(
    ("ext", "atol"), [(".csv", 0.0), (".h5", 0.0), (".hdf5", 0.0), (".rsp", 1e-2)]
)
def test_write_read_by_extension(tmp_path, ext, atol) -> None:
    record = make_record()
    write_record(tmp_path / f"r{ext}", record)
    back = read_record(tmp_path / f"r{ext}")
    for name, values in record.channels().items():
        # RPC III stores float32 (relative 6e-8) and no start time.
        np.testing.assert_allclose(back.channels()[name], values, rtol=1e-6, atol=atol)


def test_unknown_extension_and_option(tmp_path) -> None:
    with pytest.raises(InputError, match="unknown record file type"):
        read_record(tmp_path / "r.xlsx")
    write_record(tmp_path / "r.h5", make_record())
    with pytest.raises(InputError, match="does not apply"):
        read_record(tmp_path / "r.h5", delimiter=";")
    with pytest.raises(InputError, match="not supported"):
        write_record(tmp_path / "r.tdms", make_record())


def test_rpc3_record_with_mapping_and_units(rpc3_reference) -> None:
    record = read_record(
        rpc3_reference / "test1.rsp",
        columns={"drive_V": 1, "force_N": "FDO_54xLoc_sh", "position_m": "D_23magLo"},
        units={"ACC_76zGlob": "V"},
    )
    assert record.n_samples == 2048
    assert record.dt_s == pytest.approx(0.004)
    assert record.force_N.max() == pytest.approx(241.960, abs=5e-4)
    assert record.position_m.max() == pytest.approx(
        1.0015, abs=1e-3
    )  # mm -> m (nCode stat 1001.4969 mm)


def test_tdms_import(tmp_path) -> None:
    nptdms = pytest.importorskip("nptdms")
    n = 200
    t = np.arange(n) / 1e4
    channels = [
        nptdms.ChannelObject(
            "test", "Command", 2 + 0 * t, properties={"unit_string": "V", "wf_increment": 1e-4}
        ),
        nptdms.ChannelObject(
            "test", "Stroke", 1e3 * t, properties={"unit_string": "mm", "wf_increment": 1e-4}
        ),
        nptdms.ChannelObject(
            "test", "Load", 5 + 0 * t, properties={"unit_string": "kN", "wf_increment": 1e-4}
        ),
    ]
    with nptdms.TdmsWriter(tmp_path / "r.tdms") as writer:
        writer.write_segment([nptdms.GroupObject("test"), *channels])
    record = read_record(
        tmp_path / "r.tdms", columns={"drive_V": "Command", "position_m": "Stroke"}
    )
    np.testing.assert_allclose(record.time_s, t)
    np.testing.assert_allclose(record.position_m, t)
    np.testing.assert_allclose(record.force_N, 5e3)
    (tmp_path / "bad.tdms").write_bytes(b"TDSm" + b"\x01" * 40)
    with pytest.raises(InputError, match=r"bad\.tdms"):
        read_record(tmp_path / "bad.tdms")


def test_tdms_without_nptdms_gives_clear_message(tmp_path, monkeypatch) -> None:
    real_import = builtins.__import__

    def fake_import(name, *args, **kwargs):
        if name == "nptdms":
            raise ImportError("no nptdms")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake_import)
    import importlib

    monkeypatch.setattr(importlib, "import_module", lambda name: fake_import(name))
    (tmp_path / "r.tdms").write_bytes(b"x")
    with pytest.raises(InputError, match=r"pip install 'hrt_gui\[tdms\]'"):
        read_record(tmp_path / "r.tdms")


def test_convert_cli(tmp_path, capsys) -> None:
    source = tmp_path / "in.csv"
    source.write_text("Zeit;Weg;Kraft;Soll\nms;mm;kN;V\n0,0;1;2;3\n0,1;1;2;3\n0,2;1;2;3\n")
    out = tmp_path / "out.h5"
    args = ["convert", str(source), "-o", str(out), "--map", "time_s=Zeit",
            "--map", "position_m=Weg", "--map", "force_N=Kraft", "--map", "drive_V=Soll",
            "--flip", "force_N"]  # fmt: skip
    assert main(args) == 0
    record = read_record(out)
    np.testing.assert_allclose(record.force_N, -2000.0)
    np.testing.assert_allclose(record.time_s, [0, 1e-4, 2e-4])
    assert main(args) == 2  # exists, no --force
    assert "--force" in capsys.readouterr().err
    assert main([*args, "--force"]) == 0
    # A drive to RPC III and back.
    drive_csv = tmp_path / "d.csv"
    drive_csv.write_text("time_s,drive_V\n0,0\n0.0001,1.5\n0.0002,-2\n")
    assert main(["convert", str(drive_csv), "-o", str(tmp_path / "d.drv"), "--drive"]) == 0
    np.testing.assert_allclose(
        read_drive(tmp_path / "d.drv").drive_V, [0, 1.5, -2], atol=10 / 32752
    )


@pytest.mark.parametrize(
    "content",
    [b"", b"time_s,drive_V\n0,1\n", b"\xff\xfe\x00garbage", b"FORMAT" + b"\x00" * 600],
)
@pytest.mark.parametrize("ext", [".csv", ".h5", ".rsp"])
def test_convert_bad_file_one_line_exit_2(tmp_path, capsys, content, ext) -> None:
    bad = tmp_path / f"bad{ext}"
    bad.write_bytes(content)
    assert main(["convert", str(bad), "-o", str(tmp_path / "o.h5")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(bad) in err
