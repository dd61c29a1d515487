"""The virtual high-rate machine: play a drive signal, get the record a controller would log.

:class:`VirtualMachine` wraps the truth parameters (:mod:`hrt_gui.machine.truth`), the
compiled plant (:mod:`hrt_gui.machine.plant`) and the sensors. Its records look like a
real controller's: time from 0, the commanded drive, LVDT position (noise, quantisation)
and load-cell force (noise, quantisation); a velocity or acceleration channel only if such
a sensor is fitted in the truth file. Every run is reproducible from its ``seed``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hrt_gui.errors import InputError, UnsafeDriveError
from hrt_gui.machine.plant import CHANNELS, initial_state, integrate
from hrt_gui.machine.specimens import ElasticPlasticSpecimen, no_specimen_vector
from hrt_gui.machine.truth import (
    SHIPPED_MACHINES,
    MachineTruth,
    default_truth_path,
    pack_machine,
    shipped_truth_path,
)
from hrt_gui.machine.variation import Realisation, Variation, draw
from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.record import DriveSignal, FloatArray, Record
from hrt_gui.validation import check_sample_count

#: The controller's default logging and drive rate, Hz.
DEFAULT_RATE_HZ = 10_000.0
#: Drives (V) of the vendor's velocity calibration (both directions, denser near zero).
CALIBRATION_DRIVES_V = (0.1, 0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0)
#: The vendor's calibration measures the mean velocity over this window (s) of a
#: constant-drive run, the part of the run-up where a specimen is normally hit.
CALIBRATION_WINDOW_S = (0.030, 0.042)
#: ... but ends it before the piston comes this close (m) to the bump stops.
CALIBRATION_MARGIN_M = 0.05
#: Velocity calibrations already measured, per machine (the truth is frozen and hashable):
#: every ``VirtualMachine.default()`` shares one table instead of re-running 25 runs.
_CALIBRATIONS: dict[MachineTruth, CalibrationTable] = {}
#: Tolerance on "drive beyond full scale" (V): rounding in drive files.
FULL_SCALE_TOLERANCE_V = 1e-9


@dataclass(frozen=True)
class Simulation:
    """Noise-free true response of one run (for diagnostics and tests, not for identification)."""

    time_s: FloatArray
    drive_V: FloatArray
    channels: dict[str, FloatArray]
    realisation: Realisation
    start_position_m: float


class VirtualMachine:
    """A simulated high-rate machine (by default the 100 kN / 20 m/s Table 1 machine).

    Parameters
    ----------
    truth
        The simulator's physical parameters.
    source
        Where they came from (file path), for metadata.
    """

    def __init__(self, truth: MachineTruth, source: str | None = None) -> None:
        self._truth = truth
        self.source = source

    # -- construction --------------------------------------------------------------------
    @classmethod
    def default(cls) -> VirtualMachine:
        """The shipped reference machine (``hrt_gui/machine/data/virtual_machine.toml``)."""
        path = default_truth_path()
        return cls(MachineTruth.from_toml(path), str(path.name))

    @classmethod
    def shipped(cls, name: str) -> VirtualMachine:
        """A machine shipped with hrt_gui, by name (see :func:`hrt_gui.machine.family.members`).

        ``"figure2"`` is the look-alike of the real machine of the paper's Figure 2
        (``hrt_gui/machine/data/figure2_machine.toml``); see :meth:`figure2`.
        """
        path = shipped_truth_path(name)
        return cls(MachineTruth.from_toml(path), str(path.name))

    @classmethod
    def figure2(cls) -> VirtualMachine:
        """The Figure 2 machine: a plausible real 100 kN-class machine with long hoses.

        The default machine is calibrated to the paper's Section 6 *simulator* (Table 1);
        the paper's Figure 2 is an experiment on a real, different machine (softer oil
        columns, slower valve with ~3 ms delay, lightly damped run-up). This machine
        reproduces that figure's run-up settling, velocity dip and loading period with
        :func:`hrt_gui.machine.procedures.figure2_test`.
        """
        return cls.shipped("figure2")

    @classmethod
    def from_file(cls, path: str | Path) -> VirtualMachine:
        """A machine from a truth file in the format of the shipped ones.

        ``path`` may also be the name of a shipped machine (a key of
        :data:`~hrt_gui.machine.truth.SHIPPED_MACHINES`, e.g. ``"figure2"``) when no file
        of that name exists.
        """
        if isinstance(path, str) and path in SHIPPED_MACHINES and not Path(path).exists():
            return cls.shipped(path)
        return cls(MachineTruth.from_toml(path), str(path))

    # -- what an operator can see on the machine -----------------------------------------
    @property
    def name(self) -> str:
        """Machine name (for metadata)."""
        return self._truth.name

    @property
    def drive_full_scale_V(self) -> float:
        """Drive voltage of full spool opening, V."""
        return self._truth.drive_full_scale

    @property
    def start_position_m(self) -> float:
        """Default start position of the piston (LVDT reading), m."""
        return self._truth.start_position

    @property
    def stroke_limits_m(self) -> tuple[float, float]:
        """Positions (m) at which the end-of-stroke bump stops engage."""
        return -self._truth.bump_stop_start, self._truth.bump_stop_start

    # -- simulation ------------------------------------------------------------------------
    def check_drive(self, drive: DriveSignal) -> None:
        """Refuse a drive beyond full scale (:class:`UnsafeDriveError`)."""
        fs = self._truth.drive_full_scale
        over = np.flatnonzero(np.abs(drive.drive_V) > fs + FULL_SCALE_TOLERANCE_V)
        if over.size:
            i = int(over[0])
            raise UnsafeDriveError(
                f"drive {drive.drive_V[i]:.6g} V is beyond the full scale of ±{fs:g} V",
                drive.source,
                f"sample {i}",
            )

    def simulate(
        self,
        drive: DriveSignal,
        specimen: ElasticPlasticSpecimen | None = None,
        *,
        seed: int = 0,
        log_rate_Hz: float | None = None,
        variation: Variation | None = None,
        start_position_m: float | None = None,
        internal_step_s: float | None = None,
    ) -> Simulation:
        """True (noise-free) response to ``drive``; see :meth:`run` for the parameters.

        ``internal_step_s`` overrides the integrator's largest step (accuracy studies).
        """
        self.check_drive(drive)
        rate = float(log_rate_Hz) if log_rate_Hz is not None else drive.sample_rate_Hz
        if not math.isfinite(rate) or rate <= 0:
            raise InputError(f"log rate must be positive, got {log_rate_Hz!r}")
        var_rng, _ = _streams(seed)
        real = draw(variation, var_rng)
        truth = self._truth
        start = truth.start_position if start_position_m is None else float(start_position_m)
        lo, hi = self.stroke_limits_m
        if not lo < start < hi:
            raise InputError(
                f"start position {start:g} m lies outside the bump stops ({lo:g}, {hi:g}) m"
            )
        start += real.start_offset_m
        pm = pack_machine(truth, delay_s=truth.delay + real.start_delay_s)
        if specimen is None:
            ps = no_specimen_vector()
        else:
            varied = _vary_specimen(specimen, real)
            ps = varied.pack(start - real.start_offset_m + real.grip_offset_m)
        duration = drive.time_s[-1] - drive.time_s[0]
        log_dt = 1.0 / rate
        n_log = math.floor(duration / log_dt + 1e-6) + 1
        step = truth.internal_step if internal_step_s is None else float(internal_step_s)
        n_sub = max(1, math.ceil(log_dt / step - 1e-9))
        out = integrate(
            initial_state(pm, start),
            pm,
            ps,
            np.ascontiguousarray(drive.drive_V, dtype=np.float64),
            drive.dt_s,
            n_log,
            log_dt,
            n_sub,
        )
        time_s = np.arange(n_log) * log_dt
        if n_log == drive.n_samples and abs(log_dt - drive.dt_s) <= 1e-9 * log_dt:
            drive_log = drive.drive_V.copy()
        else:
            drive_log = np.interp(time_s, drive.time_s - drive.time_s[0], drive.drive_V)
        channels = {name: out[:, i].copy() for i, name in enumerate(CHANNELS)}
        return Simulation(time_s, drive_log, channels, real, start)

    def run(
        self,
        drive: DriveSignal,
        specimen: ElasticPlasticSpecimen | None = None,
        *,
        seed: int = 0,
        log_rate_Hz: float | None = None,
        variation: Variation | None = None,
        start_position_m: float | None = None,
    ) -> Record:
        """Play ``drive`` (from rest at the start position) and log the test.

        Parameters
        ----------
        drive
            Drive signal; its first sample is played at t = 0 (before it the valve holds
            at 0 V). Values beyond ±full scale raise :class:`UnsafeDriveError`.
        specimen
            Specimen in the grips, or ``None`` for a run without specimen.
        seed
            Seeds sensor noise and the variation draw: equal seeds give equal records.
        log_rate_Hz
            Logging rate, Hz; the drive's own rate by default.
        variation
            Test-to-test scatter, off (``None``) by default.
        start_position_m
            Start position of the piston, m (default: the machine's).

        Returns
        -------
        Record
            Time from 0 s, drive (V), LVDT position (m), load-cell force (N), and velocity
            or acceleration only where the machine has such a sensor.
        """
        sim = self.simulate(
            drive,
            specimen,
            seed=seed,
            log_rate_Hz=log_rate_Hz,
            variation=variation,
            start_position_m=start_position_m,
        )
        return self._record(sim, specimen, seed, variation, start_position_m)

    def run_with_truth(
        self,
        drive: DriveSignal,
        specimen: ElasticPlasticSpecimen,
        *,
        seed: int = 0,
        log_rate_Hz: float | None = None,
        variation: Variation | None = None,
        start_position_m: float | None = None,
    ) -> tuple[Record, SpecimenEvents]:
        """:meth:`run`, plus the true instants of the specimen's hit and fracture.

        For tests of event detectors only: the instants come from the simulator's
        specimen state, which a real machine does not report, so learning and
        identification code never call this (``tests/machine/test_boundary.py``).
        """
        sim = self.simulate(
            drive,
            specimen,
            seed=seed,
            log_rate_Hz=log_rate_Hz,
            variation=variation,
            start_position_m=start_position_m,
        )
        record = self._record(sim, specimen, seed, variation, start_position_m)
        return record, specimen_events(sim)

    def _record(
        self,
        sim: Simulation,
        specimen: ElasticPlasticSpecimen | None,
        seed: int,
        variation: Variation | None,
        start_position_m: float | None,
    ) -> Record:
        """The record a controller logs of ``sim``: sensor noise and quantisation."""
        truth = self._truth
        nominal_start = truth.start_position if start_position_m is None else start_position_m
        _, noise_rng = _streams(seed)
        n = sim.time_s.size
        position = _sense(
            sim.channels["position_m"], truth.lvdt_noise, truth.lvdt_resolution, noise_rng
        )
        force = _sense(
            sim.channels["load_cell_N"],
            truth.load_cell_noise,
            truth.load_cell_resolution,
            noise_rng,
        )
        acceleration = velocity = None
        if truth.accelerometer:
            acceleration = sim.channels["acceleration_m_s2"] + truth.accelerometer_noise * (
                noise_rng.standard_normal(n)
            )
        if truth.velocity_sensor:
            velocity = sim.channels["velocity_m_s"] + truth.velocity_noise * (
                noise_rng.standard_normal(n)
            )
        metadata = {
            "machine": self.name,
            "generator": "hrt_gui virtual machine",
            "seed": str(seed),
            "specimen": specimen.describe() if specimen is not None else "none",
            "variation": variation.describe() if variation is not None else "off",
            "start_position_m": f"{nominal_start:.6g}",
        }
        return Record(
            sim.time_s,
            sim.drive_V,
            position,
            force,
            velocity_m_s=velocity,
            acceleration_m_s2=acceleration,
            metadata=metadata,
            source="virtual machine",
        )

    # -- the vendor's velocity calibration -------------------------------------------------
    def calibration_table(self) -> CalibrationTable:
        """Steady-state drive → velocity table of the machine's controller (both directions).

        Like a vendor's calibration it is measured: constant-drive runs without specimen
        (noise-free, as the vendor averages many runs), the mean velocity over
        :data:`CALIBRATION_WINDOW_S` of the run-up, or over the 10 ms before the piston
        comes within :data:`CALIBRATION_MARGIN_M` of the stops at high drives.
        """
        table = _CALIBRATIONS.get(self._truth)
        if table is None:
            drives = [0.0]
            for d in CALIBRATION_DRIVES_V:
                drives += [d, -d]
            drives.sort()
            velocities = [self._calibration_velocity(d) for d in drives]
            table = CalibrationTable(np.array(drives), np.maximum.accumulate(np.array(velocities)))
            _CALIBRATIONS[self._truth] = table
        return table

    def _calibration_velocity(self, drive_V: float) -> float:
        if drive_V == 0.0:
            return 0.0
        t0, t1 = CALIBRATION_WINDOW_S
        rate = DEFAULT_RATE_HZ
        drive = DriveSignal.uniform(np.full(int(t1 * rate) + 1, drive_V), rate)
        start = self.start_position_m if drive_V > 0 else -self.start_position_m
        sim = self.simulate(drive, start_position_m=start)
        y = sim.channels["position_m"]
        t = sim.time_s
        lo, hi = self.stroke_limits_m
        inside = y < hi - CALIBRATION_MARGIN_M if drive_V > 0 else y > lo + CALIBRATION_MARGIN_M
        end = int(np.flatnonzero(~inside)[0]) - 1 if not inside.all() else t.size - 1
        end = min(end, round(t1 * rate))
        begin = max(round(t0 * rate), end - round((t1 - t0) * rate))
        if end - begin < int(0.002 * rate):  # reached the stops too early: take the last 5 ms
            begin = max(1, end - int(0.005 * rate))
        return float((y[end] - y[begin]) / (t[end] - t[begin]))

    def constant_drive(
        self, velocity_m_s: float, duration_s: float = 0.075, rate_Hz: float = DEFAULT_RATE_HZ
    ) -> DriveSignal:
        """The paper's initial drive: constant, from the steady-state calibration (Section 2)."""
        if not (math.isfinite(velocity_m_s) and math.isfinite(duration_s) and duration_s > 0):
            raise InputError("velocity and duration must be finite, duration positive")
        if not (math.isfinite(rate_Hz) and rate_Hz > 0):
            raise InputError(f"rate must be positive, got {rate_Hz!r}")
        # Rounded to 1 µV, far below a 16-bit DAC step (0.3 mV): a readable level.
        level = round(float(self.calibration_table().drive(velocity_m_s)), 6)
        if abs(level) > self.drive_full_scale_V:
            raise InputError(
                f"velocity {velocity_m_s:g} m/s needs {level:.3g} V, beyond the full scale"
                f" of ±{self.drive_full_scale_V:g} V"
            )
        n = round(check_sample_count(duration_s * rate_Hz, "the drive", "duration")) + 1
        return DriveSignal.uniform(
            np.full(n, level),
            rate_Hz,
            {"drive": f"constant {level:.6g} V for {velocity_m_s:g} m/s (calibration table)"},
        )


@dataclass(frozen=True)
class SpecimenEvents:
    """True instants of a specimen test, from the simulator's specimen state (test-only).

    Attributes
    ----------
    hit_s
        First instant the specimen carries force (the grips take it), s; NaN if never.
    break_s
        Instant the fracture damage passes one half (the specimen force is then half
        gone; the collapse takes ``fracture_time_s``, 50 µs by default), s; NaN if the
        specimen did not break.
    """

    hit_s: float
    break_s: float


def specimen_events(sim: Simulation) -> SpecimenEvents:
    """Hit and break instants of a simulated run, interpolated between logged samples."""
    t = sim.time_s
    return SpecimenEvents(
        hit_s=_first_crossing(t, sim.channels["specimen_N"], 0.0),
        break_s=_first_crossing(t, sim.channels["damage"], 0.5),
    )


def _first_crossing(t: FloatArray, x: FloatArray, level: float) -> float:
    """First instant ``x`` rises above ``level`` (linear interpolation), NaN if never."""
    above = np.flatnonzero(x > level)
    if above.size == 0:
        return math.nan
    i = int(above[0])
    if i == 0:
        return float(t[0])
    x0, x1 = float(x[i - 1]), float(x[i])
    return float(t[i - 1] + (t[i] - t[i - 1]) * (level - x0) / (x1 - x0))


def _streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Independent generators for the variation draw and the sensor noise of one seed."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}")
    a, b = np.random.SeedSequence(int(seed)).spawn(2)
    return np.random.default_rng(a), np.random.default_rng(b)


def _sense(
    value: FloatArray, noise: float, resolution: float, rng: np.random.Generator
) -> FloatArray:
    """A sensor reading: additive Gaussian noise, then the ADC's quantisation."""
    reading = value + noise * rng.standard_normal(value.size)
    if resolution > 0:
        reading = np.round(reading / resolution) * resolution
    return reading


def _vary_specimen(specimen: ElasticPlasticSpecimen, real: Realisation) -> ElasticPlasticSpecimen:
    """The specimen with this run's strength and elongation scatter applied."""
    if real.strength_factor == 1.0 and real.elongation_factor == 1.0:
        return specimen
    force = specimen.breaking_force_N * real.strength_factor
    elastic = force / specimen.stiffness_N_m
    elongation = max(specimen.elongation_at_break_m * real.elongation_factor, elastic * 1.05)
    return specimen.with_changes(breaking_force_N=force, elongation_at_break_m=elongation)
