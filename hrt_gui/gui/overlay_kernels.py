"""Single-pass compiled versions of the overlay computations, for long records.

Used only by the application's model/plant overlays (:mod:`hrt_gui.gui.backend`,
:mod:`hrt_gui.gui.plots`, the record import of :mod:`hrt_gui.gui.main_window`), so they
sit beside that code rather than in :mod:`hrt_gui.signals`; Qt-free all the same (numpy,
scipy and numba only), so the core's modules could take them up should they ever need them.

The reference implementations are NumPy/scipy pipelines
(:func:`hrt_gui.model.linear_plant.simulate_linear` for Figure 3,
:func:`hrt_gui.signals.filters.velocity_from_position` and ``zero_phase_lowpass`` for
the LVDT velocity of Section 2, :func:`hrt_gui.signals.fit.nrmse_fit`,
:func:`hrt_gui.gui.plots.envelope`): every stage makes a full-length temporary, so a
10-million-sample record streams hundreds of megabytes through memory per stage (and,
on a machine where fresh memory is slow to map, pays for every new array). The
functions here compute the same numbers, operation for operation, sample by sample in
compiled loops writing into one buffer (numba, through :func:`hrt_gui._jit.njit`, which
also releases the GIL so the GUI thread keeps running).
``tests/gui/test_overlay_kernels.py`` checks them against the references.

These are fast paths, not second definitions: the references stay the
definition of the model and the filters, and a change there fails that test until
the kernel follows.

Without numba the loops would run as plain Python, far slower than NumPy; callers then
use the references instead (:data:`AVAILABLE` is False).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from hrt_gui._jit import HAVE_COMPILED, njit
from hrt_gui.errors import InputError
from hrt_gui.model.discrete import delay_samples, pole_mapped
from hrt_gui.model.linear import force_factor
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import FloatArray
from hrt_gui.signals.filters import DEFAULT_VELOCITY_CUTOFF_HZ, velocity_filter_sos
from hrt_gui.signals.fit import fit_from_sums

#: Whether the compiled kernels are in use (numba importable, or a bundle's AOT kernels).
AVAILABLE = HAVE_COMPILED


@njit
def _plant_loop(
    drive: FloatArray,
    force: FloatArray,
    use_force: bool,
    w0: float,
    td: int,
    valve: FloatArray,
    actuator: FloatArray,
    table_x: FloatArray,
    table_y: FloatArray,
    load: FloatArray,
    out: FloatArray,
) -> None:
    """Figure 3 sample by sample; the stages and their arithmetic as in ``simulate_linear``.

    ``valve`` and ``actuator`` are ``[b, a1, a2, z0, z1]`` (coefficients and the initial
    state of :func:`scipy.signal.lfilter`'s transposed direct form II); ``load`` is
    ``[c1, A (Ps - Pr), T_s, 2 ζ₂ ω₂, M, ω₂²]``.
    """
    vb, va1, va2, vz0, vz1 = valve[0], valve[1], valve[2], valve[3], valve[4]
    ab, aa1, aa2, az0, az1 = actuator[0], actuator[1], actuator[2], actuator[3], actuator[4]
    c1, stall, ts, damping, mass, omega2_sq = load[0], load[1], load[2], load[3], load[4], load[5]
    m = table_x.size
    low = (table_y[1] - table_y[0]) / (table_x[1] - table_x[0])
    high = (table_y[m - 1] - table_y[m - 2]) / (table_x[m - 1] - table_x[m - 2])
    k = 0
    previous = force[0] if use_force else 0.0
    for i in range(drive.size):
        # D(z), eq. 24-25: the drive before t = 0 is the initial drive.
        x = w0 if i < td else drive[i - td]
        # V(z), eq. 23.
        spool = vb * x + vz0
        vz0 = vz1 - va1 * spool
        vz1 = -va2 * spool
        # Calibration table (Section 3.3), continued linearly beyond its ends.
        if spool < table_x[0]:
            xv = table_y[0] + low * (spool - table_x[0])
        elif spool > table_x[m - 1]:
            xv = table_y[m - 1] + high * (spool - table_x[m - 1])
        elif spool == table_x[m - 1]:
            xv = table_y[m - 1]
        else:
            while k > 0 and spool < table_x[k]:
                k -= 1
            while k < m - 2 and spool >= table_x[k + 1]:
                k += 1
            slope = (table_y[k + 1] - table_y[k]) / (table_x[k + 1] - table_x[k])
            xv = slope * (spool - table_x[k]) + table_y[k]
        if use_force:
            f = force[i]
            # r(c1 F), eq. 18-19, clipped at 1 % as force_factor does.
            ratio = 1.0 - c1 * f / stall
            xv *= math.sqrt(ratio if ratio > 0.01 else 0.01)
            # Force path, eq. 16 with the Euler numerator of eq. 21.
            xv -= ((f - previous) / ts + damping * f) / mass / omega2_sq
            previous = f
        # A(z), eq. 22.
        u = ab * xv + az0
        az0 = az1 - aa1 * u
        az1 = -aa2 * u
        out[i] = u


def _filter_state(section, initial: float) -> np.ndarray:
    zi = signal.lfilter_zi([section.b], section.denominator) * initial
    return np.array([section.b, section.a1, section.a2, zi[0], zi[1]])


def simulate_linear_fast(
    model: PlantModel,
    drive_V: FloatArray,
    force_N: FloatArray | None,
    sample_time_s: float,
    operating_velocity_m_s: float,
    *,
    c1: float | None = None,
    initial_drive_V: float | None = None,
    out: FloatArray | None = None,
) -> FloatArray:
    """The velocity of :func:`~hrt_gui.model.linear_plant.simulate_linear`, in one pass.

    Same arguments, except that ``force_N=None`` stands for a zero force (the steps
    recorded without specimen) and skips the force stages, which then change nothing;
    ``out`` (contiguous, one value per sample) receives the result if given.
    """
    drive = np.ascontiguousarray(drive_V, dtype=np.float64)
    force = None if force_N is None else np.ascontiguousarray(force_N, dtype=np.float64)
    ts = float(sample_time_s)
    if drive.ndim != 1 or drive.size < 1 or (force is not None and force.shape != drive.shape):
        raise InputError("drive and force must be non-empty 1-D arrays of equal length")
    if not (np.isfinite(ts) and ts > 0):
        raise InputError(f"sample time must be positive, got {sample_time_s!r}")
    if out is not None and out.shape != drive.shape:
        raise InputError("the output buffer must have one value per sample")
    c1_value = model.c1_at(operating_velocity_m_s) if c1 is None else float(c1)
    machine = model.machine
    zeta2 = model.zeta2(operating_velocity_m_s)
    w0 = float(drive[0] if initial_drive_V is None else initial_drive_V)
    f0 = 0.0 if force is None else float(force[0])
    steady_input = float(
        model.calibration.velocity(w0)
        * force_factor(f0, c1_value, machine.area, machine.pressure_drop)
        - 2.0 * zeta2 * f0 / (machine.M * model.omega2)
    )
    valve = _filter_state(pole_mapped(model.omega1, model.zeta1, ts), w0)
    actuator = _filter_state(pole_mapped(model.omega2, zeta2, ts), steady_input)
    load = np.array(
        [
            c1_value,
            machine.area * machine.pressure_drop,
            ts,
            2.0 * zeta2 * model.omega2,
            machine.M,
            model.omega2**2,
        ]
    )
    out = np.empty_like(drive) if out is None else out
    _plant_loop(
        drive,
        drive if force is None else force,
        force is not None,
        w0,
        delay_samples(model.delay, ts),
        valve,
        actuator,
        np.ascontiguousarray(model.calibration.drive_V, dtype=np.float64),
        np.ascontiguousarray(model.calibration.velocity_m_s, dtype=np.float64),
        load,
        out,
    )
    return out


@njit
def _fit_loop(
    measured: FloatArray, model: FloatArray, residual: FloatArray, store: bool
) -> FloatArray:
    """``‖y − mean(y)‖²`` and ``‖y − ŷ‖²``; with ``store`` also ``residual = y − ŷ``."""
    n = measured.size
    total = 0.0
    for i in range(n):
        total += measured[i]
    mean = total / n
    spread = 0.0
    error = 0.0
    for i in range(n):
        centred = measured[i] - mean
        spread += centred * centred
        r = measured[i] - model[i]
        if store:
            residual[i] = r
        error += r * r
    return np.array([spread, error])


def _fit(measured: FloatArray, model: FloatArray, residual: FloatArray, store: bool) -> float:
    """The fit figure of :func:`~hrt_gui.signals.fit.fit_from_sums` from :func:`_fit_loop`."""
    if measured.size == 0:
        return math.nan
    spread, error = _fit_loop(measured, model, residual, store)
    return fit_from_sums(float(spread), float(error), measured.size)


def residual_and_fit(measured: FloatArray, model: FloatArray) -> tuple[FloatArray, float]:
    """``measured - model`` and the fit figure of :func:`~hrt_gui.signals.fit.nrmse_fit`."""
    measured = np.ascontiguousarray(measured, dtype=np.float64)
    model = np.ascontiguousarray(model, dtype=np.float64)
    residual = np.empty_like(measured)
    return residual, _fit(measured, model, residual, True)


def fit_only(measured: FloatArray, model: FloatArray) -> float:
    """The fit figure of :func:`~hrt_gui.signals.fit.nrmse_fit` in one pass, no residual."""
    measured = np.ascontiguousarray(measured, dtype=np.float64)
    model = np.ascontiguousarray(model, dtype=np.float64)
    return _fit(measured, model, np.empty(1), False)


class Difference(np.lib.mixins.NDArrayOperatorsMixin):
    """``minuend − subtrahend``, computed only where it is looked at.

    The residual of a long overlay: its display needs the envelope (computed in one
    pass from both operands by :func:`envelope_fast`) and, when zoomed in, the visible
    slice; only an export needs all of it. Keeping no full-length copy saves 8 bytes
    per sample and the time to write them. NumPy sees the full array through
    ``__array__`` (``np.asarray(difference)``, NumPy functions) and operators and ufuncs
    work on it as on that array.
    """

    def __init__(self, minuend: FloatArray, subtrahend: FloatArray) -> None:
        if minuend.shape != subtrahend.shape or minuend.ndim != 1:
            raise ValueError("a Difference needs two 1-D arrays of the same length")
        self.minuend, self.subtrahend = minuend, subtrahend

    @property
    def size(self) -> int:
        """Number of samples."""
        return int(self.minuend.size)

    @property
    def shape(self) -> tuple[int]:
        """``(size,)``."""
        return (self.size,)

    ndim = 1
    dtype = np.dtype(np.float64)

    def __len__(self) -> int:
        return self.size

    def __getitem__(self, key):
        return self.minuend[key] - self.subtrahend[key]

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        values = self.minuend - self.subtrahend
        return values if dtype is None else values.astype(dtype, copy=False)

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        inputs = tuple(np.asarray(x) if isinstance(x, Difference) else x for x in inputs)
        return getattr(ufunc, method)(*inputs, **kwargs)


@njit
def _difference_envelope_loop(
    x: FloatArray, a: FloatArray, b: FloatArray, factor: int, xs: FloatArray, ys: FloatArray
):
    m = x.size // factor
    for j in range(m):
        start = j * factor
        low = a[start] - b[start]
        high = low
        for i in range(start + 1, start + factor):
            v = a[i] - b[i]
            low = min(low, v)
            high = max(high, v)
        xs[2 * j] = x[start]
        xs[2 * j + 1] = x[start]
        ys[2 * j] = low
        ys[2 * j + 1] = high
    tail = x.size - m * factor
    for i in range(tail):
        xs[2 * m + i] = x[m * factor + i]
        ys[2 * m + i] = a[m * factor + i] - b[m * factor + i]


@njit
def _envelope_loop(x: FloatArray, y: FloatArray, factor: int, xs: FloatArray, ys: FloatArray):
    m = x.size // factor
    for j in range(m):
        start = j * factor
        low = y[start]
        high = low
        for i in range(start + 1, start + factor):
            # min/max rather than comparisons: branch-free, so noise costs no mispredictions
            low = min(low, y[i])
            high = max(high, y[i])
        xs[2 * j] = x[start]
        xs[2 * j + 1] = x[start]
        ys[2 * j] = low
        ys[2 * j + 1] = high
    tail = x.size - m * factor
    for i in range(tail):
        xs[2 * m + i] = x[m * factor + i]
        ys[2 * m + i] = y[m * factor + i]


def envelope_fast(
    x: FloatArray, y: FloatArray | Difference, factor: int
) -> tuple[FloatArray, FloatArray]:
    """Min and max of each block of ``factor`` samples, as :func:`~hrt_gui.gui.plots.envelope`.

    The data are finite (records are validated), so NaN handling is not needed. A
    :class:`Difference` is reduced from its operands without being formed.
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    m = x.size // factor
    size = 2 * m + x.size - m * factor
    xs, ys = np.empty(size), np.empty(size)
    if isinstance(y, Difference):
        a = np.ascontiguousarray(y.minuend, dtype=np.float64)
        b = np.ascontiguousarray(y.subtrahend, dtype=np.float64)
        _difference_envelope_loop(x, a, b, factor, xs, ys)
    else:
        _envelope_loop(x, np.ascontiguousarray(y, dtype=np.float64), factor, xs, ys)
    return xs, ys


# -- zero-phase low-pass (hrt_gui.signals.filters), in place ------------------------------
@njit
def _sosfilt_in_place(sos: FloatArray, state: FloatArray, x: FloatArray, backwards: bool) -> None:
    """:func:`scipy.signal.sosfilt` over ``x`` in place (forwards or backwards).

    The same arithmetic as scipy's compiled loop (transposed direct form II per
    section), with the state of each section in local variables: kept in registers,
    it costs no store-to-load round trip per sample. Sections are run two at a time
    (a 4th-order design is one such pair).
    """
    n = x.size
    step = -1 if backwards else 1
    begin = n - 1 if backwards else 0
    for s in range(0, sos.shape[0], 2):
        pair = s + 1 < sos.shape[0]
        b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
        z0, z1 = state[s, 0], state[s, 1]
        c0, c1, c2, d1, d2 = 0.0, 0.0, 0.0, 0.0, 0.0
        w0, w1 = 0.0, 0.0
        if pair:
            c0, c1, c2, d1, d2 = (
                sos[s + 1, 0],
                sos[s + 1, 1],
                sos[s + 1, 2],
                sos[s + 1, 4],
                sos[s + 1, 5],
            )
            w0, w1 = state[s + 1, 0], state[s + 1, 1]
        i = begin
        for _ in range(n):
            current = x[i]
            new = b0 * current + z0
            z0 = b1 * current - a1 * new + z1
            z1 = b2 * current - a2 * new
            if pair:
                current = new
                new = c0 * current + w0
                w0 = c1 * current - d1 * new + w1
                w1 = c2 * current - d2 * new
            x[i] = new
            i += step


@njit
def _gradient_into(values: FloatArray, dx: float, out: FloatArray) -> None:
    """:func:`numpy.gradient` with uniform spacing (central inside, one-sided ends)."""
    n = values.size
    out[0] = (values[1] - values[0]) / dx
    twice = 2.0 * dx
    for i in range(1, n - 1):
        out[i] = (values[i + 1] - values[i - 1]) / twice
    out[n - 1] = (values[n - 1] - values[n - 2]) / dx


def lowpass_design(sample_rate_Hz: float, cutoff_Hz: float, order: int = 4):
    """The Butterworth sections and odd-extension length of ``zero_phase_lowpass``."""
    sos = velocity_filter_sos(cutoff_Hz, sample_rate_Hz, order)
    return sos, 3 * (2 * sos.shape[0] + 1) * 4


def padded_buffer(n: int, pad: int) -> FloatArray:
    """Room for ``n`` samples with ``pad`` extension samples at each end."""
    return np.empty(n + 2 * pad)


def zero_phase_in_place(buffer: FloatArray, pad: int, sos: FloatArray) -> FloatArray:
    """Forward-backward filter of the samples inside ``buffer``'s padding, in place.

    ``buffer[pad:-pad]`` holds the signal; the ends are filled with its odd extension
    and the whole buffer is filtered forwards then backwards, each pass starting in the
    steady state of its first value, exactly as :func:`scipy.signal.sosfiltfilt` with
    ``padtype="odd"`` does (which allocates five full-length arrays for it). Returns the
    filtered signal as a view into ``buffer``.
    """
    n = buffer.size - 2 * pad
    first, last = buffer[pad], buffer[pad + n - 1]
    buffer[:pad] = 2 * first - buffer[2 * pad : pad : -1]
    buffer[pad + n :] = 2 * last - buffer[pad + n - 2 : n - 2 : -1]
    zi = signal.sosfilt_zi(sos)
    _sosfilt_in_place(sos, zi * buffer[0], buffer, False)
    _sosfilt_in_place(sos, zi * buffer[-1], buffer, True)
    return buffer[pad : pad + n]


def zero_phase_lowpass_fast(
    values: FloatArray, sample_rate_Hz: float, cutoff_Hz: float, order: int = 4
) -> FloatArray:
    """:func:`~hrt_gui.signals.filters.zero_phase_lowpass` (for more than 4 pads of samples)."""
    sos, pad = lowpass_design(sample_rate_Hz, cutoff_Hz, order)
    values = np.asarray(values, dtype=np.float64)
    buffer = padded_buffer(values.size, pad)
    buffer[pad : pad + values.size] = values
    return zero_phase_in_place(buffer, pad, sos)


def velocity_from_position_fast(
    position_m: FloatArray,
    sample_rate_Hz: float,
    cutoff_Hz: float = DEFAULT_VELOCITY_CUTOFF_HZ,
) -> FloatArray:
    """:func:`~hrt_gui.signals.filters.velocity_from_position` in one buffer.

    The derivative is written straight into the filter's padded buffer, so the result is
    the only full-length array made.
    """
    position = np.ascontiguousarray(position_m, dtype=np.float64)
    sos, pad = lowpass_design(sample_rate_Hz, cutoff_Hz)
    buffer = padded_buffer(position.size, pad)
    _gradient_into(position, 1.0 / sample_rate_Hz, buffer[pad : pad + position.size])
    return zero_phase_in_place(buffer, pad, sos)


def fits_fast_filter(n: int, order: int = 4) -> bool:
    """Whether a signal of ``n`` samples is long enough for the in-place filters."""
    return AVAILABLE and n > 4 * 3 * (2 * ((order + 1) // 2) + 1) * 4


def warm_up() -> None:
    """Load every kernel once, on tiny arrays with the argument types of real calls.

    The first compiled call of a process loads numba's runtime and the cached machine
    code (about 0.4 s on the reference machine); the main window runs this in the
    background at start-up so that the operator's first overlay does not wait for it.
    """
    if not AVAILABLE:
        return
    from hrt_gui.model.calibration import CalibrationTable

    x = np.linspace(0.0, 1.0, 400)
    CalibrationTable.linear(1.0, 10.0).drive(x)
    out = np.empty_like(x)
    state = np.zeros(5)
    table = np.array([-1.0, 0.0, 1.0])
    load = np.ones(6)
    _plant_loop(x, x, True, 0.0, 3, state, state, table, table, load, out)
    _fit_loop(x, x, out, True)
    _difference_envelope_loop(x, x, x, 4, np.empty(200), np.empty(200))
    _envelope_loop(x, x, 4, np.empty(200), np.empty(200))
    sos, _pad = lowpass_design(1000.0, 100.0)
    _sosfilt_in_place(sos, np.zeros((sos.shape[0], 2)), out, False)
    _gradient_into(x, 1.0, out)
