"""Light and dark appearance following the system palette.

Qt 6 follows the desktop's colour scheme for its own widgets; pyqtgraph draws with its
own colours, so they are taken from the palette at start and again whenever the system
switches between light and dark.
"""

from __future__ import annotations

import pyqtgraph as pg
from PySide6.QtGui import QGuiApplication, QPalette
from PySide6.QtWidgets import QApplication


def plot_colours(palette: QPalette) -> tuple[object, object]:
    """(background, foreground) for plots from a palette."""
    return palette.color(QPalette.ColorRole.Base), palette.color(QPalette.ColorRole.Text)


def is_dark(palette: QPalette) -> bool:
    """Whether the palette is a dark one (window darker than its text)."""
    return (
        palette.color(QPalette.ColorRole.Window).lightness()
        < palette.color(QPalette.ColorRole.WindowText).lightness()
    )


def apply_theme(app: QApplication) -> None:
    """Set pyqtgraph's colours from the palette and follow later scheme changes."""
    background, foreground = plot_colours(app.palette())
    pg.setConfigOptions(background=background, foreground=foreground, antialias=False)
    hints = QGuiApplication.styleHints()
    signal = getattr(hints, "colorSchemeChanged", None)
    if signal is not None and not getattr(app, "_hrt_theme_connected", False):
        signal.connect(lambda _scheme: _refresh(app))
        app._hrt_theme_connected = True  # type: ignore[attr-defined]


def _refresh(app: QApplication) -> None:
    background, foreground = plot_colours(app.palette())
    pg.setConfigOptions(background=background, foreground=foreground)
    for widget in app.allWidgets():
        if isinstance(widget, pg.GraphicsView):
            widget.setBackground(background)
