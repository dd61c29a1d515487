"""Plausibility limits of every number read from a file or the command line.

A model file, a machine description, an iteration history or a command-line argument
can hold a number that is valid JSON/TOML/text but physically absurd (``omega2 = 1e-300``,
a 400-digit integer, a sample rate of 1e12 Hz). Such values are refused here, with the
key or argument named, before any computation can turn them into a ``LinAlgError``, an
overflow or a multi-gigabyte allocation.

The ranges are deliberately wide: they accept any servo-hydraulic machine of the
high-rate class and the usual laboratory test set-ups (0.1-20 m/s, up to a few hundred
kN), and refuse only values no real machine or test can have. All in SI units.

=====================  =============  ==================  ================================
name                   unit           range               why
=====================  =============  ==================  ================================
``omega1``             rad/s          [1, 1e6]            valve eigenfrequency (eq. 4)
``zeta1``              1              [1e-3, 100]         valve damping (eq. 4)
``delay``              s              [0, 0.1]            valve dead time (eq. 4)
``omega2``             rad/s          [1, 1e6]            actuator eigenfrequency (eq. 15)
``zeta20``             1              [0, 100]            actuator damping at rest (eq. 15)
``zeta21``             s/m            [0, 1000]           velocity-dependent damping (eq. 15)
``c1``                 1              [0, 100]            load factor (eq. 19)
``spool_rate_per_s``   1/s            [1e-3, 1e6]         spool rate limit (optional)
``A1``, ``A2``         m²             [1e-6, 1]           piston areas (eq. 1)
``M``                  kg             [1e-3, 1e5]         moving mass (eq. 2)
``B``                  Pa             [1e6, 1e11]         bulk modulus (eq. 1)
``V10``, ``V20``       m³             [1e-9, 10]          chamber volumes (eq. 1, 30)
``Ps0``                Pa             [1e5, 1e9]          supply pressure (eq. 3)
``Pr``                 Pa             [0, 1e8]            return pressure (eq. 3)
``cl``                 m³/(s Pa)      [0, 1e-6]           leakage (eq. 1)
``d_acc``              Pa/m           [0, 1e12]           supply drop per stroke (eq. 31)
``Kv``                 m³/(s √Pa)     [1e-10, 1]          valve constant (eq. 3)
drive levels           V              [-1000, 1000]       calibration table drive_V
velocities             m/s            [-1000, 1000]       calibration / c1 tables, targets
time                   s              [-1e4, 1e4]         windows, offsets
=====================  =============  ==================  ================================

(``drive_full_scale`` is checked by the drive gate, not here.) The virtual machine's
truth file has its own, longer table in :mod:`hrt_gui.machine.truth`.

Sizes: at most :data:`MAX_SAMPLES` samples per drive or record, checked *before* an
array is allocated; JSON nested at most :data:`MAX_JSON_DEPTH` deep and integers of at
most :data:`MAX_INT_DIGITS` digits (Python refuses to parse more than 4300 digits with a
``ValueError`` that would otherwise escape as a traceback).

Unknown keys: :func:`check_known_keys` refuses a key no reader knows, naming the nearest
known one ("unknown key 'omgea2' in units (did you mean 'omega2'?)").
"""

from __future__ import annotations

import difflib
import json
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from hrt_gui.errors import InputError

#: Most samples in one drive or record: 50 M samples are 400 MB per float64 channel,
#: more than 80 min at 10 kHz; a high-rate test lasts well under a second.
MAX_SAMPLES = 50_000_000

#: Deepest nesting accepted in a JSON file (the model file needs 3 levels).
MAX_JSON_DEPTH = 32

#: Longest integer literal accepted in a JSON or TOML file.
MAX_INT_DIGITS = 30

#: Largest JSON file read (a model file or history index is a few kB to MB).
MAX_JSON_BYTES = 64 * 1024**2

#: ``name -> (low, high, unit)``: the plausible range of each model and machine
#: description parameter (see the module docstring's table).
PARAMETER_RANGES: dict[str, tuple[float, float, str]] = {
    "omega1": (1.0, 1e6, "rad/s"),
    "zeta1": (1e-3, 100.0, "1"),
    "delay": (0.0, 0.1, "s"),
    "omega2": (1.0, 1e6, "rad/s"),
    "zeta20": (0.0, 100.0, "1"),
    "zeta21": (0.0, 1000.0, "s/m"),
    "c1": (0.0, 100.0, "1"),
    "spool_rate_per_s": (1e-3, 1e6, "1/s"),
    "A1": (1e-6, 1.0, "m^2"),
    "A2": (1e-6, 1.0, "m^2"),
    "M": (1e-3, 1e5, "kg"),
    "B": (1e6, 1e11, "Pa"),
    "V10": (1e-9, 10.0, "m^3"),
    "V20": (1e-9, 10.0, "m^3"),
    "Ps0": (1e5, 1e9, "Pa"),
    "Pr": (0.0, 1e8, "Pa"),
    "cl": (0.0, 1e-6, "m^3/(s Pa)"),
    "d_acc": (0.0, 1e12, "Pa/m"),
    "Kv": (1e-10, 1.0, "m^3/(s sqrt(Pa))"),
}

#: Ranges of quantities that are not single parameters, ``kind -> (low, high, unit)``.
QUANTITY_RANGES: dict[str, tuple[float, float, str]] = {
    "drive": (-1000.0, 1000.0, "V"),
    "velocity": (-1000.0, 1000.0, "m/s"),
    "time": (-1e4, 1e4, "s"),
}


