"""Which earlier run the next iteration learns from.

Every learning method computes the next drive from one measured run and the drive that
produced it. The paper iterates from the latest run (``"latest"``, the default). When
tests scatter (specimen strength and elongation, grip and start-position tolerance), a
later run can be worse than an earlier one only because its specimen was different, and
learning from it carries that specimen into the next drive. ``"best"`` learns from the
measured run with the smallest e_max so far instead (the iteration panel and ``hrt bench
machines`` give the e_max over the test, hit → break, the headline figure).

What ``"best"`` does in effect: the methods are deterministic, so learning again from
the same run with the same model gives the same drive — after a shot that came out worse,
the drive that was learnt from the best run is played again on a new specimen. That helps
when the worse shot was the specimen's scatter and wastes a specimen when it was the
drive's fault (without scatter the same worse result comes back). So the drive is
replayed at most :data:`MAX_REPLAYS` times: when the replay is worse too, the drive is
the suspect and the latest run is learnt from.

Measured on the virtual machine (``benchmarks/bench_beyond.py`` scenarios, model-based
method, worst case over the four Table 1 cases after three iterations, % of the initial
e_max): with the variation of ``hrt bench table1 --beyond --variation``, five draws of
scatter, 129/78/77/80/136 % learning from the latest run (median 80 %), 118/73/75/43/64 %
learning from the best (median 73 %; the replay limit never acted in three iterations
here); a variant that halves the step instead of replaying
it gave 114/102/75/43/120 % (median 102 %). Without scatter the model-based errors fall
from run to run and both policies give the same 54/31/23 %.

``"trust"`` learns from the best run too, but each shot learnt from it that came out
worse halves the next correction learnt from it (a trust region on the correction): the
retry is a smaller step in the same direction instead of the same drive again. Measured
on the *development* machines only (table1, figure2, compact25, heavy45, longhose; all
four cases each, initial run + 3 iterations, no scatter; held-out machines not used),
e_max from hit to break at iteration 3 in % of the initial run, mean / median / worst
over the 20 cases: model-based latest 37.2/22/101, best 38.6/23/101, trust 37.0/22/100;
linear c₁ = 1 latest 38.9/20/119, best 40.9/26/118, trust 36.7/19/120. With "trust" no
model-based run after the first shot was worse than the initial run (with "latest" and
"best" one was: figure2 "90%-long", 101 %). The iteration panel and
``hrt bench machines`` share one default,
:data:`hrt_gui.learning.settings.DEFAULT_LEARN_FROM` (``"latest"``): measured on the same
development cases with the later model-based defaults (sensor-noise seed 0), mean /
median / worst after iterations 1/2/3, "latest" 39.3/30.7/26.8, 26.7/21.1/19.2,
104/77/76 %; "trust" 39.3/33.7/27.0, 26.7/21.1/16.8, 104/90/96 %; one of 60 shots after
the first worse than the initial run with either.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from hrt_gui.errors import InputError

#: Names of the policies (the first is the paper's iteration).
POLICIES = ("latest", "best", "trust")
#: How often ``"best"`` plays the drive learnt from the best run again after a worse shot.
MAX_REPLAYS = 1


def base_run_index(
    e_max_m_s: Sequence[float | None],
    policy: str = "latest",
    learned_from: Sequence[int | None] | None = None,
    max_replays: int = MAX_REPLAYS,
) -> int:
    """Index of the run the next iteration learns from.

    Parameters
    ----------
    e_max_m_s
        e_max (m/s) of each run in order, ``None`` (or NaN) for a run that has no
        record yet or no test in it.
    policy
        ``"best"``: the measured run with the smallest e_max (the latest of equal ones);
        ``"latest"``: the latest measured run (the paper's iteration); ``"trust"``: the
        best run, with the correction halved per worse shot learnt from it
        (:func:`trust_scale`, applied by :func:`hrt_gui.learning.trust.shrink_result`).
    learned_from
        For ``"best"``: the index of the run each run's drive was learnt from (``None``
        for the initial drive). A best run whose drive was already played more than
        ``max_replays`` times after it, each time worse, is not learnt from again: the
        drive itself is then the suspect, and the latest run is taken.
    max_replays
        How often the drive learnt from the best run may be played again.

    Raises
    ------
    InputError
        If the policy is unknown or no run is measured.
    """
    if policy not in POLICIES:
        raise InputError(f"unknown learning base {policy!r} (choose from {', '.join(POLICIES)})")
    measured = [
        (float(e), i) for i, e in enumerate(e_max_m_s) if e is not None and math.isfinite(float(e))
    ]
    if not measured:
        raise InputError("no measured run to learn from")
    if policy == "latest":
        return measured[-1][1]
    if policy == "trust":
        # Each retry from the best run is a smaller step (trust_scale), never the same drive.
        max_replays = len(e_max_m_s)
    smallest = min(e for e, _ in measured)
    best = max(i for e, i in measured if e == smallest)
    if learned_from is not None:
        tries = sum(1 for _, i in measured if i < len(learned_from) and learned_from[i] == best)
        if tries > max_replays:
            return measured[-1][1]
    return best


def worse_tries(
    e_max_m_s: Sequence[float | None], learned_from: Sequence[int | None], base: int
) -> int:
    """How many runs learnt from run ``base`` came out worse than it (larger e_max)."""
    reference = e_max_m_s[base]
    if reference is None or not math.isfinite(float(reference)):
        return 0
    count = 0
    for index, parent in enumerate(learned_from):
        value = e_max_m_s[index] if index < len(e_max_m_s) else None
        if parent == base and value is not None and float(value) > float(reference):
            count += 1
    return count


def trust_scale(
    e_max_m_s: Sequence[float | None], learned_from: Sequence[int | None], base: int
) -> float:
    """Trust-region factor on the next correction learnt from run ``base``.

    Each run learnt from ``base`` that came out worse than it halves the correction that
    is learnt from ``base`` again (:data:`TRUST_SHRINK`): a worse shot is not learnt from
    blindly, and the next drive stays nearer to the drive that gave the best run.
    """
    return TRUST_SHRINK ** worse_tries(e_max_m_s, learned_from, base)


#: Factor on the correction per worse shot learnt from the same base run.
TRUST_SHRINK = 0.5
