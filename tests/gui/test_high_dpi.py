"""The tables at a device pixel ratio of 1.5 (a 2880 × 1620 laptop screen at 150 %).

Qt's scale factor is fixed when the application starts, so the window is built in a new
process with ``QT_SCALE_FACTOR=1.5``. At 1366 × 768 and 1920 × 1080 logical pixels every
table of every panel must show each column at least as wide as its header's lines and
the iteration panel's run table every column without horizontal scrolling: sizes in the
layout code that were fixed in device pixels would break there.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]

PROBE = r"""
import json, sys
from types import SimpleNamespace
from PySide6.QtWidgets import QApplication, QTableWidget
app = QApplication([])
from hrt_gui.gui.demo import build_demo
from hrt_gui.gui.main_window import MainWindow

win = MainWindow()
win.ask_before_close = False
win.show()
win.load_demo(build_demo())
win.panels.build_all()
runs = [
    SimpleNamespace(index=i, method="initial" if i == 0 else "model-based", record=object(),
                    e_max_m_s=1.6 * (2 / 3) ** i, e_mean_m_s=0.8 * (2 / 3) ** i,
                    e_max_to_fracture_m_s=1.5 * (2 / 3) ** i,
                    e_mean_to_fracture_m_s=0.7 * (2 / 3) ** i,
                    settings={"forecast_e_max_test_m_s": 1.2 * (2 / 3) ** i})
    for i in range(6)
]
out = {"ratio": win.devicePixelRatioF(), "sizes": {}}
for size in ((1366, 768), (1920, 1080)):
    win.resize(*size)
    panel = win.panels["iteration"]
    win.tabs.setCurrentWidget(panel)
    panel.table.show_runs(runs)
    for _ in range(5):
        app.processEvents()
    narrow, checked = [], 0
    for table in win.findChildren(QTableWidget):
        metrics = table.horizontalHeader().fontMetrics()
        for col in range(table.columnCount()):
            item = table.horizontalHeaderItem(col)
            if item is None or table.isColumnHidden(col) or not table.isVisible():
                continue
            checked += 1
            need = max(metrics.horizontalAdvance(t) for t in item.text().split("\n"))
            if table.columnWidth(col) < need:
                narrow.append(f"{table.objectName() or type(table).__name__}:{item.text()!r}")
    run_table = panel.table
    out["sizes"][f"{size[0]}x{size[1]}"] = {
        "narrow": narrow,
        "columns_checked": checked,
        "run_table_fits": run_table.horizontalHeader().length() <= run_table.viewport().width(),
        "window": [win.width(), win.height()],
    }
print(json.dumps(out))
win.cancel_all()
from PySide6.QtCore import QThreadPool
QThreadPool.globalInstance().waitForDone(20000)
"""


@pytest.mark.skipif(sys.platform == "win32", reason="offscreen platform plugin")
def test_tables_fit_their_content_at_a_scale_of_one_and_a_half(tmp_path) -> None:
    env = {
        **os.environ,
        "QT_QPA_PLATFORM": "offscreen",
        "QT_SCALE_FACTOR": "1.5",
        "PYTHONPATH": str(REPO_ROOT),
        "XDG_CONFIG_HOME": str(tmp_path / "config"),
        "XDG_DATA_HOME": str(tmp_path / "data"),
        "XDG_STATE_HOME": str(tmp_path / "state"),
    }
    done = subprocess.run(
        [sys.executable, "-c", PROBE],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["ratio"] == pytest.approx(1.5)
    for size, found in result["sizes"].items():
        # The run table, the shot log and the parameter tables are in view at least.
        assert found["columns_checked"] >= 15, found
        assert found["narrow"] == [], f"{size}: columns narrower than their header"
        assert found["run_table_fits"], f"{size}: the run table scrolls sideways"
