"""Options of the model-based iteration (:mod:`hrt_gui.learning.model_based`).

Kept apart so that the GUI, the CLI and the benchmarks can build and validate options
without importing the solver.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from hrt_gui.errors import InputError

#: Where the forecast reads the last test's model error (:mod:`.error_index`).
ERROR_INDEXES = ("time", "elongation", "impact")
#: Forecast models of :class:`ModelBasedOptions`.
PLANTS = ("auto", "linear", "nonlinear")
#: Largest factor ``short_test_s`` raises a short test's weight by: a forecast test of a
#: sample or two (a grazing impact) must not outweigh the rest of the window.
SHORT_TEST_BOOST_MAX = 10.0


@dataclass(frozen=True)
class ModelBasedOptions:
    """Tuning of the model-based update (stored in ``result.details``).

    Attributes
    ----------
    change_penalty
        λ_c: weight of the trial-to-trial drive change.
    effort_penalty
        λ_e: weight of the drive's distance from the steady drive before the window.
    q_penalty
        λ_Q: weight of the change's content above the robustness filter. Multiplied by
        ``IterationSettings.q_penalty_scale``, which the iteration panel and ``hrt bench
        machines`` set from how earlier forecasts came true
        (:mod:`hrt_gui.learning.model_based.agreement`).
    q_cutoff_factor
        κ: the robustness filter's cut-off is κ·ω₁ (identified valve eigenfrequency).
    outside_weight
        Weight of window samples after the forecast test (the motion after fracture).
    before_weight
        Weight of window samples before the forecast impact: the specimen should be
        hit at the target velocity, not just loaded at it.
    test_weight
        Weight of the samples between the forecast impact and fracture (the samples of
        the headline e_max, hit → break) relative to the run-up just before the impact
        (weight 1). 25 since ``post_break_weight`` (below, where it is measured); before
        it 5, measured as follows. With equal weights a
        short test (1 ms: ten samples) is a few per cent of the objective and the least
        squares trade its error for the run-up's; the headline metric is the largest
        error over those few samples. Measured on the development machines (table1,
        figure2, compact25, heavy45, longhose; 4 cases each, no scatter; ``hrt bench
        machines``), e_max hit → break in % of the initial run after iterations 1/2/3,
        mean 44.9/37.8/31.9 → 43.0/30.5/26.7, median 31.4/27.0/22.8 → 27.5/21.1/17.7,
        worst 103/100/98 → 104/77/76 (weight 1 → 5; 3 gave median 36/25/20 and worst
        100/99/99, 8 gave 32/24/21 and 100/76/77, 20 gave 31/23/18 and 100/94/106).
    post_break_weight
        Weight of the samples after the forecast fracture that eq. 35 as written counts
        (the load cell's ringing, the piston's surge once the specimen lets go). The
        headline e_max is over the test itself (hit → break); with weight 1 the least
        squares spent the drive's change on a surge it cannot hold back and traded the
        test's error for it. With the weight and ``test_weight`` together, measured on the
        development machines (table1, figure2, compact25, heavy45, longhose; 4 cases each,
        no scatter; identified models; e_max hit → break in % of the initial run after
        iterations 1/2/3, mean / median / worst over the 20 cases; scratch loop of ``hrt
        bench machines``' cases with the ratio test of the forecasts): ``test_weight`` 5
        and ``post_break_weight`` 1 (before) sensor-noise seed 0 38.3/28.0/23.7,
        26.7/19.4/19.5, 99/77/75, seed 1 43.5/31.1/24.4, 28.6/24.3/18.4, 100/101/100;
        5 and 0.05: seed 0 32.9/24.3/20.9, 26.8/20.4/16.3, 99/99/99, seed 1
        32.7/24.5/21.9, 26.8/21.4/18.6, 100/101/101; 25 and 0.05 (kept): seed 0
        33.1/19.0/19.1, 22.9/15.6/14.2, 99/73/73, seed 1 33.0/20.0/17.1, 21.6/15.5/13.9,
        100/85/64; 12 and 0.05: seed 0 32.2/21.0/19.1, 23.2/15.5/16.2, 99/99/81, seed 1
        33.0/19.9/19.2, 25.9/16.2/15.1, 100/97/97; 50 and 0.05: seed 0 33.7/21.0/20.9,
        21.6/14.1/12.9, 99/99/100, seed 1 33.5/20.7/22.5, 22.0/14.6/15.0, 100/101/101.
        Also measured with ``test_weight`` 25: weight 0.01 seed 0
        33.3/18.8/20.3, 21.9/14.6/14.2, 99/61/96, seed 1 32.8/20.5/20.3, 22.2/16.2/15.2,
        100/101/101; 0.15 seed 0 32.9/21.7/22.0, 22.5/16.6/16.1, 99/99/92, seed 1
        33.5/19.4/19.6, 21.7/14.0/15.9, 100/83/68.
    short_test_s
        A forecast test (impact → fracture) shorter than this has its samples' weight
        raised by ``short_test_s`` over its duration (at most :data:`SHORT_TEST_BOOST_MAX`
        times), and the samples after its fracture with it, when the last test's peak
        force is at most ``short_test_load_ratio`` of the stall force. A short test
        (0.6–1 ms: six to ten samples at 10 kHz) is a small part of the objective even at
        ``test_weight``, and the run-up's hundred samples win the trade; the headline
        e_max is the largest error over those few samples. Measured on the development
        machines (the bench's own loop over the 20 cases, the identified models of
        ``--seed 0`` unless said; e_max hit → break in % of the initial run after
        iterations 1/2/3, mean / median / worst; post-break overshoot median, m/s),
        0 → 8 ms: shot seed 0 25.1/19.6/17.9 → 24.7/18.7/17.7, 21.1/14.0/12.1 →
        21.1/13.4/10.0, 74/74/74 unchanged, overshoot 1.94/2.12/2.12 → 1.89/2.20/2.08;
        shot seed 1 24.7/18.9/16.8 → 23.3/17.8/15.6, 20.0/13.3/13.3 → 18.3/13.0/9.5,
        70/66/66 unchanged. Raising the test's weight alone gained more over the test
        (seed 0 24.5/17.6/16.3, 21.1/12.0/10.5; seed 1 23.3/16.9/14.9, 18.0/12.7/8.7) but
        spent it on the surge after the break, which hits the bump stops: overshoot median
        2.21/2.16/2.30 m/s, on longhose "45%-short" 1.52 → 2.40 m/s at iteration 3, and
        eq. 35 as written of the development machines' worst case 148/135/150 →
        204/212/192 %. With scatter (``hrt bench machines --scatter 5``, development
        machines; median over the draws of the worst case, median over all shots, shots
        after the first worse than the initial run) the kept change is neutral: seed 0
        96/91/84 % unchanged, 29.3/23.1/22.6 → 29.9/24.2/23.0 %, 2 → 2 of 200; seed 1
        100/77/81 % unchanged, 28.3/23.4/21.5 → 27.0/21.8/21.9 %, 2 → 2 of 200. Lengths
        (test alone, seed 0): 4 ms 24.8/19.3/17.2, 21.1/13.8/10.9;
        12 ms 24.4/17.5/16.4, 21.1/12.0/10.6; 16 ms with the boost up to 20 times
        24.7/17.2/16.9, 21.1/12.0/8.9. 0 turns it off.
    short_test_load_ratio
        Above this share of the stall force ``A(Ps − Pr)`` (the last test's measured peak,
        as ``nonlinear_load_ratio``) a short test keeps ``test_weight``. Near stall the
        forecast of a short test is least reliable, and the raised weight spends the
        change on what it gets wrong: on every case (test alone), shot seed 0 gave
        26.0/18.3/16.7, 17.7/12.4/10.5, 71/78/69 (compact25 "90%-short" 46/41/25 →
        70/78/49 %; with the boost up to 20 times its forecasts promised 11/5/2 % and
        the shots read 82/94/57 %). The measured peak of the 45 % cases reads 0.29–0.52
        of the stall force (a short test may break before the force settles; the 90 %
        cases 0.51–1.16), so at 0.5 (``nonlinear_load_ratio``) some of them keep the
        plain weight (test alone): 24.8/18.4/16.3, 21.1/12.8/10.5 (seed 0),
        23.8/18.3/15.5, 19.3/13.0/11.0 (shot seed 1), 27.4/19.6/16.2, 19.7/13.2/10.7
        (models and shots of seed 1, against 26.8/18.7/15.4, 17.2/12.6/9.3 at 0.6).
    timing_margin_s
        The full-weight region is widened by this on both sides (impact timing scatter).
    post_break_min_s
        The forecast counts at least this long after its fracture as test time (eq. 35):
        how long the load cell rings above the threshold changes from shot to shot
        (1.9–2.7 ms on the virtual machine), and samples the forecast does not count are
        free for the optimiser — the next e_max then sits there (docs/beyond-the-paper.md).
    gauss_newton_steps
        Largest number of Gauss–Newton steps (the Jacobian is recomputed for each; the
        solver stops earlier when a step lowers the objective by less than 2 %). With
        6 the solver stopped at the cap in 90 %-load cases, short of the problem's
        optimum. Measured on the development machines (``hrt bench machines`` cases,
        nominal, e_max hit → break in % of the initial run after iterations 1/2/3,
        mean / median / worst over the 20 cases), 6 → 10: sensor-noise seed 0
        39.3/30.7/26.8 → 38.3/27.7/25.3, 26.7/21.1/19.2 → 26.7/21.0/17.3, 104/77/76 →
        99/77/76; seed 1 43.6/38.8/29.7 → 43.5/36.9/29.2, 28.7/24.5/20.8 → 28.6/24.5/19.9,
        100/100/100 unchanged. 3 steps: worst 99/136/139 and 100/132/100.
    stall_scaling
        Exponent ``m`` of the load-dependent regularisation: λ_c and λ_Q are multiplied by
        ``(F/(A(Ps − Pr)) / 0.5)^m`` (clipped to 0.05–10) with the measured peak force:
        near stall the square-root orifice law (eq. 3, 18) is far from any linear model
        and the update must be more cautious; light loads allow a sharper update.
    select_regularisation
        Also solve with a much lighter regularisation and keep whichever has the
        smaller worst-case forecast over perturbed plants
        (:mod:`hrt_gui.learning.model_based.robust`).
    learning_gain
        Fraction of the optimal change that is applied (1: the full Newton-type step).
        Below 1 when tests scatter: a full step learns the last specimen's scatter as
        if it would repeat (stochastic ILC, e.g. Saab 2001, "A discrete-time stochastic
        learning control algorithm", IEEE TAC 46(6)).
    first_step_gain
        Learning gain of the first update from a drive that is constant over the profiling
        window (the initial run's), when the measured peak force is at most
        ``nonlinear_load_ratio`` of the stall force; multiplies ``learning_gain``. The
        first step, the largest, falls short: the plant's velocity change under it is
        smaller than the identified model's (the measured change regressed on the
        model's over the development machines' 20 cases: median slope 0.90; 0.90–1.07 on
        the 45 % cases, where the regularisation shortens the step as well;
        docs/beyond-the-paper.md §6, "A longer first step"). Measured (development
        machines, nominal, e_max hit → break in % of the initial run after iterations
        1/2/3, mean / median / worst over the 20 cases, the bench's own loop with the
        identified models of seed 0), 1 → 1.1: shot seed 0 27.7/20.5/18.7 →
        25.1/20.2/18.0, 23.2/16.0/12.6 → 21.1/14.7/12.1, 74/74/74 unchanged; seed 1
        27.9/19.6/17.1 → 24.7/18.9/16.8, 25.1/14.7/13.6 → 20.0/13.3/13.3, 70/66/66
        unchanged. With scatter (five draws; median over the draws of the worst case,
        median over all shots, shots after the first worse than the initial run):
        seed 0 96/91/84 → 96/91/84 %, 34.1/24.7/22.5 → 29.9/23.1/22.6 %, 2 → 2 of 200;
        seed 1 112/69/91 → 112/73/91 %, 32.2/22.1/19.0 → 27.6/22.2/19.3 %, 4 → 4 of 200.
        On every case (also above half the stall force) the first step is shorter still
        and the gain gains more nominally (seed 0 23.9/19.3/16.9, 19.1/14.3/12.2,
        72/71/66; seed 1 23.2/19.1/16.3, 18.1/14.3/12.0, 67/66/65), but with scatter the
        near-stall "90%-long" cases break down more often (seed 1 median of the worst
        104/194/98 %, 6 of 200 worse; seed 0 3 of 200). A gain of 1.15 on every step
        gave 23.6/22.9/18.9, 20.1/18.3/12.9, 71/71/71 (seed 0): worse after the first.
        On the first step of every case, 1.05 gave 25.3/19.2/17.3, 19.8/13.9/12.5,
        73/71/71 and 1.2 gave 24.1/21.2/17.4, 20.1/14.7/13.4, 70/70/67 (seed 0).
    minimax
        Exponent of the Lawson-type reweighting towards the largest forecast errors
        (0: plain least squares).
    event_alignment
        Read the record on the run-up-shifted clock (:func:`runup_shift`).
    plant
        Forecast model: "linear" (Figure 3, :mod:`~hrt_gui.learning.model_based.coupled_linear`),
        "nonlinear" (eq. 1–4, 29–31, :mod:`~hrt_gui.learning.model_based.coupled_nonlinear`) or
        "auto": the one that explains the last test better (after adaptation), except
        above ``nonlinear_load_ratio``.
    nonlinear_load_ratio
        With ``plant="auto"``: above this share of the stall force ``A(Ps − Pr)`` (the
        specimen's measured peak, :func:`~hrt_gui.signals.metrics.specimen_peak_force`)
        the nonlinear plant is used whatever the fit. The linear model's load factor
        r(c₁F) (eq. 18–19) is fitted where the load changes little between runs; an
        update that moves the drive under a near-stall load needs the orifice law's
        square root (eq. 3), and the fit of a constant-drive test cannot tell the two
        apart (measured on the virtual machine: 100 kN cases, iteration 1, 73 % with the
        fitted choice, 54 % with the nonlinear plant; held-out cases in docs).
    adapt
        Re-fit c₁ (and with ``adapt_spool_rate`` a spool rate limit) to the last test
        before the update (:func:`adapt_to_trial`).
    adapt_spool_rate
        Also fit a spool rate limit (pilot flow), where the drive of the last test asked
        for a faster spool inside the window. Off by default. On the family's development
        machines it lowered the worst case after iterations 2 / 3 (64 / 64 → 32 / 40 %,
        seed 0), nearly all of it on figure2, whose valve slews slowest of them (the fit
        found 80–100 /s, the valve's 80 /s); elsewhere the fitted limit stood for other
        model errors (table1 "45%-long": 30 /s, its valve 150 /s). On the held-out
        machines, run after that, the mean after iteration 3 went 11.8 → 13.8 % and
        14.1 → 15.2 % (seeds 0 / 1; slowvalve "45%-long" 9.9 → 24.7 %), so it stays off
        (docs/beyond-the-paper.md §6). On the earlier single virtual machine it did not
        help either.
    adapt_pressure
        With ``adapt``: also fit a factor on the nonlinear plant's pressure drop ``Ps − Pr``
        (its stall force, :meth:`~.coupled_nonlinear.CoupledNonlinear.with_pressure_scale`)
        to the last test. Near stall the velocity a force leaves, ``sqrt(1 − F/(A(Ps −
        Pr)))`` (eq. 3), is steep in the pressure drop, and the datasheet's supply
        pressure need not be the machine's. Off by default: measured on the development
        machines (``hrt bench machines``, 20 cases, e_max hit → break in % of the initial
        run after iterations 1/2/3) it moved the figures both ways: sensor-noise seed 0,
        mean 39.3/30.7/26.8 → 39.0/33.1/26.4, median 26.7/21.1/19.2 → 27.2/21.5/18.2,
        worst 104/77/76 → 99/99/99 (figure2 "90%-long" stopped improving); seed 1, mean
        43.6/38.8/29.7 → 44.2/35.9/27.4, median 28.7/24.5/20.8 → 32.2/22.7/19.2, worst
        100/100/100 → 100/101/100. The first iteration of the 90 % long cases, which the
        forecast misses most (table1 forecast 32 %, measured 90 %), is not helped.
    adapt_mass
        With ``adapt``: also fit a factor on the nonlinear plant's moving mass M to the last
        test (:data:`~.adaptation.MASS_CANDIDATES`, ω₂ and ζ₂₀ kept; see
        :func:`~.adaptation.adapt_to_trial` for why the identified mass is not the
        nonlinear plant's). Measured on the development machines (``hrt bench machines
        --machines table1,figure2,compact25,heavy45,longhose``, seeds 0–3; e_max hit →
        break in % of the initial run, the median after iterations 1/2/3): seed 0
        20.3/11.1/8.9 → 17.0/10.6/9.2, seed 1 15.1/10.8/9.3 → 13.5/10.4/8.7, seed 2
        18.9/10.6/9.4 → 16.7/10.0/10.0, seed 3 16.6/10.4/9.2 → 15.3/10.7/9.1; the worst
        case after iteration 1 unchanged (74/78/78/76 %); compact25 "90%-short" (identified
        mass 28 kg, 15 kg in its machine file) 46/7/11 → 8/6/11 % (seed 0).
        docs/beyond-the-paper.md §6, "The nonlinear plant's mass".
    robust_strength, robust_grip_m, robust_elongation
        Scenario spread for the expected-cost update (0 = nominal only): relative
        strength, grip position (m) and relative elongation at break. The nominal
        specimen and one specimen at ± each spread are forecast.
    c1
        Load influence factor of eq. 19 for the forecast model; ``None``: the model's.
    error_index
        Where the forecast reads the last test's model error ``v_measured − V[Y(w_k)]``
        (:mod:`.error_index`): ``"time"`` at the same instant, ``"elongation"`` inside the
        test at the same specimen elongation (after the fracture at the same time since
        it), ``"impact"`` held at the impact's value from the impact on. Default
        ``"elongation"`` since the weights of ``test_weight`` and ``post_break_weight``:
        measured on the development machines (scratch loop of ``hrt bench machines``' 20
        cases with the ratio test of the forecasts, e_max hit → break in % of the
        initial run after iterations 1/2/3, mean / median / worst), ``"time"`` →
        ``"elongation"`` seed 0 32.3/20.9/20.4 → 27.7/20.5/18.7, 22.9/15.6/14.5 →
        23.2/16.0/12.6, 99/73/73 → 74/74/74; seed 1 32.3/22.8/19.1 → 27.9/19.6/17.1,
        21.6/15.5/14.5 → 25.1/14.7/13.6, 100/85/64 → 70/66/66. With scatter (five
        draws, seed 0) the median over the draws of the worst case 100/95/98 →
        96/91/84 %, shots after the first worse than the initial run 4 → 2 of 200. The
        near-stall long tests gain most (table1 "90%-long" 61/24/22 → 43/17/13 %,
        heavy45 60/21/14 → 21/24/9 %, compact25 47/29/49 → 24/15/12 %); some short ones
        lose (figure2 "90%-short" 13/15/15 → 30/23/40 %). Elongation only on long
        near-stall tests (above half the stall force and 3 ms) gave 28.1/20.9/19.2,
        22.1/15.7/12.6, 74/74/74 and 27.0/20.4/17.3, 21.1/14.9/13.7, 70/66/66: no clear
        gain for a rule with two more thresholds. Before those weights (test 5, after the
        break 1) ``"time"`` was the default: there ``"elongation"`` made the first
        forecast of the strong long cases honest (table1 "90%-long" forecast 39 → 77 %,
        shot 88 → 75 %; heavy45 36 → 52 %, shot 104 → 82 %) but the set as a whole did
        not gain on both seeds: seed 0 39.3/30.7/26.8 → 45.9/36.8/24.3, 26.7/21.1/19.2 →
        35.7/28.8/17.6, 104/77/76 → 102/107/78; seed 1 43.6/38.8/29.7 → 33.5/28.8/28.0,
        28.7/24.5/20.8 → 24.7/20.6/20.3, 100/100/100 → 83/83/83. ``"impact"`` (seed 0)
        52.0/33.2/27.2, 34.3/24.7/24.1, 124/83/71.
    error_test_scale
        Factor on that model error between the forecast impact and fracture (1: all of
        it; below 1 trusts the model more inside the test). Measured (seed 0, as above)
        at 0.5: 44.0/32.7/26.9, 29.1/25.0/18.6, 102/98/95 — not kept.
    stall_minimax
        Exponent of the Lawson-type emphasis on the forecast test's samples with which an
        update whose least squares take no step is solved again
        (:func:`~hrt_gui.learning.model_based.solver.solve_update`; 0: off, the last drive
        is replayed). The re-solve is taken when it forecasts e_max over the test at least
        ``STALL_MINIMAX_GAIN`` (10 %) lower, and tried only when the model reproduces the
        last test (``REPLAY_MISMATCH``). Measured on the development machines (20 cases,
        mean / median / worst after iterations 1/2/3, the identified models of seed 0):
        shot seed 0 24.7/18.7/17.7, 21.1/13.4/10.0, 74/74/74 → 24.7/18.7/17.3,
        21.1/13.4/9.9, 74/74/74 (table1 "45%-short" 9.7 → 1.7 % after iteration 3); shot
        seed 1 23.3/17.8/15.6, 18.3/13.0/9.5, 70/66/66 → 23.3/17.8/14.9, 18.3/13.0/9.5,
        70/66/66 (longhose "90%-short" 26 → 12 %). Exponent 1: 17.5 and 16.2 after
        iteration 3; 3: 17.4 and 15.0; 4: 17.7 and 14.9. Without the check that the
        model reproduces the last test, figure2 "90%-long" went 74 → 79 % after
        iteration 3 (seed 0). Tried after every update, not only a stalled one, and
        taken on the same 10 % gain: 17.2 and 15.2 after iteration 3, the median of seed
        1 after iteration 3 9.5 → 11.0 % — not kept. For a forecast test shorter than
        ``short_test_s`` the re-solve splits the break between samples (figures in
        docs/beyond-the-paper.md §6, "A stalled short test").
    """

    change_penalty: float = 1e-3
    effort_penalty: float = 0.0
    q_penalty: float = 0.3
    q_cutoff_factor: float = 2.0
    outside_weight: float = 0.05
    before_weight: float = 1.0
    test_weight: float = 25.0
    post_break_weight: float = 0.05
    short_test_s: float = 8e-3
    short_test_load_ratio: float = 0.6
    timing_margin_s: float = 2e-4
    post_break_min_s: float = 2.5e-3
    gauss_newton_steps: int = 10
    minimax: float = 0.0
    learning_gain: float = 1.0
    first_step_gain: float = 1.1
    select_regularisation: bool = False
    stall_scaling: float = 0.0
    event_alignment: bool = True
    adapt: bool = True
    adapt_spool_rate: bool = False
    adapt_pressure: bool = False
    adapt_mass: bool = True
    plant: str = "auto"
    nonlinear_load_ratio: float = 0.5
    robust_strength: float = 0.0
    robust_grip_m: float = 0.0
    robust_elongation: float = 0.0
    c1: float | None = None
    error_index: str = "elongation"
    error_test_scale: float = 1.0
    stall_minimax: float = 2.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            flags = (
                "event_alignment",
                "adapt",
                "adapt_pressure",
                "adapt_mass",
                "gauss_newton_steps",
                "plant",
                "stall_scaling",
                "error_index",
            )
            if name in flags or name == "select_regularisation" or value is None:
                continue
            if not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
                raise InputError(f"must be a finite number >= 0, got {value!r}", location=name)
        if self.q_cutoff_factor <= 0:
            raise InputError("must be positive", location="q_cutoff_factor")
        if self.error_index not in ERROR_INDEXES:
            raise InputError(f"must be one of {', '.join(ERROR_INDEXES)}", location="error_index")
        if self.plant not in PLANTS:
            raise InputError(f"must be one of {', '.join(PLANTS)}", location="plant")
        if int(self.gauss_newton_steps) < 1:
            raise InputError("must be at least 1", location="gauss_newton_steps")

    def to_dict(self) -> dict[str, Any]:
        """Plain dictionary (JSON ready)."""
        return asdict(self)
