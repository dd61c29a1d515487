"""Help → User guide: which file to open, and rendering the guide to HTML at build time.

A bundle (PyInstaller, ``sys.frozen``) carries ``docs/user-guide.html`` rendered from
``docs/user-guide.md`` when the bundle was built (``packaging/hrt-gui.spec`` runs
``python -m hrt_gui.gui.help docs/user-guide.md OUT.html``), so the desktop's browser shows
formatted text and images. From a source tree the Markdown next to the package is opened, as
it is always current there. Rendering uses Qt's own Markdown reader
(:meth:`QTextDocument.setMarkdown`), so no runtime dependency is added.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

from PySide6.QtCore import QUrl
from PySide6.QtGui import QDesktopServices, QTextDocument

GUIDE_NAME = "user-guide"
GUIDE_TITLE = "hrt-gui user guide"

# Qt's HTML writer gives images their natural size; on a narrow window the
# screenshots would need horizontal scrolling.
_STYLE = (
    "<style>body { max-width: 60em; margin: 1em auto; padding: 0 1em; }"
    " img { max-width: 100%; height: auto; }</style>"
)


def docs_dir() -> Path:
    """The ``docs/`` folder: next to the package in a checkout, inside a bundle's data folder.

    In a PyInstaller bundle the package lives in ``_internal/hrt_gui`` and the spec puts the
    guide in ``_internal/docs``, so both cases are two levels above this file.
    """
    return Path(__file__).resolve().parents[2] / "docs"


def user_guide_path(folder: Path | None = None, frozen: bool | None = None) -> Path:
    """The guide file that Help → User guide opens.

    Parameters
    ----------
    folder
        The ``docs/`` folder to look in (default :func:`docs_dir`).
    frozen
        Whether this runs from a bundle (default ``sys.frozen``).

    Returns
    -------
    Path
        ``user-guide.html`` in a bundle when it is there, else ``user-guide.md``.
    """
    folder = docs_dir() if folder is None else folder
    frozen = bool(getattr(sys, "frozen", False)) if frozen is None else frozen
    html = folder / f"{GUIDE_NAME}.html"
    if frozen and html.is_file():
        return html
    return folder / f"{GUIDE_NAME}.md"


@contextlib.contextmanager
def system_environment(frozen: bool | None = None) -> Iterator[None]:
    """The library search path of the desktop, not of the bundle, while starting a program.

    A PyInstaller bundle's bootloader puts its own folder first on ``LD_LIBRARY_PATH`` (the
    previous value is kept in ``LD_LIBRARY_PATH_ORIG``); a browser started through
    ``xdg-open`` would inherit it and load the bundle's copies of glib or libstdc++.
    """
    frozen = bool(getattr(sys, "frozen", False)) if frozen is None else frozen
    saved = os.environ.get("LD_LIBRARY_PATH")
    if frozen and saved is not None:
        original = os.environ.get("LD_LIBRARY_PATH_ORIG")
        if original is None:
            del os.environ["LD_LIBRARY_PATH"]
        else:
            os.environ["LD_LIBRARY_PATH"] = original
    try:
        yield
    finally:
        if saved is not None:
            os.environ["LD_LIBRARY_PATH"] = saved


def open_user_guide() -> bool:
    """Open the user guide with the desktop's default application.

    Returns
    -------
    bool
        What :meth:`QDesktopServices.openUrl` reports (False when nothing could open it).
    """
    with system_environment():
        return QDesktopServices.openUrl(QUrl.fromLocalFile(str(user_guide_path())))


def markdown_to_html(markdown: str, title: str = GUIDE_TITLE) -> str:
    """Render Markdown (GitHub dialect) to a standalone HTML page with Qt's reader.

    Image links stay as written, so relative ``images/...`` paths resolve when the HTML is
    placed where the Markdown was.
    """
    document = QTextDocument()
    document.setMarkdown(markdown, QTextDocument.MarkdownFeature.MarkdownDialectGitHub)
    document.setMetaInformation(QTextDocument.MetaInformation.DocumentTitle, title)
    html = document.toHtml()
    # Qt writes its widget font (9 pt) on <body>, which a browser would show tiny.
    html = re.sub(r"<body[^>]*>", "<body>", html, count=1)
    return html.replace("</head>", f"{_STYLE}</head>", 1)


def render_user_guide(source: Path, target: Path) -> Path:
    """Write ``source`` (Markdown) as HTML to ``target``, atomically.

    Raises
    ------
    hrt_gui.errors.InputError
        When ``source`` cannot be read.
    """
    from hrt_gui.errors import InputError

    try:
        markdown = source.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"{source}: cannot read the user guide ({exc.strerror})") from exc
    html = markdown_to_html(markdown)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(target.name + ".tmp")
    tmp.write_text(html, encoding="utf-8")
    tmp.replace(target)
    return target


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m hrt_gui.gui.help SOURCE.md TARGET.html`` (used by the bundle's build)."""
    from PySide6.QtGui import QGuiApplication

    from hrt_gui.errors import InputError

    parser = argparse.ArgumentParser(
        prog="python -m hrt_gui.gui.help", description="render the user guide to HTML"
    )
    parser.add_argument("source", type=Path, help="Markdown file")
    parser.add_argument("target", type=Path, help="HTML file to write")
    args = parser.parse_args(argv)
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")  # a build machine has no display
    app = QGuiApplication.instance() or QGuiApplication([parser.prog])
    try:
        render_user_guide(args.source, args.target)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        del app
    print(args.target)
    return 0


if __name__ == "__main__":
    sys.exit(main())
