"""Every public name of a lazily loaded package resolves to what its submodule defines."""

from __future__ import annotations

import importlib

import pytest


@pytest.mark.parametrize("package", ["hrt_gui.learning", "hrt_gui.identification"])
def test_every_public_name_resolves(package: str) -> None:
    module = importlib.import_module(package)
    for name in module.__all__:
        value = getattr(module, name)
        home = module._HOME[name]
        assert value is getattr(importlib.import_module(f"{package}.{home}"), name)
    assert set(module.__all__) <= set(dir(module))
    with pytest.raises(AttributeError, match="no attribute"):
        module.not_a_name  # noqa: B018
