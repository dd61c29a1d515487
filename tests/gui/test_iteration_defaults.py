"""The iteration panel's learning defaults are the API's (IterationSettings)."""

from __future__ import annotations

from hrt_gui.gui.panels.iteration import DEFAULTS
from hrt_gui.learning.methods import METHODS
from hrt_gui.learning.settings import IterationSettings


def test_panel_defaults_are_the_settings_defaults() -> None:
    defaults = IterationSettings()
    assert DEFAULTS["method"] == defaults.method == METHODS[0]
    assert DEFAULTS["p"] == defaults.p
    assert DEFAULTS["window_before_s"] == defaults.window_before_s
    assert DEFAULTS["window_after_s"] == defaults.window_after_s
