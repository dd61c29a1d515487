"""Help → User guide: the HTML guide in a bundle, the Markdown in a checkout, and its rendering."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from PySide6.QtGui import QDesktopServices

from hrt_gui.errors import InputError
from hrt_gui.gui import help as guide
from hrt_gui.gui.main_window import MainWindow

REPO_DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_a_checkout_opens_the_markdown_next_to_the_package():
    assert guide.docs_dir() == REPO_DOCS
    assert guide.user_guide_path(frozen=False) == REPO_DOCS / "user-guide.md"
    assert guide.user_guide_path(frozen=False).is_file()


def test_a_bundle_opens_the_rendered_html_and_falls_back_to_the_markdown(tmp_path):
    (tmp_path / "user-guide.md").write_text("# Guide\n", encoding="utf-8")
    assert guide.user_guide_path(tmp_path, frozen=True) == tmp_path / "user-guide.md"
    (tmp_path / "user-guide.html").write_text("<html></html>", encoding="utf-8")
    assert guide.user_guide_path(tmp_path, frozen=True) == tmp_path / "user-guide.html"
    # A source tree keeps opening the Markdown even if a rendered copy lies beside it.
    assert guide.user_guide_path(tmp_path, frozen=False) == tmp_path / "user-guide.md"


def test_markdown_renders_to_a_page_with_title_headings_code_and_relative_images():
    html = guide.markdown_to_html(
        "# Starting\n\nRun `hrt-gui --demo`.\n\n![The main window](images/main.png)\n"
    )
    assert "<title>hrt-gui user guide</title>" in html
    assert "Starting" in html and "hrt-gui --demo" in html
    assert 'src="images/main.png"' in html
    assert "max-width: 100%" in html
    assert "9pt" not in html.split("<body", 1)[1].split(">", 1)[0]


def test_the_user_guide_renders_with_every_image_it_links(tmp_path):
    target = guide.render_user_guide(REPO_DOCS / "user-guide.md", tmp_path / "user-guide.html")
    html = target.read_text(encoding="utf-8")
    linked = sorted(set(part.split('"', 1)[0] for part in html.split('<img src="')[1:]))
    assert linked, "the guide shows screenshots"
    for src in linked:
        assert (REPO_DOCS / src).is_file(), src
    assert not list(tmp_path.glob("*.tmp"))


def test_a_missing_guide_is_named_in_the_error(tmp_path):
    with pytest.raises(InputError, match=r"nowhere\.md"):
        guide.render_user_guide(tmp_path / "nowhere.md", tmp_path / "out.html")
    assert guide.main([str(tmp_path / "nowhere.md"), str(tmp_path / "out.html")]) == 2
    assert not (tmp_path / "out.html").exists()


def test_help_menu_opens_the_guide_with_the_desktop(qtbot, monkeypatch):
    opened = []
    monkeypatch.setattr(QDesktopServices, "openUrl", lambda url: opened.append(url) or True)
    win = MainWindow()
    win.ask_before_close = False
    qtbot.addWidget(win)
    action = next(a for a in win.menuBar().actions() if a.text() == "&Help").menu().actions()[0]
    assert action.text() == "&User guide"
    action.trigger()
    assert [Path(url.toLocalFile()) for url in opened] == [REPO_DOCS / "user-guide.md"]


def test_the_browser_starts_with_the_desktops_library_path(monkeypatch):
    monkeypatch.setenv("LD_LIBRARY_PATH", "/opt/hrt-gui/_internal")
    monkeypatch.setenv("LD_LIBRARY_PATH_ORIG", "/usr/local/lib")
    seen = []
    with guide.system_environment(frozen=True):
        seen.append(os.environ.get("LD_LIBRARY_PATH"))
    monkeypatch.delenv("LD_LIBRARY_PATH_ORIG")
    with guide.system_environment(frozen=True):
        seen.append(os.environ.get("LD_LIBRARY_PATH"))
    with guide.system_environment(frozen=False):
        seen.append(os.environ.get("LD_LIBRARY_PATH"))
    assert seen == ["/usr/local/lib", None, "/opt/hrt-gui/_internal"]
    assert os.environ["LD_LIBRARY_PATH"] == "/opt/hrt-gui/_internal"
