"""Reports an operator can hand on: machine, identified model, shots and their curves.

:func:`build_report` collects the content once from a project;
:func:`render_html` and :func:`csv_files` present it, :func:`write_report` writes it.
Qt-free: the ``hrt report`` command and the application's File → Export report use
the same code.
"""

from hrt_gui.report.content import ReportContent, build_report
from hrt_gui.report.render import csv_files, render_html, write_report

__all__ = ["ReportContent", "build_report", "csv_files", "render_html", "write_report"]
