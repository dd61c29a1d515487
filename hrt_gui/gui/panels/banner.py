"""A one-line banner: an icon and a rich-text message on a coloured background.

The base of the iteration panel's banners (the check before the shot,
:class:`~hrt_gui.gui.panels.iteration_check.ShotCheckBanner`, and the drive ↔ record
check, :class:`~hrt_gui.gui.panels.iteration_consistency.DriveRecordBanner`). Fixed light
colours with dark text read the same on light and dark themes.
"""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QFrame, QHBoxLayout, QLabel, QStyle, QWidget


class Banner(QFrame):
    """An icon beside a word-wrapped rich-text message.

    Parameters
    ----------
    object_name
        The frame's object name (its style sheet selects it, not its children).
    tooltip
        What the banner is about.

    Attributes
    ----------
    icon_label, text_label
        The icon and the message.
    """

    def __init__(self, object_name: str, tooltip: str, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName(object_name)
        layout = QHBoxLayout(self)
        layout.setContentsMargins(6, 3, 6, 3)
        self.icon_label = QLabel()
        self.icon_label.setFixedSize(22, 22)
        self.text_label = QLabel()
        self.text_label.setWordWrap(True)
        self.text_label.setTextFormat(Qt.TextFormat.RichText)
        layout.addWidget(self.icon_label, 0, Qt.AlignmentFlag.AlignTop)
        layout.addWidget(self.text_label, 1)
        self.setToolTip(tooltip)

    def show_style(
        self, colours: tuple[str, str, str] | None, icon: QStyle.StandardPixmap | None = None
    ) -> None:
        """Colour the banner ``(background, text, border)`` (None: plain) and set its icon."""
        if icon is not None:
            self.icon_label.setPixmap(self.style().standardIcon(icon).pixmap(20, 20))
        if colours is None:
            self.setStyleSheet("")
            self.text_label.setStyleSheet("")
            return
        background, text, border = colours
        self.setStyleSheet(
            f"#{self.objectName()} {{ background: {background}; border: 1px solid {border};"
            " border-radius: 3px; }"
        )
        self.text_label.setStyleSheet(f"color: {text};")
