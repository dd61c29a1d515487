"""The record import dialog: preview, mapping, units and import profiles, for every format.

A controller's export rarely matches the project's own form. The dialog shows the first
rows of the file and the mapping it detects, and lets the user correct every choice,
the same way for every format (:func:`hrt_gui.io.import_options.preview_file`):

* **CSV**: the rows as :func:`hrt_gui.io.csv_import.preview` splits them; delimiter,
  decimal mark, encoding, skipped banner lines and the units row can be chosen.
* **RPC III**: the channels as columns, named and with units as the header's
  ``DESC.CHAN_n`` / ``UNITS.CHAN_n`` state them; time from ``DELTA_T``.
* **TDMS**: the *group* to import, its channels as columns with their
  ``unit_string``; time from a time channel or the waveform increment.
* **HDF5**: for a project file the *record* to import; its channels (SI) as columns.

For every format: the sample rate, and per record channel the file's column, its unit
(converted to SI, ``kN`` → N, ``mm`` → m) and a sign flip (:mod:`hrt_gui.io.mapping`).
Every change re-previews at once. *Save as profile* stores the options under a name in
the same store the CLI reads (:class:`hrt_gui.io.import_options.ProfileStore`,
``hrt ... --import-profile NAME``), with the file's names row, so the next file from
the same controller opens with its profile chosen: one click on *Import*.

The dialog computes nothing itself: :meth:`ImportDialog.options` is the
:class:`~hrt_gui.io.import_options.ImportOptions` the main window's import reads the
file with (:func:`hrt_gui.io.import_options.read_imported`).
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QSignalBlocker
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFormLayout,
    QGridLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QPushButton,
    QSpinBox,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from hrt_gui.errors import InputError
from hrt_gui.io.channel_preview import (
    CHANNEL_FILE_SUFFIXES,
    FileChoices,
    file_choices,
    format_name,
)
from hrt_gui.io.csv_import import CsvImportOptions, CsvTable
from hrt_gui.io.import_options import (
    ImportOptions,
    ImportProfile,
    ProfileStore,
    preview_file,
)
from hrt_gui.io.mapping import CHANNEL_UNITS

#: Channels offered for mapping, in the order the dialog lists them.
CHANNELS = tuple(CHANNEL_UNITS)
NO_COLUMN = "(none)"
AUTO_PROFILE = "(detect automatically)"
ENCODINGS = ("utf-8", "latin-1", "cp1252", "utf-16")
PREVIEW_ROWS = 20
_DELIMITERS = (("detect", None), ("semicolon ;", ";"), ("comma ,", ","), ("tab", "\t"))
_DECIMALS = (("detect", None), ("point .", "."), ("comma ,", ","))
_UNITS_ROW = (("detect", None), ("yes", True), ("no", False))


def _combo(items: tuple[tuple[str, object], ...]) -> QComboBox:
    box = QComboBox()
    for text, value in items:
        box.addItem(text, value)
    return box


def _select_data(box: QComboBox, value: object) -> None:
    index = box.findData(value)
    box.setCurrentIndex(max(index, 0))


class ChannelRow:
    """The widgets of one record channel: file column, unit and sign flip."""

    def __init__(self, channel: str) -> None:
        self.channel = channel
        self.column = QComboBox()
        self.column.setToolTip(f"the file's column holding {channel}")
        self.unit = QLineEdit()
        self.unit.setPlaceholderText(CHANNEL_UNITS[channel])
        self.unit.setToolTip(
            f"unit of the column as the file states it (converted to {CHANNEL_UNITS[channel]});"
            " empty: already SI"
        )
        self.flip = QCheckBox("flip sign")
        self.flip.setEnabled(channel != "time_s")


class ImportDialog(QDialog):
    """Preview a record file and choose how to import it (module docstring).

    Parameters
    ----------
    path
        The file to import.
    store
        Where profiles are read from and saved to (default: the user's file).
    profile
        Profile to start from; default: the one made from a file with the same names
        row, else auto-detection.
    """

    def __init__(
        self,
        path: Path,
        store: ProfileStore | None = None,
        profile: str | None = None,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self.path = Path(path)
        self.store = store or ProfileStore()
        self.table: CsvTable | None = None
        self.problems: list[str] = []
        self.format = format_name(self.path)
        try:
            self.choices = file_choices(self.path)
        except InputError as exc:
            self.choices = FileChoices()
            self.problems = [exc.reason]
        # Choices made by hand or by a profile; the rest is detected per file.
        self._mapping: dict[str, str] = {}
        self._unit_override: dict[str, str] = {}
        self.setWindowTitle(f"Import {self.path.name}")
        self.resize(900, 640)
        self._build()
        if profile is None:
            try:
                found = self.store.match(self.path)
            except InputError:
                found = None
            profile = None if found is None else found.name
        if profile is not None:
            _select_text(self.profile_box, profile)
            self.apply_profile(profile)
        else:
            self.refresh()

    # -- layout ------------------------------------------------------------------------------
    def _build(self) -> None:
        layout = QVBoxLayout(self)
        top = QHBoxLayout()
        top.addWidget(QLabel("Profile:"))
        self.profile_box = QComboBox()
        self._fill_profiles()
        self.profile_box.activated.connect(lambda _: self.apply_profile(self._profile_name()))
        top.addWidget(self.profile_box, 1)
        layout.addLayout(top)

        file_group = QGroupBox(f"File layout ({self.format})")
        form = QFormLayout(file_group)
        # The record inside the file: a TDMS group or a record of an HDF5 project.
        self.source_box = QComboBox()
        self.source_box.addItems(self.choices.names)
        self.source_box.setToolTip(
            "the TDMS group whose channels are the record"
            if self.choices.kind == "group"
            else "the record of the project file to import"
        )
        if self.choices.kind:
            form.addRow(self.choices.kind.capitalize(), self.source_box)
        else:
            self.source_box.hide()
        self.delimiter = _combo(_DELIMITERS)
        self.decimal = _combo(_DECIMALS)
        self.encoding = QComboBox()
        self.encoding.setEditable(True)
        self.encoding.addItems(ENCODINGS)
        self.skip_rows = QSpinBox()
        self.skip_rows.setRange(0, 10_000)
        self.skip_rows.setToolTip("banner lines before the names row")
        self.units_row = _combo(_UNITS_ROW)
        self.sample_rate = QDoubleSpinBox()
        self.sample_rate.setRange(0.0, 1e8)
        self.sample_rate.setDecimals(1)
        self.sample_rate.setSuffix(" Hz")
        # RPC III, TDMS and HDF5 files name their channels and sample interval: the
        # CSV layout choices are moot there (disabled and hidden).
        is_channel_file = self.path.suffix.lower() in CHANNEL_FILE_SUFFIXES
        self.sample_rate.setSpecialValueText(
            "from the file" if is_channel_file else "from the time column"
        )
        csv_widgets = (self.delimiter, self.decimal, self.encoding, self.skip_rows, self.units_row)
        for widget in csv_widgets:
            widget.setEnabled(not is_channel_file)
        for label, widget in (
            ("Delimiter", self.delimiter),
            ("Decimal mark", self.decimal),
            ("Encoding", self.encoding),
            ("Skip rows", self.skip_rows),
            ("Units row", self.units_row),
            ("Sample rate", self.sample_rate),
        ):
            form.addRow(label, widget)
        for widget in csv_widgets:
            form.setRowVisible(widget, not is_channel_file)

        channel_group = QGroupBox("Channels")
        grid = QGridLayout(channel_group)
        for col, text in enumerate(("channel", "column", "unit in the file", "")):
            grid.addWidget(QLabel(f"<b>{text}</b>"), 0, col)
        self.rows: dict[str, ChannelRow] = {}
        for i, channel in enumerate(CHANNELS, 1):
            row = ChannelRow(channel)
            self.rows[channel] = row
            grid.addWidget(QLabel(channel), i, 0)
            grid.addWidget(row.column, i, 1)
            grid.addWidget(row.unit, i, 2)
            grid.addWidget(row.flip, i, 3)
        options_row = QHBoxLayout()
        options_row.addWidget(file_group)
        options_row.addWidget(channel_group, 1)
        layout.addLayout(options_row)

        self.preview_table = QTableWidget(0, 0)
        self.preview_table.setEditTriggers(QTableWidget.EditTrigger.NoEditTriggers)
        layout.addWidget(self.preview_table, 1)
        self.problem_label = QLabel()
        self.problem_label.setWordWrap(True)
        layout.addWidget(self.problem_label)

        save_row = QHBoxLayout()
        self.profile_name = QLineEdit()
        self.profile_name.setPlaceholderText("profile name, e.g. the controller")
        self.save_button = QPushButton("Save as profile")
        self.save_button.clicked.connect(self.save_profile)
        self.in_project = QCheckBox("also in the project")
        self.in_project.setToolTip("keep the profile in the project file as well")
        save_row.addWidget(self.profile_name, 1)
        save_row.addWidget(self.in_project)
        save_row.addWidget(self.save_button)
        layout.addLayout(save_row)

        self.buttons = QDialogButtonBox(
            QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel
        )
        self.buttons.button(QDialogButtonBox.StandardButton.Ok).setText("Import")
        self.buttons.accepted.connect(self.accept)
        self.buttons.rejected.connect(self.reject)
        layout.addWidget(self.buttons)

        for box in (self.delimiter, self.decimal, self.units_row):
            box.currentIndexChanged.connect(self.refresh)
        self.encoding.currentTextChanged.connect(self.refresh)
        self.source_box.currentIndexChanged.connect(self.refresh)
        self.skip_rows.valueChanged.connect(self.refresh)
        self.sample_rate.valueChanged.connect(self.refresh)
        for channel, row in self.rows.items():
            row.column.currentIndexChanged.connect(self._column_changed)
            row.unit.textEdited.connect(lambda text, c=channel: self._unit_edited(c, text))
            row.flip.toggled.connect(self._show_headers)

    def _fill_profiles(self) -> None:
        with QSignalBlocker(self.profile_box):
            current = self.profile_box.currentText()
            self.profile_box.clear()
            self.profile_box.addItem(AUTO_PROFILE)
            try:
                self.profile_box.addItems(self.store.names())
            except InputError as exc:
                self.problems = [str(exc)]
            _select_text(self.profile_box, current or AUTO_PROFILE)

    def _profile_name(self) -> str | None:
        text = self.profile_box.currentText()
        return None if text == AUTO_PROFILE else text

    # -- options <-> widgets -------------------------------------------------------------------
    def layout_options(self) -> CsvImportOptions:
        """The file-layout part of the options (no mapping), as the widgets say."""
        rate = self.sample_rate.value()
        return CsvImportOptions(
            delimiter=self.delimiter.currentData(),
            decimal=self.decimal.currentData(),
            skip_rows=self.skip_rows.value(),
            units_row=self.units_row.currentData(),
            encoding=self.encoding.currentText().strip() or "utf-8",
            sample_rate_Hz=rate if rate > 0 else None,
        )

    def options(self) -> ImportOptions:
        """The import options the widgets describe (mapping by column name)."""
        csv = self.layout_options()
        columns: dict[str, str | int] = {}
        units: dict[str, str] = {}
        detected = dict(zip(self._names(), self._units(), strict=True))
        for channel, row in self.rows.items():
            name = row.column.currentText()
            if name == NO_COLUMN or not name:
                continue
            columns[channel] = name
            unit = self._unit_override.get(name, detected.get(name, "")).strip()
            if unit != detected.get(name, ""):
                units[name] = unit
        csv.columns = columns
        csv.units = units
        csv.flip = tuple(c for c, row in self.rows.items() if row.flip.isChecked())
        return ImportOptions(csv, *self._source())

    def _source(self) -> tuple[str | None, str | None]:
        """(TDMS group, HDF5 record name) chosen in the dialog."""
        name = self.source_box.currentText() or None
        if self.choices.kind == "group":
            return name, None
        if self.choices.kind == "record":
            return None, name
        return None, None

    def set_options(self, options: ImportOptions) -> None:
        """Show ``options`` in the widgets (then re-preview)."""
        csv = options.csv
        blockers = [QSignalBlocker(w) for w in self._option_widgets()]
        _select_data(self.delimiter, csv.delimiter)
        _select_data(self.decimal, csv.decimal)
        _select_data(self.units_row, csv.units_row)
        self.encoding.setCurrentText(csv.encoding)
        self.skip_rows.setValue(csv.skip_rows)
        self.sample_rate.setValue(csv.sample_rate_Hz or 0.0)
        for channel, row in self.rows.items():
            row.flip.setChecked(channel in csv.flip)
        source = options.group if self.choices.kind == "group" else options.record_name
        if source is not None:
            _select_text(self.source_box, source)
        del blockers
        self._mapping = {k: str(v) for k, v in csv.columns.items()}
        self._unit_override = dict(csv.units)
        self.refresh()

    def _option_widgets(self) -> list[QWidget]:
        widgets: list[QWidget] = [
            self.source_box,
            self.delimiter,
            self.decimal,
            self.units_row,
            self.encoding,
            self.skip_rows,
            self.sample_rate,
        ]
        for row in self.rows.values():
            widgets += [row.column, row.unit, row.flip]
        return widgets

    def apply_profile(self, name: str | None) -> None:
        """Start from the named profile (``None``: auto-detection)."""
        if name is None:
            self.set_options(ImportOptions())
            return
        try:
            profile = self.store.get(name)
        except InputError as exc:
            self.problems = [str(exc)]
            self._show_problems()
            return
        self.profile_name.setText(name)
        self.set_options(profile.options)

    # -- preview -----------------------------------------------------------------------------
    def _names(self) -> list[str]:
        return list(self.table.names) if self.table is not None else []

    def _units(self) -> list[str]:
        return list(self.table.units) if self.table is not None else []

    def _column_changed(self) -> None:
        # A column chosen by hand: remember it and show that column's unit.
        for channel, row in self.rows.items():
            name = row.column.currentText()
            if name == NO_COLUMN:
                self._mapping.pop(channel, None)
            elif name:
                self._mapping[channel] = name
        self.refresh()

    def _unit_edited(self, channel: str, text: str) -> None:
        name = self.rows[channel].column.currentText()
        if name != NO_COLUMN:
            self._unit_override[name] = text.strip()
        self._show_problems()

    def refresh(self) -> None:
        """Re-preview the file with the current options (called on every change)."""
        self.problems = []
        layout = self.layout_options() if self._valid_layout() else None
        if layout is None:
            self.table = None
        else:
            layout.columns = dict(self._mapping)
            try:
                options = ImportOptions(layout, *self._source())
                self.table = preview_file(self.path, options, PREVIEW_ROWS)
            except InputError as exc:
                self.table = None
                self.problems = [exc.reason]
        if self.table is not None:
            # A chosen column this file lacks counts as unmapped (auto-detection fills in).
            names = set(self.table.names)
            self.table.mapping = {k: v for k, v in self.table.mapping.items() if v in names}
            self.problems = [p for p in self.table.problems if "no column mapped" not in p]
            self.problems += [
                f"no column mapped to {c}"
                for c in ("drive_V", "position_m", "force_N")
                if c not in self.table.mapping
            ]
        self._show_table()
        self._show_mapping()
        self._show_problems()

    def _valid_layout(self) -> bool:
        try:
            self.layout_options()
        except InputError as exc:
            self.problems = [exc.reason]
            return False
        return True

    def _show_table(self) -> None:
        table = self.preview_table
        if self.table is None:
            table.setRowCount(0)
            table.setColumnCount(0)
            return
        names = self._names()
        table.setColumnCount(len(names))
        self._show_headers()
        rows = self.table.rows
        table.setRowCount(len(rows))
        for r, cells in enumerate(rows):
            for c, cell in enumerate(cells[: len(names)]):
                table.setItem(r, c, QTableWidgetItem(cell))
        table.resizeColumnsToContents()

    def _show_headers(self, *_: object) -> None:
        # Each column says which channel it becomes, and whether its sign is flipped.
        if self.table is None:
            return
        channel_of = {v: k for k, v in self.table.mapping.items()}
        labels = []
        for name, unit in zip(self._names(), self._units(), strict=True):
            label = f"{name}\n[{unit}]" if unit and f"[{unit}]" not in name else name
            channel = channel_of.get(name)
            if channel is None:
                label += "\n(not imported)"
            else:
                flipped = self.rows[channel].flip.isChecked()
                label += f"\n→ {'−' if flipped else ''}{channel}"
            labels.append(label)
        self.preview_table.setHorizontalHeaderLabels(labels)

    def _show_mapping(self) -> None:
        names = self._names()
        detected = dict(zip(names, self._units(), strict=True))
        mapping = dict(self.table.mapping) if self.table is not None else {}
        units = self._unit_override
        for channel, row in self.rows.items():
            with QSignalBlocker(row.column), QSignalBlocker(row.unit):
                row.column.clear()
                row.column.addItems([NO_COLUMN, *names])
                chosen = mapping.get(channel, NO_COLUMN)
                _select_text(row.column, chosen if chosen in names else NO_COLUMN)
                name = row.column.currentText()
                row.unit.setText(
                    "" if name == NO_COLUMN else units.get(name, detected.get(name, ""))
                )

    def _show_problems(self, *_: object) -> None:
        ok = self.table is not None and not self.problems
        if ok:
            try:
                self._check_units()
            except InputError as exc:
                self.problem_label.setText(f"<b>Cannot import yet:</b> {exc.reason}")
                self.buttons.button(QDialogButtonBox.StandardButton.Ok).setEnabled(False)
                return
        if ok and not self.table.delimiter:
            meta = self.table.metadata
            which = meta.get("group") or meta.get("record")
            which = f" ({self.choices.kind} {which!r})" if which and self.choices.kind else ""
            rate = meta.get("sample_rate_Hz")
            rate_text = f" at {rate} Hz" if rate else ", time from its time channel"
            article = "an" if self.format in ("HDF5", "RPC III") else "a"
            self.problem_label.setText(
                f"{len(self.table.rows)} rows shown; channels of {article} {self.format} file"
                f"{which}{rate_text}"
            )
        elif ok:
            self.problem_label.setText(
                f"{len(self.table.rows)} rows shown; delimiter {self.table.delimiter!r},"
                f" decimal {self.table.decimal!r}"
            )
        else:
            self.problem_label.setText("<b>Cannot import yet:</b> " + "; ".join(self.problems))
        self.buttons.button(QDialogButtonBox.StandardButton.Ok).setEnabled(ok)

    def _check_units(self) -> None:
        from hrt_gui.io.mapping import si_factor

        for channel, row in self.rows.items():
            if row.column.currentText() != NO_COLUMN:
                si_factor(row.unit.text(), channel, where=f"column for {channel}")

    @property
    def can_import(self) -> bool:
        """Whether the preview found nothing in the way of importing."""
        return self.buttons.button(QDialogButtonBox.StandardButton.Ok).isEnabled()

    # -- profiles ----------------------------------------------------------------------------
    def save_profile(self) -> ImportProfile | None:
        """Store the current options under the name typed (replacing one of that name)."""
        name = self.profile_name.text().strip()
        if not name:
            self.problems = ["type a profile name first"]
            self._show_problems()
            return None
        profile = ImportProfile(name, self.options(), tuple(self._names()))
        try:
            self.store.save(profile)
            if self.in_project.isChecked():
                self.store.save(profile, project=True)
        except InputError as exc:
            self.problems = [str(exc)]
            self._show_problems()
            return None
        self._fill_profiles()
        _select_text(self.profile_box, name)
        self.problem_label.setText(f"profile {name!r} saved to {self.store.path}")
        return profile


def _select_text(box: QComboBox, text: str) -> None:
    index = box.findText(text)
    if index >= 0:
        box.setCurrentIndex(index)
