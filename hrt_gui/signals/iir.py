"""Butterworth low-pass design and IIR filtering without :mod:`scipy.signal`.

Why a hand-written path exists: the start-up time of ``hrt iterate``. Importing
:mod:`scipy.signal` costs about 1.1 s (``python -X importtime``, load average about 1):
its ``__init__`` imports :mod:`scipy.stats` (0.9 s), :mod:`scipy.optimize` and
:mod:`scipy.interpolate`, none of which a learning iteration uses. The command runs only
a handful of filters — the velocity filter of Section 2 (4th-order Butterworth,
forward-backward, the paper's ref. 11), the 2nd-order low-pass of the model-based
forecast, and the pole-mapped valve and actuator models of eq. 22–23 — so this module
computes exactly those with numpy and one compiled sample loop, the same numbers as
the library:

* :func:`butter_lowpass_sos` (and :func:`butter` with scipy's signature) is
  ``scipy.signal.butter(order, Wn, output="sos")``: the
  analog prototype's poles ``−exp(jπm/2N)``, the pre-warped cut-off ``4·tan(πWn/2)``, the
  bilinear transform at ``fs = 2``, and the sections ordered as scipy's ``zpk2sos``
  (pairing "nearest": the pole pair closest to the unit circle last, the gain in the
  first section). Even orders only: the project designs orders 2 and 4, and scipy's
  pairing of an odd order's real pole is a separate case not needed here.
* :func:`sosfilt`, :func:`sosfilt_zi` and :func:`sosfiltfilt` (odd extension,
  ``padlen``, steady-state initial conditions) follow ``scipy.signal`` step by step; the
  sample loop is transposed direct form II per section, as scipy's compiled loop.
* :func:`lfilter` and :func:`lfilter_zi` cover numerators and denominators of at most
  three coefficients (one second-order section), all the discrete models need.

``tests/signals/test_iir.py`` holds every function equal to :mod:`scipy.signal` (the
reference implementation, still used where the project needs more of the library) to
1e-12 relative over several orders, cut-offs, lengths and ``padlen``.
"""

from __future__ import annotations

import math

import numpy as np

from hrt_gui._jit import njit
from hrt_gui.record import FloatArray


