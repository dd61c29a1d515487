"""Build a reduced ICU data library for the bundle: what Qt Core uses of ICU, without the rest.

PySide6's Qt Core links ICU (``libicuuc``, ``libicui18n``), and ICU's data library
``libicudata.so.NN`` holds one ICU data package of 32 MB (the symbol ``icudtNN_dat``). Qt Core
imports from ICU only collation (``ucol_*``: ``QCollator``, locale-aware comparison, file
dialogs' sorting), calendars and time-zone names (``ucal_*``: ``QTimeZone::displayName``),
codecs (``ucnv_*``: ``QStringConverter`` beyond UTF-8/16/32 and Latin-1) and case mapping
(``u_strToUpper``/``u_strToLower``) — checked with ``nm -D --undefined-only libQt6Core.so.6``;
nothing else in the bundle links ICU. So the data trees that only other ICU services read
are dropped (:data:`DROPPED_TREES`: break iteration, currency, language, region and unit
names, number spell-out, transliteration; and the character-name table), which halves the
library:

    python packaging/build_icu.py --out build/icu     # needs icupkg (icu-devtools) and cc
    HRT_AOT_DIR=build/aot HRT_ICU_DIR=build/icu pyinstaller ... packaging/hrt-gui.spec

``icupkg`` (ICU's own package tool) removes the items; the remaining package is assembled into
a shared library with the same soname and entry symbol (``.incbin``), so Qt's ICU libraries
load it unchanged. ``tests/packaging/test_icu_data.py`` checks that Qt Core collates,
case-maps, converts and names time zones the same with the reduced library as with the
original one.
"""

from __future__ import annotations

import argparse
import re
import shutil
import struct
import subprocess
import sys
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path

#: ICU data trees that no ICU function Qt Core calls reads.
DROPPED_TREES = ("brkitr", "curr", "lang", "rbnf", "region", "translit", "unit")
#: Single items of the same kind (``unames.icu``: ``u_charName``).
DROPPED_ITEMS = ("unames.icu",)

_SYMBOL = re.compile(r"^([0-9a-f]+) ([0-9a-f]+) R (icudt(\d+)_dat)$", re.MULTILINE)


class BuildError(RuntimeError):
    """A tool is missing or the ICU library is not what this script expects."""


def qt_icu_library() -> Path:
    """PySide6's ``libicudata.so.NN`` (the wheel's ``Qt/lib`` folder)."""
    import PySide6

    found = sorted((Path(PySide6.__file__).parent / "Qt" / "lib").glob("libicudata.so.*"))
    if not found:
        raise BuildError("PySide6 brings no libicudata.so.* (Qt without ICU): nothing to reduce")
    return found[0]


def dropped(items: Iterable[str]) -> list[str]:
    """The package items (``tree/name`` or ``name``) that the reduced data leaves out."""
    return [
        item
        for item in items
        if ("/" in item and item.split("/", 1)[0] in DROPPED_TREES) or item in DROPPED_ITEMS
    ]


def _file_offset(elf: bytes, address: int) -> int:
    """File offset of a virtual address, from the program headers of a 64-bit ELF file."""
    if elf[:6] != b"\x7fELF\x02\x01":
        raise BuildError("expected a little-endian 64-bit ELF library")
    (phoff,) = struct.unpack_from("<Q", elf, 0x20)
    phentsize, phnum = struct.unpack_from("<HH", elf, 0x36)
    for k in range(phnum):
        kind, _flags, offset, vaddr, _paddr, filesz = struct.unpack_from(
            "<IIQQQQ", elf, phoff + k * phentsize
        )
        if kind == 1 and vaddr <= address < vaddr + filesz:  # PT_LOAD
            return address - vaddr + offset
    raise BuildError(f"address {address:#x} is in no loaded segment")


def extract(library: Path) -> tuple[str, bytes]:
    """The ICU version (``"73"``) and data package that ``library`` exports."""
    symbols = subprocess.run(
        ["nm", "-D", "-S", "--defined-only", str(library)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    match = _SYMBOL.search(symbols)
    if match is None:
        raise BuildError(f"{library}: no icudtNN_dat symbol")
    address, size, version = int(match[1], 16), int(match[2], 16), match[4]
    elf = library.read_bytes()
    start = _file_offset(elf, address)
    package = elf[start : start + size]
    if package[2:4] != b"\xda\x27" or package[12:16] != b"CmnD":
        raise BuildError(f"{library}: icudt{version}_dat is not an ICU common data package")
    return version, package


def _tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise BuildError(f"{name} not found (install icu-devtools and a C compiler)")
    return path


def build(out: Path, library: Path | None = None) -> Path:
    """Write ``out/libicudata.so.NN`` with the reduced data; return its path."""
    library = library or qt_icu_library()
    icupkg, cc = _tool("icupkg"), _tool("cc")
    version, package = extract(library)
    out.mkdir(parents=True, exist_ok=True)
    name = f"icudt{version}l"  # the item prefix icupkg takes from the file name
    with tempfile.TemporaryDirectory() as scratch:
        work = Path(scratch)
        (work / "full").mkdir()
        (work / "full" / f"{name}.dat").write_bytes(package)
        listing = subprocess.run(
            [icupkg, "-l", str(work / "full" / f"{name}.dat")],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split()
        (work / "drop.txt").write_text("\n".join(dropped(listing)) + "\n", encoding="ascii")
        reduced = out / f"{name}.dat"
        subprocess.run(
            [
                icupkg,
                "-r",
                str(work / "drop.txt"),
                str(work / "full" / f"{name}.dat"),
                str(reduced),
            ],
            check=True,
        )
        assembly = work / "data.S"
        assembly.write_text(
            '\t.section .note.GNU-stack,"",%progbits\n'
            "\t.section .rodata\n\t.balign 16\n"
            f"\t.globl icudt{version}_dat\n\t.type icudt{version}_dat,%object\n"
            f'icudt{version}_dat:\n\t.incbin "{reduced}"\n'
            f"\t.size icudt{version}_dat, . - icudt{version}_dat\n",
            encoding="ascii",
        )
        target = out / library.name
        soname = [f"-Wl,-soname,{library.name}", "-Wl,-z,noexecstack"]
        link = [cc, "-shared", "-nostdlib", *soname, "-o", str(target), str(assembly)]
        subprocess.run(link, check=True)
    reduced.unlink()
    if extract(target)[1][:16] != package[:16]:
        raise BuildError(f"{target}: the rebuilt data package has another header")
    print(
        f"{target}: {target.stat().st_size / 1e6:.1f} MB "
        f"(from {library.stat().st_size / 1e6:.1f} MB; {len(dropped(listing))} of "
        f"{len(listing)} items left out: {', '.join(DROPPED_TREES + DROPPED_ITEMS)})"
    )
    return target


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="folder for libicudata.so.NN")
    parser.add_argument("--library", type=Path, help="ICU data library (default: PySide6's)")
    args = parser.parse_args(argv)
    try:
        build(args.out, args.library)
    except (BuildError, subprocess.CalledProcessError) as error:
        print(f"build_icu: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
