"""The main window's tabs, each panel built when its tab is first shown.

A panel with its plots takes tens of milliseconds to build (pyqtgraph's plot items, most
of all the iteration panel's eight plots); built together they delayed the start window
by about half a second. :class:`TabPanels` gives each tab an empty placeholder and builds
the panel on the tab's first show, or when code asks for it (``panels[name]``, e.g. the
Run menu's "Run on virtual machine" or a test that drives a panel). The built panel
replaces its placeholder in the same tab, so ``tabs.currentWidget()`` is always the panel
of a shown tab. A panel built late reads everything from the session in its constructor
(records, settings, fits, the model): it shows the same state as one built at start-up.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping

from PySide6.QtCore import QSignalBlocker
from PySide6.QtWidgets import QTabWidget, QWidget

from hrt_gui.gui.panels.base import Panel


class TabPanels(Mapping[str, Panel]):
    """Panels by name; those of tabs are built on first show or first access.

    Parameters
    ----------
    tabs
        The tab widget the panels live in.
    fixed
        Panels built already that have no tab (the parameter dock's).

    Notes
    -----
    As a :class:`~collections.abc.Mapping`, iterating ``values()`` builds every panel;
    :meth:`built_panels` gives only those that exist.
    """

    def __init__(self, tabs: QTabWidget, fixed: Mapping[str, Panel] | None = None) -> None:
        self.tabs = tabs
        self._panels: dict[str, Panel] = dict(fixed or {})
        self._placeholders: dict[str, tuple[QWidget, str, Callable[[], Panel]]] = {}
        self._order = list(self._panels)  # the fixed panels, then the tabs in order
        tabs.currentChanged.connect(self._on_current_changed)

    def add(self, name: str, title: str, factory: Callable[[], Panel]) -> None:
        """Add a tab for the panel ``factory()`` builds on the tab's first show."""
        placeholder = QWidget()
        placeholder.setObjectName(f"{name}-placeholder")
        self._placeholders[name] = (placeholder, title, factory)
        self._order.append(name)
        self.tabs.addTab(placeholder, title)

    def is_built(self, name: str) -> bool:
        """Whether panel ``name`` exists (``KeyError`` for an unknown name)."""
        if name not in self._panels and name not in self._placeholders:
            raise KeyError(name)
        return name in self._panels

    def built_panels(self) -> list[Panel]:
        """The panels built so far (in tab order), without building the others."""
        return [self._panels[name] for name in self._order if name in self._panels]

    def build_all(self) -> None:
        """Build every panel (for code that walks the whole window's widgets)."""
        for name in list(self._placeholders):
            self._build(name)

    def build_current(self) -> None:
        """Build the panel of the current tab (the one about to be shown)."""
        self._on_current_changed(self.tabs.currentIndex())

    def __getitem__(self, name: str) -> Panel:
        if name not in self._panels:
            if name not in self._placeholders:
                raise KeyError(name)
            self._build(name)
        return self._panels[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._order)

    def __len__(self) -> int:
        return len(self._order)

    def _on_current_changed(self, index: int) -> None:
        widget = self.tabs.widget(index)
        for name, (placeholder, _title, _factory) in list(self._placeholders.items()):
            if placeholder is widget:
                self._build(name)
                return

    def _build(self, name: str) -> None:
        placeholder, title, factory = self._placeholders.pop(name)
        panel = factory()
        self._panels[name] = panel
        index = self.tabs.indexOf(placeholder)
        current = self.tabs.currentIndex() == index
        # Swapping the pages would make a neighbouring tab current for a moment (and build
        # it): the tab widget's signals are held while the panel takes the placeholder's
        # place.
        with QSignalBlocker(self.tabs):
            self.tabs.insertTab(index, panel, title)
            self.tabs.removeTab(index + 1)
            if current:
                self.tabs.setCurrentIndex(index)
        placeholder.deleteLater()