def butter_lowpass_sos(order: int, cutoff: float) -> FloatArray:
    """Digital Butterworth low-pass as second-order sections, ``scipy.signal.butter``'s.

    Parameters
    ----------
    order
        Filter order, even and positive.
    cutoff
        Cut-off as a share of the Nyquist frequency, strictly between 0 and 1.

    Returns
    -------
    numpy.ndarray
        ``(order // 2, 6)`` sections ``[b0, b1, b2, 1, a1, a2]``.

    Raises
    ------
    ValueError
        If the order is not even and positive or the cut-off is not inside (0, 1).
    """
    order = int(order)
    if order < 2 or order % 2:
        raise ValueError(f"Butterworth order must be even and positive, got {order}")
    if not 0.0 < cutoff < 1.0:
        raise ValueError(f"digital filter critical frequency must be 0 < Wn < 1, got {cutoff!r}")
    fs = 2.0
    # Analog prototype (scipy's buttap), cut-off pre-warped for the bilinear transform.
    m = np.arange(-order + 1, order, 2)
    poles = -np.exp(1j * math.pi * m / (2 * order))
    warped = 2.0 * fs * math.tan(math.pi * cutoff / fs)
    poles = poles * warped
    gain = warped**order
    # Bilinear transform (scipy's bilinear_zpk): every zero at z = -1.
    fs2 = 2.0 * fs
    digital = (fs2 + poles) / (fs2 - poles)
    gain = gain * np.real(1.0 / np.prod(fs2 - poles))
    # One pole of each conjugate pair; the pair closest to the unit circle goes last.
    upper = digital[digital.imag > 0]
    upper = upper[np.argsort(-np.abs(1.0 - np.abs(upper)), kind="stable")]
    sos = np.zeros((order // 2, 6))
    for row, pole in enumerate(upper):
        sos[row, :3] = np.poly([-1.0, -1.0])
        sos[row, 3:] = np.poly([pole, pole.conjugate()]).real
    sos[0, :3] *= gain
    return sos


def butter(order: int, cutoff: float, btype: str = "low", output: str = "sos") -> FloatArray:
    """``scipy.signal.butter`` for what the project designs: even-order low-pass sections.

    Lets a module that filters with ``signal.butter(..., output="sos")`` and
    ``signal.sosfiltfilt`` take this module in scipy.signal's place unchanged.

    Raises
    ------
    ValueError
        For another band type or output than a low-pass as sections, and as
        :func:`butter_lowpass_sos`.
    """
    if btype not in ("low", "lowpass") or output != "sos":
        raise ValueError(f"only low-pass sections here, not btype={btype!r}, output={output!r}")
    return butter_lowpass_sos(order, cutoff)


@njit
def _sosfilt_rows(sos: FloatArray, x: FloatArray, zi: FloatArray) -> None:
    """Filter each row of ``x`` in place; ``zi`` (rows, sections, 2) is updated to the final state.

    Transposed direct form II per section, in scipy's order of operations.
    """
    n_sections = sos.shape[0]
    for row in range(x.shape[0]):
        for i in range(x.shape[1]):
            current = x[row, i]
            for s in range(n_sections):
                new = sos[s, 0] * current + zi[row, s, 0]
                zi[row, s, 0] = sos[s, 1] * current - sos[s, 4] * new + zi[row, s, 1]
                zi[row, s, 1] = sos[s, 2] * current - sos[s, 5] * new
                current = new
            x[row, i] = current


def _as_sos(sos: FloatArray) -> FloatArray:
    sos = np.asarray(sos, dtype=np.float64)
    if sos.ndim != 2 or sos.shape[1] != 6:
        raise ValueError("sos must be shape (n_sections, 6)")
    if not np.all(sos[:, 3] == 1.0):
        raise ValueError("sos[:, 3] should be all ones")
    return sos


def sosfilt(
    sos: FloatArray, x: FloatArray, axis: int = -1, zi: FloatArray | None = None
) -> FloatArray | tuple[FloatArray, FloatArray]:
    """``scipy.signal.sosfilt``: ``x`` through the sections along ``axis``.

    Parameters
    ----------
    sos
        ``(n_sections, 6)`` sections with ``a0 = 1``.
    x
        Signal(s).
    axis
        Axis along which to filter.
    zi
        Initial state, shape ``(n_sections, ..., 2, ...)`` with 2 along ``axis``; when
        given, the final state is returned as well.

    Returns
    -------
    numpy.ndarray or tuple
        The filtered signal, and the final state when ``zi`` is given.
    """
    sos = _as_sos(sos)
    x = np.asarray(x, dtype=np.float64)
    moved = np.moveaxis(x, axis, -1)
    rows = np.ascontiguousarray(moved.reshape(-1, moved.shape[-1]), dtype=np.float64).copy()
    n_sections = sos.shape[0]
    if zi is None:
        state = np.zeros((rows.shape[0], n_sections, 2))
    else:
        zi = np.asarray(zi, dtype=np.float64)
        expected = (n_sections, *moved.shape[:-1], 2)
        zi_moved = np.moveaxis(zi, axis if axis < 0 else axis + 1, -1)
        zi_moved = np.broadcast_to(zi_moved, expected)
        state = np.ascontiguousarray(
            np.moveaxis(zi_moved.reshape(n_sections, -1, 2), 0, 1), dtype=np.float64
        ).copy()
    _sosfilt_rows(sos, rows, state)
    y = np.moveaxis(rows.reshape(moved.shape), -1, axis)
    if zi is None:
        return y
    final = np.moveaxis(state, 1, 0).reshape(n_sections, *moved.shape[:-1], 2)
    return y, np.moveaxis(final, -1, axis if axis < 0 else axis + 1)


def _section_zi(b: FloatArray, a: FloatArray) -> FloatArray:
    """``scipy.signal.lfilter_zi`` of one section (``a[0] = 1``, three coefficients each)."""
    minus_companion = np.array([[1.0 + a[1], -1.0], [a[2], 1.0]])  # I - companion(a).T
    return np.linalg.solve(minus_companion, b[1:] - a[1:] * b[0])


def sosfilt_zi(sos: FloatArray) -> FloatArray:
    """``scipy.signal.sosfilt_zi``: the sections' state of a step response in steady state."""
    sos = _as_sos(sos)
    zi = np.empty((sos.shape[0], 2))
    scale = 1.0
    for section in range(sos.shape[0]):
        b, a = sos[section, :3], sos[section, 3:]
        zi[section] = scale * _section_zi(b, a)
        scale *= np.sum(b) / np.sum(a)
    return zi


def _odd_extension(x: FloatArray, n: int, axis: int) -> FloatArray:
    """``scipy.signal``'s odd extension by ``n`` samples at each end along ``axis``."""
    if n < 1:
        return x
    moved = np.moveaxis(x, axis, -1)
    left = 2.0 * moved[..., :1] - moved[..., n:0:-1]
    right = 2.0 * moved[..., -1:] - moved[..., -2 : -(n + 2) : -1]
    return np.moveaxis(np.concatenate((left, moved, right), axis=-1), -1, axis)


def sosfiltfilt(
    sos: FloatArray,
    x: FloatArray,
    axis: int = -1,
    padtype: str | None = "odd",
    padlen: int | None = None,
) -> FloatArray:
    """``scipy.signal.sosfiltfilt``: forward-backward filtering with odd edge extension.

    Parameters
    ----------
    sos
        ``(n_sections, 6)`` sections.
    x
        Signal(s).
    axis
        Axis along which to filter.
    padtype
        ``"odd"`` or None (no extension); scipy's ``"even"`` and ``"constant"`` are not
        provided.
    padlen
        Samples of extension at each end; default scipy's ``3 · ntaps``.

    Raises
    ------
    ValueError
        If ``x`` is not longer than ``padlen`` along ``axis`` (scipy's message), or for an
        unsupported ``padtype``.
    """
    sos = _as_sos(sos)
    x = np.asarray(x, dtype=np.float64)
    if padtype not in ("odd", None):
        raise ValueError(f"padtype must be 'odd' or None here, not {padtype!r}")
    ntaps = 2 * sos.shape[0] + 1
    ntaps -= min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    edge = 0 if padtype is None else (ntaps * 3 if padlen is None else int(padlen))
    if x.shape[axis] <= edge:
        raise ValueError(
            f"The length of the input vector x must be greater than padlen, which is {edge}."
        )
    ext = _odd_extension(x, edge, axis) if padtype is not None else x
    zi = sosfilt_zi(sos)
    shape = [1] * x.ndim
    shape[axis] = 2
    zi = zi.reshape([sos.shape[0], *shape])
    first = np.take(ext, [0], axis=axis)
    y, _ = sosfilt(sos, ext, axis=axis, zi=zi * first)
    last = np.take(y, [-1], axis=axis)
    y, _ = sosfilt(sos, np.flip(y, axis=axis), axis=axis, zi=zi * last)
    y = np.flip(y, axis=axis)
    if edge > 0:
        y = np.moveaxis(np.moveaxis(y, axis, -1)[..., edge:-edge], -1, axis)
    return np.ascontiguousarray(y)


def _as_section(b: FloatArray, a: FloatArray) -> FloatArray:
    """``[b0, b1, b2, 1, a1, a2]`` of a numerator and denominator of at most 3 coefficients."""
    b = np.atleast_1d(np.asarray(b, dtype=np.float64))
    a = np.atleast_1d(np.asarray(a, dtype=np.float64))
    if b.ndim != 1 or a.ndim != 1 or b.size > 3 or a.size > 3:
        raise ValueError("lfilter here takes 1-D b and a of at most 3 coefficients")
    if a[0] == 0.0:
        raise ValueError("a[0] must not be zero")
    section = np.zeros(6)
    section[: b.size] = b / a[0]
    section[3 : 3 + a.size] = a / a[0]
    return section


def lfilter_zi(b: FloatArray, a: FloatArray) -> FloatArray:
    """``scipy.signal.lfilter_zi`` for at most three coefficients (the state of ``x = 1``).

    Returned with as many entries as scipy's: ``max(len(a), len(b)) − 1``.
    """
    size = max(np.size(a), np.size(b)) - 1
    section = _as_section(b, a)
    return _section_zi(section[:3], section[3:])[:size]


def lfilter(
    b: FloatArray, a: FloatArray, x: FloatArray, zi: FloatArray | None = None
) -> FloatArray | tuple[FloatArray, FloatArray]:
    """``scipy.signal.lfilter`` along the last axis, for at most three coefficients.

    ``zi`` has ``max(len(a), len(b)) − 1`` entries, as scipy's; when given, the final
    state is returned as well.
    """
    size = max(np.size(a), np.size(b)) - 1
    section = _as_section(b, a)[np.newaxis]
    if zi is None:
        return sosfilt(section, x)
    state = np.zeros(2)
    state[:size] = np.asarray(zi, dtype=np.float64)
    y, final = sosfilt(section, x, zi=state.reshape(1, 2))
    return y, final[0, :size]
