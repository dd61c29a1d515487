"""Specimens of the virtual machine: elastic–plastic with fracture, optionally rate sensitive.

The paper's simulator uses "a simple velocity independent stress-strain relationship"
(Section 6); :class:`ElasticPlasticSpecimen` is that: linear elastic up to the yield force,
linear hardening up to the breaking force, which is reached at the elongation at break,
where the specimen fractures (the force falls to zero within a few microseconds).
:class:`RateSensitiveSpecimen` adds Cowper–Symonds strain-rate hardening, the behaviour
of real metals, which is why the paper's nonlinear method gains nothing from a second
iteration on its rate-independent specimen.

Elongation is measured between the grips and starts only after the slack adaptor has
taken up ``slack_m`` of piston travel (the run-up). In compression the platens touch after
``slack_m`` and the specimen resists the motion the same way; by the project's sign
convention the force is positive whenever the specimen resists the motion.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.record import FloatArray

MODES = ("tension", "compression")

# Indices of the specimen parameter vector of the compiled plant.
(
    S_PRESENT,
    S_YGRIP,
    S_KS,
    S_FY0,
    S_HK,
    S_EB,
    S_TAUF,
    S_RATEREF,
    S_RATEEXP,
    S_RATEON,
    S_RESID,
    S_TAUP,
    N_SPECIMEN,
) = range(13)

#: Time for the force to collapse at fracture, s (final necking and crack run-through of
#: a ductile strip).
FRACTURE_TIME_S = 5.0e-5
#: Relaxation time of the viscoplastic return to the yield surface, s (numerical, short
#: against the ~1 ms loading: the overstress is k·τ·de/dt, about 1 % of the force).
PLASTIC_RELAXATION_S = 2.0e-6


@dataclass(frozen=True)
class ElasticPlasticSpecimen:
    """Velocity-independent elastic–plastic specimen with fracture.

    Parameters
    ----------
    breaking_force_N
        Force at fracture (quasi-static), N.
    elongation_at_break_m
        Grip-to-grip elongation at fracture, m; at least ``breaking_force_N / stiffness_N_m``.
    stiffness_N_m
        Elastic stiffness of specimen and grip interfaces, N/m.
    yield_ratio
        Yield force as a fraction of the breaking force (1: perfectly plastic at the
        breaking force).
    slack_m
        Piston travel from the start position until the grips take the specimen (run-up), m.
    mode
        ``"tension"`` or ``"compression"``.
    residual_force_ratio
        Force carried after failure as a fraction of the force just before it (0 for a tensile
        fracture; a crushed compression specimen may keep some).
    fracture_time_s
        Time constant of the force collapse at fracture (final necking and crack run), s.
    """

    breaking_force_N: float
    elongation_at_break_m: float
    stiffness_N_m: float = 2.0e7
    yield_ratio: float = 0.85
    slack_m: float = 0.1
    mode: str = "tension"
    residual_force_ratio: float = 0.0
    fracture_time_s: float = FRACTURE_TIME_S

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "mode":
                if value not in MODES:
                    raise InputError(
                        f"must be one of {', '.join(MODES)}, got {value!r}",
                        location="specimen parameter 'mode'",
                    )
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(
                    f"must be a number, got {value!r}", location=f"specimen parameter '{f.name}'"
                )
            if not math.isfinite(value):
                raise InputError("must be finite", location=f"specimen parameter '{f.name}'")
            if value < 0 or (value == 0 and f.name not in {"slack_m", "residual_force_ratio"}):
                raise InputError(
                    f"must be positive, got {value}", location=f"specimen parameter '{f.name}'"
                )
        if self.yield_ratio > 1.0:
            raise InputError("must not exceed 1", location="specimen parameter 'yield_ratio'")
        if self.residual_force_ratio > 1.0:
            raise InputError(
                "must not exceed 1", location="specimen parameter 'residual_force_ratio'"
            )
        elastic = self.breaking_force_N / self.stiffness_N_m
        if self.elongation_at_break_m < elastic * (1.0 - 1e-9):
            raise InputError(
                f"elongation at break {self.elongation_at_break_m:g} m is below the elastic"
                f" elongation at the breaking force ({elastic:g} m)",
                location="specimen parameter 'elongation_at_break_m'",
            )
        if self.yield_ratio < 1.0 and self.elongation_at_break_m <= elastic:
            raise InputError(
                "a hardening specimen (yield_ratio < 1) needs an elongation at break above"
                f" the elastic elongation {elastic:g} m",
                location="specimen parameter 'elongation_at_break_m'",
            )

    @property
    def kind(self) -> str:
        """Short type name used in metadata and on the command line."""
        return "elastic-plastic"

    def parameters(self) -> dict[str, Any]:
        """All parameters as a plain dictionary."""
        return asdict(self)

    def with_changes(self, **changes: Any) -> ElasticPlasticSpecimen:
        """A copy with some parameters changed; unknown names raise :class:`InputError`."""
        names = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise InputError(
                f"unknown specimen parameter (expected one of {', '.join(sorted(names))})",
                location=f"specimen parameter '{unknown[0]}'",
            )
        return replace(self, **changes)

    def describe(self) -> str:
        """One-line description for record metadata."""
        return (
            f"{self.kind} {self.mode}, breaking force {self.breaking_force_N:g} N,"
            f" elongation at break {self.elongation_at_break_m * 1e3:g} mm,"
            f" slack {self.slack_m * 1e3:g} mm"
        )

    def _rate_terms(self) -> tuple[float, float, float]:
        return 1.0, 1.0, 0.0

    def pack(self, start_position_m: float) -> FloatArray:
        """The specimen vector of :func:`hrt_gui.machine.plant.rhs`."""
        s = np.zeros(N_SPECIMEN)
        fb, ks = self.breaking_force_N, self.stiffness_N_m
        fy0 = self.yield_ratio * fb
        plastic_at_break = self.elongation_at_break_m - fb / ks
        s[S_PRESENT] = 1.0
        s[S_YGRIP] = start_position_m + self.slack_m
        s[S_KS] = ks
        s[S_FY0] = fy0
        s[S_HK] = (fb - fy0) / plastic_at_break if plastic_at_break > 0 and fy0 < fb else 0.0
        s[S_EB] = self.elongation_at_break_m
        s[S_TAUF] = self.fracture_time_s
        s[S_RATEREF], s[S_RATEEXP], s[S_RATEON] = self._rate_terms()
        s[S_RESID] = self.residual_force_ratio
        s[S_TAUP] = PLASTIC_RELAXATION_S
        return s


@dataclass(frozen=True)
class RateSensitiveSpecimen(ElasticPlasticSpecimen):
    """Elastic–plastic specimen whose flow force rises with strain rate (Cowper–Symonds).

    The yield and hardening force are multiplied by ``1 + (ε̇ / C)^(1/p)`` with
    ``ε̇ = (elongation rate) / gauge_length_m``; the defaults C = 40.4 1/s, p = 5 are the
    classic mild-steel values (Cowper & Symonds 1957), so the breaking force is the
    quasi-static one and rises by about 30 % at 5 m/s on a 30 mm gauge length.
    """

    gauge_length_m: float = 0.03
    cowper_symonds_C_per_s: float = 40.4
    cowper_symonds_p: float = 5.0

    @property
    def kind(self) -> str:
        """Short type name used in metadata and on the command line."""
        return "rate-sensitive"

    def _rate_terms(self) -> tuple[float, float, float]:
        return self.gauge_length_m * self.cowper_symonds_C_per_s, 1.0 / self.cowper_symonds_p, 1.0


SPECIMEN_TYPES: dict[str, type[ElasticPlasticSpecimen]] = {
    "elastic-plastic": ElasticPlasticSpecimen,
    "rate-sensitive": RateSensitiveSpecimen,
}


def make_specimen(kind: str, **parameters: Any) -> ElasticPlasticSpecimen:
    """Build a specimen by type name, naming any unknown or missing parameter."""
    if kind not in SPECIMEN_TYPES:
        raise InputError(
            f"unknown specimen type {kind!r} (expected one of {', '.join(SPECIMEN_TYPES)})"
        )
    cls = SPECIMEN_TYPES[kind]
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(parameters) - names)
    if unknown:
        raise InputError(
            f"unknown specimen parameter (expected one of {', '.join(sorted(names))})",
            location=f"specimen parameter '{unknown[0]}'",
        )
    try:
        return cls(**parameters)
    except TypeError as exc:  # a required parameter is missing
        raise InputError(f"incomplete specimen ({exc})") from None


def no_specimen_vector() -> FloatArray:
    """The specimen vector of a run without specimen."""
    return np.zeros(N_SPECIMEN)
