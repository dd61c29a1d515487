"""Tables of docs/machine.md for the machine family: ``python -m benchmarks.family_table``.

Per shipped machine: the Section 4.3 identification from its simulated tests and its
operator's datasheet (fit figures; identified vs. true ω₂, ζ₂₀, valve ω₁ and delay), and
the fracture detector's largest break error over the four specimen cases at 50, 10 and
2 kHz (the same runs as ``tests/machine/test_fracture_on_the_family.py``). The truth
columns read the truth files: this is a report about the simulator, above the library.
"""

from __future__ import annotations

import datetime as _dt
import math

from hrt_gui.datasheets import load_datasheet
from hrt_gui.identification import identify
from hrt_gui.machine import family
from hrt_gui.machine.truth import MachineTruth, shipped_truth_path
from hrt_gui.model.linear import actuator_zeta20
from hrt_gui.model.parameters import MachineParameters
from hrt_gui.signals.fracture import detect_fracture


def _core_parameters(t: MachineTruth) -> MachineParameters:
    """The truth in the datasheet format (linearised supply), for eq. 15's ζ₂₀ of leakage."""
    keys = ("A1", "A2", "M", "B", "V10", "V20", "Ps0", "Pr", "cl", "Kv")
    data = {key: getattr(t, key) for key in keys}
    data["d_acc"] = t.polytropic_exponent * t.Ps0 * t.A1 / t.gas_volume
    data |= {"drive_full_scale": t.drive_full_scale, "delay": t.delay}
    data |= {"omega1": t.omega1, "zeta1": t.zeta1}
    return MachineParameters.from_dict(data)


def identification_rows() -> list[str]:
    rows = [
        "| machine | held out | fit cal / shut / square / specimen % | ω₂ id / true (rad/s) |"
        " ζ₂₀ id / of leakage (eq. 15) | ω₁ id / true (rad/s) | δ id / true (ms) |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in family.members():
        records = family.identification_set(m.name, seed=0)
        result = identify(
            load_datasheet(m.name),
            records["calibration"],
            records["shut_valve"][0],
            records["square_wave"],
            records["specimen"],
            specimen_velocities_m_s=records["specimen_velocities"],
        )
        t = MachineTruth.from_toml(shipped_truth_path(m.name))
        k = t.B / (0.5 * (t.V10 + t.V20))
        w2 = math.sqrt(2.0 * k * t.area**2 / t.M)  # eq. 15, linearised at mid stroke
        fits = " / ".join(
            f"{result.fits[s].fit_percent:.1f}"
            for s in ("calibration", "shut_valve", "square_wave", "specimen")
        )
        model = result.model
        z20 = actuator_zeta20(_core_parameters(t))
        delay = f"{model.delay * 1e3:.2f} / {t.delay * 1e3:.2f}"
        rows.append(
            f"| {m.name} | {'yes' if m.held_out else 'no'} | {fits} |"
            f" {model.omega2:.0f} / {w2:.0f} | {model.zeta20:.3f} / {z20:.3f} |"
            f" {model.omega1:.0f} / {t.omega1:.0f} | {delay} |"
        )
    return rows


def detector_rows() -> list[str]:
    rows = [
        "| machine | worst break error 50 kHz (ms) | 10 kHz | 2 kHz | worst hit error 10 kHz |",
        "|---|---|---|---|---|",
    ]
    for i, m in enumerate(family.members()):
        vm = m.machine()
        worst = {50_000: 0.0, 10_000: 0.0, 2_000: 0.0}
        worst_hit = 0.0
        for j, case in enumerate(m.cases):
            drive, specimen = family.case_drive_and_specimen(vm, case)
            record, truth = vm.run_with_truth(
                drive, specimen, seed=40 + 4 * i + j, log_rate_Hz=50_000.0
            )
            for rate in worst:
                step = 50_000 // rate
                for phase in range(0, step, max(1, step // 5)):
                    ev = detect_fracture(record.time_s[phase::step], record.force_N[phase::step])
                    worst[rate] = max(worst[rate], abs(ev.break_s - truth.break_s))
                    if rate == 10_000:
                        worst_hit = max(worst_hit, abs(ev.hit_s - truth.hit_s))
        rows.append(
            f"| {m.name} | {worst[50_000] * 1e3:.3f} | {worst[10_000] * 1e3:.3f} |"
            f" {worst[2_000] * 1e3:.3f} | {worst_hit * 1e3:.3f} |"
        )
    return rows


def main() -> None:
    print(f"measured {_dt.datetime.now(_dt.UTC):%Y-%m-%d} with python -m benchmarks.family_table")
    print()
    print("\n".join(identification_rows()))
    print()
    print("\n".join(detector_rows()))


if __name__ == "__main__":
    main()
