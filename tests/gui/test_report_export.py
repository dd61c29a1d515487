"""File → Export report… offers HTML and PDF and writes the format of the chosen type."""

from __future__ import annotations

import pytest
from PySide6.QtWidgets import QFileDialog

from hrt_gui.gui.main_window import REPORT_FILTERS
from tests.report.test_pdf import parse_pdf


def _export_action(window):
    menu = window.menuBar().actions()[0].menu()
    return next(a for a in menu.actions() if a.text() == "Export &report…")


@pytest.mark.parametrize(
    ("name", "chosen", "written"),
    [
        ("report.pdf", REPORT_FILTERS[0], "report.pdf"),  # the typed suffix wins
        ("report", REPORT_FILTERS[1], "report.pdf"),  # no suffix: the chosen type's
        ("report", REPORT_FILTERS[0], "report.html"),
    ],
)
def test_export_report_offers_pdf_and_writes_it(
    window, tmp_path, monkeypatch, name, chosen, written
) -> None:
    offered = []

    def ask(parent, title, folder, filters, *args, **kwargs):
        offered.append(filters)
        return str(tmp_path / name), chosen

    monkeypatch.setattr(QFileDialog, "getSaveFileName", staticmethod(ask))
    _export_action(window).trigger()
    assert "PDF report (*.pdf)" in offered[0] and "HTML report (*.html)" in offered[0]
    target = tmp_path / written
    assert target.is_file()
    if written.endswith(".pdf"):
        parsed = parse_pdf(target.read_bytes())
        assert "Machine (datasheet)" in "".join(parsed["text"])
    else:
        assert target.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
