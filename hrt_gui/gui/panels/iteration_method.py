"""Which settings the chosen learning method uses, and the c₁ it will actually use.

The iteration panel offers one set of settings for every method of
:mod:`hrt_gui.learning.methods`, but the methods read different parts of it:

* ``linear`` (Section 4.2, Figure 4) uses the c₁ of eq. 19 typed in the panel — or the
  model's c₁(U) when *use the model's c₁(U)* is ticked — and the pole ``p`` of the
  filter L (eq. 28).
* ``model-based`` starts from the identified model's c₁(U) and refines it against the
  measured run, as it refines the nonlinear forecast plant's moving mass
  (:mod:`hrt_gui.learning.model_based.adaptation`); the panel's c₁ and ``p`` are not
  read (:func:`hrt_gui.learning.model_based.model_based_iteration`).
* ``nonlinear`` / ``nonlinear-velocity`` (eq. 29–34) drive the nonlinear inverse with the
  measured force itself: no c₁, no L.
* ``nonlinear-then-linear`` uses c₁ and ``p`` in its linear iterations (Section 6).

The panel disables what a method ignores (with a tooltip saying why) and shows the c₁
in use beside the method.
"""

from __future__ import annotations

from typing import Any

_MODEL_BASED = (
    "the model-based update starts from the model's c₁(U) and refines it against "
    "the measured run; this value is not used"
)
_NONLINEAR_C1 = "the nonlinear inverse (eq. 29–34) takes the measured force itself, without c₁"
_NO_FILTER = "{method} has no learning filter L (eq. 28); p is not used"

#: method → {setting key: why the method ignores it}.
IGNORED: dict[str, dict[str, str]] = {
    "linear": {},
    "nonlinear-then-linear": {},
    "model-based": {
        "c1": _MODEL_BASED,
        "use_model_c1": "the model-based update always uses the model's c₁(U)",
        "p": _NO_FILTER.format(method="the model-based update"),
    },
    "nonlinear": {
        "c1": _NONLINEAR_C1,
        "use_model_c1": _NONLINEAR_C1,
        "p": _NO_FILTER.format(method="the nonlinear inverse"),
    },
    "nonlinear-velocity": {
        "c1": _NONLINEAR_C1,
        "use_model_c1": _NONLINEAR_C1,
        "p": _NO_FILTER.format(method="the nonlinear inverse"),
    },
}


def ignored_settings(method: str) -> dict[str, str]:
    """The settings ``method`` does not read, with the reason (empty: it reads them all)."""
    return IGNORED.get(method, {})


def c1_in_use(method: str, model: Any, values: dict[str, Any]) -> tuple[float | None, str]:
    """The c₁ the method will use for the next drive, and where it comes from.

    Parameters
    ----------
    method
        One of :data:`hrt_gui.learning.methods.METHODS`.
    model
        The identified model (None before one exists).
    values
        The panel's settings (``c1``, ``use_model_c1``, ``target_velocity_m_s``).

    Returns
    -------
    (c1, source)
        ``c1`` is None when the method uses none (nonlinear inverse) or no model exists.
        For the model-based update it is the starting value; the update refines it
        against the measured run
        (:func:`hrt_gui.learning.model_based.adaptation.adapt_to_trial`).
    """
    target = float(values["target_velocity_m_s"])
    model_c1 = None if model is None else float(model.c1_at(abs(target)))
    if method in ("nonlinear", "nonlinear-velocity"):
        return None, "not used (nonlinear inverse)"
    if method == "model-based":
        return model_c1, "model's c₁(U)"
    if values.get("use_model_c1"):
        return model_c1, "model's c₁(U)"
    source = "typed above"
    if method == "nonlinear-then-linear":
        source = "typed above, linear runs"
    return float(values["c1"]), source
