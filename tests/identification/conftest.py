"""Shared, session-scoped virtual-machine records for the identification tests.

The virtual machine's records are simulated once per session: the standard
identification set of Section 4.3 (seed 0) and held-out records (other seeds, other
velocities and specimen strengths) that no fit sees. Identification starts from the
operator's datasheet (``load_reference_machine()``), never from the VM's truth.
"""

from __future__ import annotations

import pytest

from hrt_gui.identification import Identification, identify
from hrt_gui.model.parameters import load_reference_machine
from hrt_gui.record import Record

#: Held-out specimen tests: (velocity m/s, breaking force N) between and beside Table 1's.
HELD_OUT_SPECIMEN_CASES = [(2.5, 75e3), (3.75, 50e3), (3.75, 100e3), (5.0, 75e3)]
#: Held-out square-wave mean velocities (the standard set uses 1, 2.5 and 5 m/s).
HELD_OUT_SQUARE_WAVE_M_S = (1.75, 3.75)
#: Test velocities of the standard set's specimen records (TABLE1_CASES order).
STANDARD_SPECIMEN_VELOCITIES = [2.5, 2.5, 5.0, 5.0]


@pytest.fixture(scope="session")
def vm():
    from hrt_gui.machine.virtual_machine import VirtualMachine

    return VirtualMachine.default()


@pytest.fixture(scope="session")
def standard_set(vm) -> dict[str, list[Record]]:
    from hrt_gui.machine.procedures import standard_identification_set

    return standard_identification_set(vm, seed=0)


@pytest.fixture(scope="session")
def held_out(vm) -> dict[str, list]:
    from hrt_gui.machine import procedures

    return {
        "square_wave": procedures.square_wave_tests(vm, HELD_OUT_SQUARE_WAVE_M_S, seed=500),
        "specimen": [
            procedures.initial_specimen_test(vm, v, f, seed=600 + i)
            for i, (v, f) in enumerate(HELD_OUT_SPECIMEN_CASES)
        ],
        "specimen_velocities": [v for v, _ in HELD_OUT_SPECIMEN_CASES],
    }


@pytest.fixture(scope="session")
def identified(standard_set) -> Identification:
    return identify(
        load_reference_machine(),
        standard_set["calibration"],
        standard_set["shut_valve"][0],
        standard_set["square_wave"],
        standard_set["specimen"],
        specimen_velocities_m_s=STANDARD_SPECIMEN_VELOCITIES,
    )
