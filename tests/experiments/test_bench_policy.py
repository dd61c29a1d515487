"""``hrt bench machines`` learns with the product's default policy (one default in settings)."""

from __future__ import annotations

import pytest

from hrt_gui.errors import InputError
from hrt_gui.experiments.family_bench import MachinesConfig
from hrt_gui.gui.iteration_state import DEFAULTS
from hrt_gui.learning.base_run import POLICIES
from hrt_gui.learning.settings import DEFAULT_LEARN_FROM, DEFAULT_METHOD


def test_bench_and_iteration_panel_share_the_default_policy() -> None:
    assert DEFAULT_LEARN_FROM in POLICIES
    assert DEFAULTS["learn_from"] == DEFAULT_LEARN_FROM
    assert MachinesConfig().learn_from == DEFAULT_LEARN_FROM


def test_bench_configuration_says_which_run_each_method_learns_from() -> None:
    config = MachinesConfig(learn_from="trust").to_json()
    assert config["learn_from"] == {DEFAULT_METHOD: "trust", "linear_c1_1": "latest"}


def test_unknown_policy_is_refused_by_name() -> None:
    with pytest.raises(InputError, match="learn from"):
        MachinesConfig(learn_from="newest")
