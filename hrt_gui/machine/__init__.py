"""The virtual high-rate machine: plant, specimens, sensors and test procedures.

Public API (what the rest of hrt_gui, the tests and the benchmarks may use)::

    from hrt_gui.machine import VirtualMachine, ElasticPlasticSpecimen, Variation
    vm = VirtualMachine.default()
    record = vm.run(drive, specimen, seed=0)

Procedures for the identification steps live in :mod:`hrt_gui.machine.procedures`. The
simulator's true parameters (:mod:`hrt_gui.machine.truth` and the file
``data/virtual_machine.toml``) are private to this package: identification and learning
code only ever see records, like with a real machine.
"""

from hrt_gui.machine.procedures import (
    TABLE1_CASES,
    calibration_runs,
    initial_specimen_test,
    shut_valve_test,
    specimen_test,
    square_wave_tests,
    standard_identification_set,
    table1_specimen,
)
from hrt_gui.machine.specimens import (
    ElasticPlasticSpecimen,
    RateSensitiveSpecimen,
    make_specimen,
)
from hrt_gui.machine.variation import Variation
from hrt_gui.machine.virtual_machine import DEFAULT_RATE_HZ, VirtualMachine

Specimen = ElasticPlasticSpecimen

__all__ = [
    "DEFAULT_RATE_HZ",
    "TABLE1_CASES",
    "ElasticPlasticSpecimen",
    "RateSensitiveSpecimen",
    "Specimen",
    "Variation",
    "VirtualMachine",
    "calibration_runs",
    "initial_specimen_test",
    "make_specimen",
    "shut_valve_test",
    "specimen_test",
    "square_wave_tests",
    "standard_identification_set",
    "table1_specimen",
]
