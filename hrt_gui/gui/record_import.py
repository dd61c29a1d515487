"""Preparing an imported record's display while its file is still being read (Qt-free).

Importing a long record means reading it, deriving velocity from the LVDT, simulating
the model overlay and reducing three curves for the screen. Done one after the other
that is a chain of seconds for 10 million samples; yet only the read needs the whole
file. :class:`PrepareWhileReading` observes the reader
(:class:`hrt_gui.io.hdf5.ReadObserver`) and, in one helper thread, derives the velocity
as soon as time and position are in, then computes the panel's overlay as soon as the
channels it needs are in — while the reader still decompresses the rest (h5py and the
compiled kernels release the GIL, and the machine has a second core).

Nothing is trusted early: :meth:`PrepareWhileReading.attach` hands the results to the
record only if the reader returned a record (so every check passed) holding exactly
the arrays and metadata they were computed from. Otherwise the import computes them
afterwards as it always did.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

from hrt_gui.gui import backend
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import FloatArray, Record, UniformTime

log = logging.getLogger(__name__)

#: Roles whose panel shows no model overlay of the record (the shut-valve panel fits
#: its own oscillation instead).
NO_OVERLAY_ROLES = frozenset({"shut_valve"})


class PartialRecord(UniformTime):
    """The channels of a record being read, with :class:`~hrt_gui.record.Record`'s
    attributes, so the display functions of :mod:`hrt_gui.gui.backend` accept it.

    Absent channels are ``None``. ``dt_s`` and ``sample_rate_Hz`` use Record's formulas.
    """

    def __init__(self, arrays: dict[str, FloatArray], metadata: dict[str, str]) -> None:
        self.time_s = arrays["time_s"]
        self.drive_V = arrays.get("drive_V")
        self.position_m = arrays.get("position_m")
        self.force_N = arrays.get("force_N")
        self.velocity_m_s = arrays.get("velocity_m_s")
        self.acceleration_m_s2 = arrays.get("acceleration_m_s2")
        self.metadata = metadata
        self.source = None


class PrepareWhileReading:
    """A :class:`~hrt_gui.io.hdf5.ReadObserver` preparing velocity and overlay early.

    Parameters
    ----------
    role, name
        The step the record is imported into and the overlay's name.
    model
        The model whose overlay the panel will show (``None``: velocity only).
    display
        Called in the helper thread with the finished overlay (the GUI reduces its
        curves for the screen there).

    Use as ``read_record(path, observer=prep)``, then ``prep.attach(record)`` and, in
    every case, ``prep.close()``.
    """

    def __init__(
        self,
        role: str,
        name: str,
        model: PlantModel | None,
        display: Callable[[backend.Overlay], Any] | None = None,
    ) -> None:
        self.role, self.name, self.model, self.display = role, name, model, display
        self._names: tuple[str, ...] = ()
        self._metadata: dict[str, str] = {}
        self._arrays: dict[str, FloatArray] = {}
        self._executor: ThreadPoolExecutor | None = None
        self._velocity: Future | None = None
        self._overlay: Future | None = None
        self._partial: PartialRecord | None = None

    # -- ReadObserver ----------------------------------------------------------------------
    def begin(self, metadata: dict[str, str], channels: tuple[str, ...]) -> None:
        """Remember what the record will hold."""
        self._metadata, self._names = dict(metadata), tuple(channels)

    def channel(self, name: str, values: FloatArray) -> None:
        """Keep the channel; start whatever it completes."""
        self._arrays[name] = values
        arrays = self._arrays
        if "time_s" not in arrays or arrays["time_s"].size < 2:
            return
        derived = "velocity_m_s" not in self._names
        if derived and self._velocity is None and "position_m" in arrays:
            rate = PartialRecord(arrays, self._metadata).sample_rate_Hz
            self._velocity = self._submit(backend.derive_velocity, arrays["position_m"], rate)
        if self._overlay is None and self._wants_overlay() and self._has_inputs():
            self._partial = PartialRecord(dict(arrays), self._metadata)
            self._overlay = self._submit(self._prepare_overlay, self._partial)

    def _wants_overlay(self) -> bool:
        return self.model is not None and self.role not in NO_OVERLAY_ROLES

    def _has_inputs(self) -> bool:
        needed = {"time_s", "drive_V", "position_m"}
        if self.role not in backend.NO_FORCE_ROLES:
            needed.add("force_N")
        if "velocity_m_s" in self._names:
            needed.add("velocity_m_s")
        return needed <= set(self._arrays)

    def _submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        if self._executor is None:
            # One thread: the overlay task queues behind the velocity it needs.
            self._executor = ThreadPoolExecutor(1, thread_name_prefix="hrt-import")
        return self._executor.submit(fn, *args)

    def _prepare_overlay(self, partial: PartialRecord) -> backend.Overlay:
        if self._velocity is not None:
            object.__setattr__(partial, "_gui_velocity", self._velocity.result())
        overlay = backend.step_overlay(self.role, self.name, self.model, partial)
        if self.display is not None:
            self.display(overlay)
        return overlay

    # -- results ---------------------------------------------------------------------------
    def attach(self, record: Record) -> bool:
        """Give ``record`` the prepared velocity and overlay if they were made from it.

        Returns whether the overlay was attached. Failures of the early work are logged
        and leave the record as it is (the caller then computes what is missing).
        """
        if not self._belongs_to(record):
            return False
        try:
            if self._velocity is not None and record.velocity_m_s is None:
                object.__setattr__(record, "_gui_velocity", self._velocity.result())
            if self._overlay is None:
                return False
            self._overlay.result()
        except Exception:  # e.g. a parameter combination the model rejects: shown later
            log.debug("early import work failed", exc_info=True)
            return False
        cached = getattr(self._partial, "_gui_overlay", None)
        if cached is None:
            return False
        object.__setattr__(record, "_gui_overlay", cached)
        return True

    def _belongs_to(self, record: Record) -> bool:
        if dict(record.metadata) != self._metadata:
            return False
        channels = record.channels()
        if set(channels) != set(self._names):
            return False
        return all(channels[name] is values for name, values in self._arrays.items())

    def close(self) -> None:
        """Stop: drop work not yet started, wait for the running task, join the thread."""
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None
