"""The method registry and the one source of iteration defaults (CLI, GUI, API)."""

from __future__ import annotations

import types

import pytest

from hrt_gui.cli import build_parser
from hrt_gui.errors import InputError
from hrt_gui.learning.methods import (
    CHECKED_METHODS,
    METHODS,
    REGISTRY,
    get_method,
    iterate,
    resolve_method,
)
from hrt_gui.learning.paper.initial import constant_drive
from hrt_gui.learning.safety.checks import SafetyReport
from hrt_gui.learning.settings import DEFAULT_METHOD, METHOD_NAMES, IterationSettings
from tests.learning.helpers import rig_record


def test_registry_implements_exactly_the_settings_method_names() -> None:
    assert set(REGISTRY) == set(METHOD_NAMES)
    assert METHODS[0] == DEFAULT_METHOD == IterationSettings().method == "model-based"
    for name, method in REGISTRY.items():
        assert method.name == name and method.description
        # The method's own filter is what the settings resolve for it.
        resolved = IterationSettings().for_method(name).velocity_cutoff_Hz
        assert method.velocity_cutoff_Hz == resolved


def test_only_methods_with_an_operator_L_get_the_shot_check() -> None:
    assert CHECKED_METHODS == ("model-based", "linear")


def test_unknown_method_is_one_clear_input_error() -> None:
    with pytest.raises(InputError, match=r"unknown method 'bogus' \(choose from model-based, "):
        get_method("bogus")


def test_phased_method_picks_its_phase_by_the_drive_iteration(model) -> None:
    drive = constant_drive(model, 3.0, 0.05, 10e3)
    settings = IterationSettings(nonlinear_iterations=2)
    assert resolve_method("nonlinear-then-linear", drive, settings) == "nonlinear"
    drive.metadata["iteration"] = "2"
    assert resolve_method("nonlinear-then-linear", drive, settings) == "linear"
    assert resolve_method("model-based", drive, settings) == "model-based"


def test_iterate_goes_through_the_registered_method(model, monkeypatch) -> None:
    # A registered method replaced by a recorder: iterate calls it, with the settings'
    # method set to the requested name, and reports the requested name.
    calls = []
    real = REGISTRY["linear"]

    class Recorder:
        name = real.name
        description = real.description
        velocity_cutoff_Hz = real.velocity_cutoff_Hz
        shot_check = real.shot_check

        def concrete(self, drive, settings):
            return self

        def prepare(self, model, drive, record, target, settings, target_time_s=None):
            return None

        def iterate(self, model, drive, record, target, settings, **kwargs):
            calls.append((settings.method, kwargs["clip"]))
            return types.SimpleNamespace(details={}, safety=SafetyReport(ok=True))

    monkeypatch.setitem(REGISTRY, "linear", Recorder())
    drive = constant_drive(model, 3.0, 0.08, 10e3)
    result = iterate("linear", model, drive, rig_record(drive, model), 3.0, clip=True)
    assert calls == [("linear", True)] and result.details["requested_method"] == "linear"


def test_cli_defaults_are_the_settings_defaults(tmp_path) -> None:
    args = build_parser().parse_args(
        [
            *("iterate", "--model", __file__, "--drive", __file__, "--record", __file__),
            *("--velocity", "3", "-o", str(tmp_path / "next.csv")),
        ]
    )
    defaults = IterationSettings()
    assert args.method == defaults.method
    assert args.window_before == defaults.window_before_s
    assert args.window_after == defaults.window_after_s
    assert args.threshold == defaults.force_threshold_N
    assert args.p == defaults.p
    assert args.velocity_fraction == defaults.velocity_fraction
    assert args.align == defaults.align and args.time_offset == defaults.time_offset_s
    assert args.cutoff == defaults.velocity_cutoff_Hz and args.c1 == defaults.c1