def check_number(
    value: Any,
    low: float,
    high: float,
    unit: str,
    source: str | Path | None = None,
    location: str | None = None,
) -> float:
    """``value`` as a float if it is a finite number in ``[low, high]``.

    Raises
    ------
    InputError
        Naming ``location`` and the allowed range, for a non-number (booleans too), a
        non-finite value, an integer too large for a float, or a value outside the range.
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"must be a number, got {_short(value)}", source, location)
    try:
        number = float(value)
    except OverflowError:
        raise InputError("number too large", source, location) from None
    if not math.isfinite(number):
        raise InputError(f"must be finite, got {_short(value)}", source, location)
    if not low <= number <= high:
        raise InputError(
            f"{number:g} {unit} is outside the plausible range [{low:g}, {high:g}] {unit}",
            source,
            location,
        )
    return number


def check_parameter(
    name: str, value: Any, source: str | Path | None = None, location: str | None = None
) -> float:
    """Check one parameter of :data:`PARAMETER_RANGES` (``location`` defaults to the key)."""
    low, high, unit = PARAMETER_RANGES[name]
    return check_number(value, low, high, unit, source, location or f"key '{name}'")


def check_sample_count(n: float, what: str, location: str | None = None) -> float:
    """``n`` unchanged if at most :data:`MAX_SAMPLES`, else an :class:`InputError`.

    Call it with ``duration * rate`` before allocating a generated signal (the caller
    rounds as it always did).
    """
    if not math.isfinite(n) or n > MAX_SAMPLES:
        raise InputError(
            f"{what} would have {n:.3g} samples, more than the {MAX_SAMPLES:,} allowed"
            " (shorten the duration or lower the rate)",
            location=location,
        )
    return n


def _parse_int(text: str) -> int:
    digits = len(text.lstrip("+-"))
    if digits > MAX_INT_DIGITS:
        raise _TooLong(f"integer of {digits} digits (at most {MAX_INT_DIGITS} allowed)")
    return int(text)


class _TooLong(ValueError):
    """An integer literal longer than :data:`MAX_INT_DIGITS`."""


def json_depth(value: Any) -> int:
    """Nesting depth of a parsed JSON value (a scalar is 0), without recursion."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict | list):
            depth += 1
            deepest = max(deepest, depth)
            if depth > MAX_JSON_DEPTH:
                return depth
            stack.extend((v, depth) for v in (item.values() if isinstance(item, dict) else item))
    return deepest


def loads_json(text: str, source: str | Path | None = None) -> Any:
    """Parse JSON text with the limits of this module.

    Raises
    ------
    InputError
        Malformed JSON (naming the line), nesting deeper than :data:`MAX_JSON_DEPTH`,
        an integer longer than :data:`MAX_INT_DIGITS` digits, or NaN/Infinity literals.
    """
    if len(text) > MAX_JSON_BYTES:
        raise InputError(f"file is larger than the {MAX_JSON_BYTES} bytes allowed", source)

    def refuse_constant(name: str) -> float:
        raise _TooLong(f"{name} is not a number JSON allows")

    try:
        data = json.loads(text, parse_int=_parse_int, parse_constant=refuse_constant)
    except json.JSONDecodeError as exc:
        raise InputError(f"malformed JSON ({exc.msg})", source, f"line {exc.lineno}") from None
    except _TooLong as exc:
        raise InputError(str(exc), source) from None
    except RecursionError:
        raise InputError(f"nested deeper than {MAX_JSON_DEPTH} levels", source) from None
    except ValueError as exc:
        raise InputError(f"malformed JSON ({exc})", source) from None
    if json_depth(data) > MAX_JSON_DEPTH:
        raise InputError(f"nested deeper than {MAX_JSON_DEPTH} levels", source)
    return data


def loads_toml(text: str, source: str | Path | None = None) -> dict[str, Any]:
    """Parse TOML text, refusing huge integers and pathological nesting.

    Raises
    ------
    InputError
        Malformed TOML, an integer longer than :data:`MAX_INT_DIGITS` digits, or
        nesting deep enough to exhaust the parser.
    """
    import tomllib

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"malformed TOML ({exc})", source) from None
    except RecursionError:
        raise InputError("nested too deeply", source) from None
    except ValueError as exc:
        # tomllib turns a >4300-digit integer into a plain ValueError.
        raise InputError(f"malformed TOML ({exc})", source) from None
    if json_depth(data) > MAX_JSON_DEPTH:
        raise InputError(f"nested deeper than {MAX_JSON_DEPTH} levels", source)
    _check_toml_ints(data, source)
    return data


def _check_toml_ints(data: Any, source: str | Path | None) -> None:
    stack: list[tuple[str, Any]] = [("", data)]
    while stack:
        key, item = stack.pop()
        if isinstance(item, dict):
            stack.extend((k, v) for k, v in item.items())
        elif isinstance(item, list):
            stack.extend((key, v) for v in item)
        elif isinstance(item, int) and not isinstance(item, bool):
            if abs(item) >= 10**MAX_INT_DIGITS:
                raise InputError(
                    f"integer of {len(str(abs(item)))} digits (at most {MAX_INT_DIGITS} allowed)",
                    source,
                    f"key '{key}'",
                )


def _short(value: Any) -> str:
    try:
        text = repr(value)
    except ValueError:  # an integer beyond Python's 4300-digit conversion limit
        return "a huge integer"
    return text if len(text) <= 40 else text[:37] + "..."


# -- unknown keys ------------------------------------------------------------------------
# A typo in a model file, a machine description or a truth file (``omgea2`` for
# ``omega2``, ``Mass`` for ``M``) must not pass silently: the value the operator meant to
# set would be ignored, or its default used. The message names the key, where it is and
# the closest known key ("unknown key 'omgea2' in units (did you mean 'omega2'?)").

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
