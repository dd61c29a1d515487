"""The reduced ICU data library of ``packaging/build_icu.py``.

The reference is PySide6's own ICU data: Qt Core must collate, case-map, convert and name
time zones the same with the reduced library as with the original one. The comparison runs
when ICU's ``icupkg`` and a C compiler are there (Linux), as the bundle's build needs them.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _load() -> ModuleType:
    path = ROOT / "packaging" / "build_icu.py"
    spec = importlib.util.spec_from_file_location("_packaging_build_icu", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


build_icu = _load()


def test_dropped_items_are_whole_trees_qt_core_never_reads() -> None:
    items = [
        "root.res", "de.res", "supplementalData.res", "zoneinfo64.res", "metaZones.res",
        "cnvalias.icu", "ibm-943_P15A-2003.cnv", "unames.icu", "pool.res",
        "coll/root.res", "coll/de.res", "coll/ucadata.icu", "zone/de.res", "zone/pool.res",
        "brkitr/word.brk", "brkitr/cjdict.dict", "curr/de.res", "lang/de.res", "rbnf/de.res",
        "region/de.res", "translit/root.res", "unit/de.res", "unit/pool.res",
    ]  # fmt: skip
    assert build_icu.dropped(items) == [
        "unames.icu", "brkitr/word.brk", "brkitr/cjdict.dict", "curr/de.res", "lang/de.res",
        "rbnf/de.res", "region/de.res", "translit/root.res", "unit/de.res", "unit/pool.res",
    ]  # fmt: skip


#: What Qt Core does with ICU (the ucol_*, ucal_*, ucnv_* and u_strTo* functions it imports).
_PROBE = r"""
import functools
from PySide6.QtCore import (QCollator, QDateTime, QLocale, QStringConverter, QStringDecoder,
                            QStringEncoder, QTimeZone)
print([line.split()[-1] for line in open("/proc/self/maps") if "libicudata" in line][0])
words = ["zeta", "Äpfel", "apfel", "Zürich", "öl", "run10", "run9", "ångström", "été", "etre"]
for name in ("de_DE", "sv_SE", "en_US", "ja_JP", "tr_TR", "fr_FR"):
    collator = QCollator(QLocale(name))
    collator.setNumericMode(True)
    print(name, sorted(words, key=functools.cmp_to_key(collator.compare)))
    print(name, QLocale(name).toUpper("istanbul straße"), QLocale(name).toLower("İSTANBUL ΣΟΦΟΣ"))
codecs = QStringConverter.availableCodecs()
print(len(codecs), codecs)
for codec in ("Shift-JIS", "windows-1252", "GB18030", "EUC-KR", "Big5", "KOI8-R"):
    print(codec, QStringDecoder(codec).isValid(), QStringEncoder(codec).isValid())
zone = QTimeZone(b"Europe/Berlin")
summer = QDateTime.fromString("2026-07-01T12:00:00", "yyyy-MM-ddTHH:mm:ss")
for name in ("de_DE", "en_US", "ja_JP"):
    locale = QLocale(name)
    print(name, zone.displayName(summer, QTimeZone.LongName, locale),
          zone.displayName(QTimeZone.StandardTime, QTimeZone.ShortName, locale))
"""


def _probe(library_path: Path | None) -> list[str]:
    env = dict(os.environ)
    if library_path is not None:
        # Qt's ICU libraries find libicudata through RUNPATH, which LD_LIBRARY_PATH precedes.
        env["LD_LIBRARY_PATH"] = str(library_path)
    result = subprocess.run(
        [sys.executable, "-c", _PROBE],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        check=False,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout.splitlines()


@pytest.mark.skipif(
    not sys.platform.startswith("linux")
    or not all(shutil.which(tool) for tool in ("icupkg", "cc", "nm")),
    reason="needs Linux with ICU's icupkg, cc and nm (as the bundle's build does)",
)
def test_qt_core_behaves_the_same_with_the_reduced_data(tmp_path: Path) -> None:
    original = build_icu.qt_icu_library()
    reduced = build_icu.build(tmp_path)
    assert reduced.name == original.name
    assert reduced.stat().st_size < 0.6 * original.stat().st_size
    version, package = build_icu.extract(reduced)
    assert original.name.endswith(f".so.{version}") and package[12:16] == b"CmnD"

    full = _probe(None)
    small = _probe(tmp_path)
    assert Path(full[0]).resolve() == original.resolve()
    assert Path(small[0]).resolve() == reduced.resolve()
    assert small[1:] == full[1:]
    # The comparison means something only if ICU answered: collation that is not code-point
    # order, the Turkish dotted capital I, codecs beyond Qt's built-in UTF/Latin-1 ones.
    assert "de_DE ['ångström', 'apfel', 'Äpfel'" in full[1]
    assert any(line.startswith("tr_TR İSTANBUL STRASSE") for line in full)
    assert int(full[13].split()[0]) > 100
    assert full[20].startswith("de_DE Mitteleuropäische Sommerzeit")
