"""Reports an operator can hand on: machine, identified model, shots and their curves.

:func:`build_report` collects the content once from a project;
:func:`render_html`, :func:`render_pdf` and :func:`csv_files` present it (HTML and PDF
show the same blocks, :mod:`hrt_gui.report.document`), :func:`write_report` writes it
in the format its file name says. Qt-free: the ``hrt report`` command and the
application's File → Export report use the same code.
"""

from hrt_gui.report.content import ReportContent, build_report
from hrt_gui.report.pdf import render_pdf
from hrt_gui.report.render import csv_files, render_html, write_report

__all__ = [
    "ReportContent",
    "build_report",
    "csv_files",
    "render_html",
    "render_pdf",
    "write_report",
]
