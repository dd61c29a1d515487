"""sample_data/ is what ``hrt simulate sample-data`` regenerates."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hrt_gui.io.csv_records import read_record_csv
from hrt_gui.machine.sample_data import write_sample_data

SAMPLE_DATA = Path(__file__).resolve().parents[2] / "sample_data"


@pytest.mark.skipif(not SAMPLE_DATA.is_dir(), reason="sample_data/ not in this checkout")
def test_shipped_sample_data_is_regenerated_by_the_command(tmp_path: Path) -> None:
    written = write_sample_data(tmp_path)
    names = sorted(str(p.relative_to(tmp_path)) for p in written)
    shipped = sorted(str(p.relative_to(SAMPLE_DATA)) for p in SAMPLE_DATA.rglob("*") if p.is_file())
    assert names == shipped
    assert (tmp_path / "README.md").read_text() == (SAMPLE_DATA / "README.md").read_text()
    for name in names:
        if not name.endswith(".csv"):
            continue
        fresh, old = read_record_csv(tmp_path / name), read_record_csv(SAMPLE_DATA / name)
        assert fresh.metadata == old.metadata
        np.testing.assert_array_equal(fresh.time_s, old.time_s)
        np.testing.assert_array_equal(fresh.drive_V, old.drive_V)
        # One quantisation step of slack: a different CPU may round the last bit differently.
        np.testing.assert_allclose(fresh.position_m, old.position_m, rtol=0, atol=6.2e-6)
        np.testing.assert_allclose(fresh.force_N, old.force_N, rtol=0, atol=4.7)
    total = sum(p.stat().st_size for p in written)
    assert total < 5e6
