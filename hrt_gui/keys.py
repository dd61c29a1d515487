"""Unknown keys in the files an operator edits, refused with the nearest known key.

A typo in a model file, a machine description or a truth file (``omgea2`` for
``omega2``, ``Mass`` for ``M``) must not pass silently: the value the operator meant to
set would be ignored, or its default used. The message names the key, where it is and
the closest known key ("unknown key 'omgea2' in units (did you mean 'omega2'?)").
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from hrt_gui.errors import InputError

#: Similarity (difflib ratio) a known key needs to be offered as "did you mean".
SUGGESTION_CUTOFF = 0.6


def nearest_key(name: str, known: Iterable[str]) -> str | None:
    """The known key closest to ``name``, or ``None``.

    In order: the same key in other case, the closest by :mod:`difflib` similarity
    (at least :data:`SUGGESTION_CUTOFF`), the longest key that begins the name or that
    the name begins.
    """
    candidates = list(known)
    for candidate in candidates:
        if candidate.lower() == name.lower():
            return candidate
    close = difflib.get_close_matches(name, candidates, n=1, cutoff=SUGGESTION_CUTOFF)
    if close:
        return close[0]
    # Short keys are too short for a similarity ratio: "Mass" or "Mas" for "M", "Ps" for
    # "Ps0". The longest key that one name begins with wins.
    lowered = name.lower()
    prefixed = [
        c for c in candidates if lowered.startswith(c.lower()) or c.lower().startswith(lowered)
    ]
    return max(prefixed, key=len) if prefixed else None


def unknown_key_reason(name: str, known: Iterable[str], where: str | None = None) -> str:
    """``"unknown key 'x' in <where> (did you mean 'y'?)"`` (parts left out when unknown)."""
    known = list(known)
    text = f"unknown key '{name}'" + (f" in {where}" if where else "")
    suggestion = nearest_key(name, known)
    if suggestion is not None:
        return f"{text} (did you mean '{suggestion}'?)"
    return f"{text} (known: {', '.join(known)})"


def check_known_keys(
    data: Mapping[str, Any],
    known: Iterable[str],
    where: str | None = None,
    source: str | Path | None = None,
    location: str | None = None,
) -> None:
    """Refuse the first key of ``data`` (in sorted order) that is not in ``known``.

    Raises
    ------
    InputError
        With :func:`unknown_key_reason`'s message.
    """
    known = list(known)
    unknown = sorted(str(key) for key in data if key not in known)
    if unknown:
        raise InputError(unknown_key_reason(unknown[0], known, where), source, location)
