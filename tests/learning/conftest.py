"""Shared fixtures of the learning tests."""

from __future__ import annotations

import pytest

from hrt_gui.model.plant_model import PlantModel
from tests.learning.helpers import make_model


@pytest.fixture(scope="module")
def model() -> PlantModel:
    """The plausible identified model of :func:`tests.learning.helpers.make_model`, c₁ = 0.7."""
    return make_model(c1=0.7)
