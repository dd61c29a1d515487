"""The plausibility checks of the learning commands, with their warnings on stderr.

``hrt drive``, ``hrt iterate`` and ``hrt warm-start`` read the model through
:func:`read_model_for_learning` (refused beyond the factors of
:mod:`hrt_gui.identification.plausibility`, warned within them) and check the target
against the calibration table and the stroke (:mod:`hrt_gui.learning.plausibility`)
before anything is computed. A refusal is an ``InputError``: one line, exit 2.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable
from pathlib import Path

from hrt_gui.learning.plausibility import check_model_for_learning
from hrt_gui.model.plant_model import PlantModel


def print_warnings(source: str | Path, messages: Iterable[str]) -> None:
    """One ``warning: <source>: <message>`` line per message on stderr."""
    for message in messages:
        print(f"warning: {source}: {message}", file=sys.stderr)


def read_model_for_learning(
    path: Path, *, confirmed_full_scale_V: float | None = None
) -> PlantModel:
    """Read the model file and check it for learning; print its warnings.

    ``confirmed_full_scale_V`` is passed to :func:`~hrt_gui.io.model_file.read_model`.
    """
    from hrt_gui.io.model_file import read_model

    model = read_model(path, confirmed_full_scale_V=confirmed_full_scale_V)
    print_warnings(path, check_model_for_learning(model, path))
    return model
