"""File layer speed.

* ``RPC III read``: the 76,800 x 6 reference file ``acc_belgium_road_half_20kph.rsp``
  (all checks included). Baseline: the independent rpc3-file package reading the same
  file (progress bar off).
* ``HDF5 record write`` / ``read``: a 1-million-sample record (chunked, gzip, checksums).
  Baseline: ``numpy.save`` / ``numpy.load`` of the same channels (uncompressed, no checks).
* ``project save``: a project with ten 100k-sample records, atomic. Baseline: the same
  records written with plain h5py (no compression, not atomic).

Run with ``.venv/bin/python -m benchmarks io``.
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np

from benchmarks.common import Result, best_time

REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference" / "rpc3"


def _record(n: int):
    from hrt_gui.record import Record

    t = np.arange(n) / 1e5
    return Record(t, np.sin(t * 50), t * 4.0, 1e4 * np.cos(t * 300), velocity_m_s=np.full(n, 4.0))


def bench_rpc3_read() -> list[Result]:
    """Our RPC III reader against rpc3-file on the real reference file."""
    path = REFERENCE / "acc_belgium_road_half_20kph.rsp"
    if not path.is_file():
        return []
    from hrt_gui.io.rpc3 import read_rpc3

    ours = best_time(lambda: read_rpc3(path))
    baseline = None
    try:
        import rpc3.rpc3 as package

        package.progressbar = False
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            baseline = best_time(lambda: package.read(str(path)))
    except ImportError:
        pass
    return [Result("RPC III read 76,800 x 6", ours * 1e3, "ms", "rpc3-file read",
                   None if baseline is None else baseline * 1e3)]  # fmt: skip


def bench_hdf5_record() -> list[Result]:
    """HDF5 record write and read of 1M samples against numpy.save/load."""
    from hrt_gui.io.hdf5 import read_record_h5, write_record_h5

    record = _record(1_000_000)
    with tempfile.TemporaryDirectory() as folder:
        h5 = Path(folder) / "r.h5"
        npy = Path(folder) / "r.npy"
        stacked = np.stack(list(record.channels().values()))
        write = best_time(lambda: write_record_h5(h5, record), repeat=3)
        read = best_time(lambda: read_record_h5(h5), repeat=3)
        np_write = best_time(lambda: np.save(npy, stacked), repeat=3)
        np_read = best_time(lambda: np.load(npy), repeat=3)
        size = h5.stat().st_size / npy.stat().st_size
    return [
        Result("HDF5 record write 1M x 5", write * 1e3, "ms", "numpy.save", np_write * 1e3,
               note=f"file {size:.2f} x the .npy size"),
        Result("HDF5 record read 1M x 5", read * 1e3, "ms", "numpy.load", np_read * 1e3),
    ]  # fmt: skip


def bench_project_save() -> list[Result]:
    """Atomic compressed project save against plain h5py writes."""
    import h5py

    from hrt_gui.io.project import Project, save_project

    records = {f"r{i}": ("test", _record(100_000)) for i in range(10)}
    project = Project(records=records)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "p.h5"
        ours = best_time(lambda: save_project(path, project), repeat=3)

        def plain() -> None:
            with h5py.File(Path(folder) / "plain.h5", "w") as handle:
                for name, (_, rec) in records.items():
                    group = handle.create_group(name)
                    for key, values in rec.channels().items():
                        group[key] = values

        baseline = best_time(plain, repeat=3)
    return [Result("project save 10 x 100k", ours * 1e3, "ms", "plain h5py", baseline * 1e3)]


BENCHMARKS = [bench_rpc3_read, bench_hdf5_record, bench_project_save]
