"""The Butterworth low pass, zero-phase filter and FFT correlation of the metrics, without
importing :mod:`scipy.signal`.

``import scipy.signal`` costs about 0.9 s of CPU (it imports ``scipy.stats``,
``scipy.interpolate``, ``scipy.optimize``... and builds docstrings), more than the filtering of a
10-minute flight itself. The three functions here give **scipy.signal's numbers bit for bit**
(``tests/test_dsp.py`` pins each against scipy's over many sizes, cut-offs and gaps):

* :func:`butter2_lowpass_sos` is ``scipy.signal.butter(2, cutoff, fs=fs, output="sos")``: the
  same analog prototype, pre-warp, bilinear transform and pole pairing, in the same numpy
  operations (a second-order section, so the pairing is one conjugate pole pair and the double
  zero at -1);
* :func:`sosfiltfilt` is ``scipy.signal.sosfiltfilt(sos, x, axis=axis)`` (odd padding of
  scipy's default length, the steady-state initial conditions of ``sosfilt_zi``, forward and
  backward passes). The recursion itself is scipy's compiled second-order-section kernel
  (``scipy/signal/_sosfilt``, the one ``sosfilt`` calls), loaded from its file without running
  ``scipy/signal/__init__.py``; when that module cannot be loaded (another scipy layout) the
  public ``scipy.signal.sosfiltfilt`` is used instead, so the numbers never depend on it;
* :func:`correlate_full` is ``scipy.signal.correlate(a, b, mode="full", method="fft")`` for real
  1-D arrays: the same zero padding to scipy's fast length (5-smooth), numpy's FFT (the same
  pocketfft as ``scipy.fft``) and truncation.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

__all__ = ["FftCorrelator", "butter2_lowpass_sos", "correlate_full", "correlation_lags_full",
           "next_fast_len_real", "sosfiltfilt"]

#: Module name of scipy's compiled second-order-section recursion (``_sosfilt(sos, x, zi)``:
#: filters the C-contiguous rows of ``x`` in place, ``zi`` (rows, sections, 2) in and out).
_KERNEL = "scipy.signal._sosfilt"


def butter2_lowpass_sos(cutoff_hz: float, fs_hz: float) -> FloatArray:
    """Second-order Butterworth low pass as one second-order section, shape (1, 6): ``[b0, b1,
    b2, 1, a1, a2]``; ``cutoff_hz`` must lie in (0, fs_hz / 2)."""
    fs = float(fs_hz)
    wn = np.asarray(cutoff_hz, dtype=np.float64) / (fs / 2)
    if not 0.0 < float(wn) < 1.0:
        raise ValueError(f"cutoff {cutoff_hz} Hz must lie in (0, {fs / 2}) Hz")
    # analog prototype: the poles -exp(i pi m / 4), m = -1, 1; no zeros; gain 1
    m = np.arange(-1, 2, 2, dtype=np.float64)
    p = -np.exp(1j * np.pi * m / 4)
    z = np.asarray([], dtype=np.float64)
    # pre-warp (scipy designs at fs = 2) and scale the cut-off to it
    warped = 2 * 2.0 * np.tan(np.pi * wn / 2.0)
    wo = float(warped)
    z, p, k = wo * z, wo * p, 1.0 * wo**2
    # bilinear transform; the two zeros at infinity go to -1 (Nyquist)
    fs2 = 2.0 * 2.0
    p_z = (fs2 + p) / (fs2 - p)
    k_z = k * np.real(np.prod(fs2 - z) / np.prod(fs2 - p))
    # the conjugate pair, averaged as scipy's pairing does, against the double zero at -1
    order = np.lexsort((abs(p_z.imag), p_z.real))
    p_sorted = p_z[order]
    pos, neg = p_sorted[p_sorted.imag > 0], p_sorted[p_sorted.imag < 0]
    p1 = ((pos + neg.conj()) / 2)[0]
    roots = np.asarray([p1, p1.conj()])
    b = np.multiply(np.asarray(1, dtype=np.float64), _poly(np.asarray([-1.0, -1.0])))
    a = _poly(roots)
    sos = np.zeros((1, 6))
    sos[0, 0:3] = b
    sos[0, 3:6] = np.real(a)
    sos[0][:3] *= np.asarray(k_z).real
    return sos


def _poly(roots: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """Polynomial coefficients from roots by successive convolution (as ``np.poly``)."""
    a = np.ones((1,), dtype=roots.dtype)
    one = np.ones_like(roots[0])
    for root in roots:
        a = np.convolve(a, np.stack((one, -root)), mode="full")
    return a


def _lfilter_zi(b: FloatArray, a: FloatArray) -> FloatArray:
    """Steady-state state of a section with a[0] == 1 for a unit step input."""
    n = max(a.shape[0], b.shape[0])
    companion = np.zeros((n - 1, n - 1))
    companion[0, :] = -a[1:] / (1.0 * a[0:1])
    companion[np.arange(1, n - 1), np.arange(0, n - 2)] = 1
    i_minus_a = np.eye(n - 1) - companion.T
    rhs = b[1:] - a[1:] * b[0]
    return np.asarray(np.linalg.solve(i_minus_a, rhs), dtype=np.float64)


def _sosfilt_zi(sos: FloatArray) -> FloatArray:
    zi = np.empty((sos.shape[0], 2), dtype=sos.dtype)
    scale = 1.0
    for section in range(sos.shape[0]):
        b, a = sos[section, :3], sos[section, 3:]
        zi[section, ...] = scale * _lfilter_zi(b, a)
        scale *= np.sum(b) / np.sum(a)
    return zi


def _load_kernel() -> Callable[..., None] | None:
    """scipy's compiled section recursion, loaded by file (None if not found or not loadable)."""
    module = sys.modules.get(_KERNEL)
    if module is None:
        scipy_spec = importlib.util.find_spec("scipy")
        roots = list(scipy_spec.submodule_search_locations or []) if scipy_spec else []
        files = [Path(r) / "signal" / f"_sosfilt{suffix}" for r in roots
                 for suffix in importlib.machinery.EXTENSION_SUFFIXES]
        path = next((f for f in files if f.is_file()), None)
        if path is None:
            return None
        spec = importlib.util.spec_from_file_location(_KERNEL, path)
        if spec is None or spec.loader is None:
            return None
        module = importlib.util.module_from_spec(spec)
        sys.modules[_KERNEL] = module          # as the import system does (scipy.signal reuses it)
        try:
            spec.loader.exec_module(module)
        except Exception:                      # any failure (ABI, layout): the public path
            sys.modules.pop(_KERNEL, None)
            return None
    kernel = getattr(module, "_sosfilt", None)
    return kernel if callable(kernel) else None


def _sosfilt(kernel: Callable[..., None], sos: FloatArray, x: FloatArray, axis: int,
             zi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``scipy.signal.sosfilt(sos, x, axis=axis, zi=zi)`` for float64 through ``kernel``."""
    zi = np.array(zi, dtype=np.float64)
    axis = axis % x.ndim
    xm = np.moveaxis(x, axis, -1)
    zm = np.moveaxis(zi, (0, axis + 1), (-2, -1))
    x_shape, zi_shape = xm.shape, zm.shape
    rows = np.array(np.reshape(xm, (-1, xm.shape[-1])), np.float64, order="C")
    state = np.ascontiguousarray(np.reshape(zm, (-1, sos.shape[0], 2)))
    kernel(sos, rows, state)
    y = np.moveaxis(rows.reshape(x_shape), -1, axis)
    zf = np.moveaxis(state.reshape(zi_shape), (-2, -1), (0, axis + 1))
    return y, zf


def sosfiltfilt(sos: npt.ArrayLike, x: npt.ArrayLike, axis: int = -1) -> FloatArray:
    """Zero-phase (forward-backward) filtering of float ``x`` along ``axis`` by the sections
    ``sos`` (n, 6), odd-extended by 3 x (2 n + 1 - trailing zero coefficients) samples at each
    end; ``x`` must be longer than that."""
    s = np.asarray(sos, dtype=np.float64)
    if s.ndim != 2 or s.shape[1] != 6 or not np.all(s[:, 3] == 1):
        raise ValueError("sos must be (n_sections, 6) with sos[:, 3] == 1")
    xa = np.asarray(x, dtype=np.float64)
    kernel = _load_kernel()
    if kernel is None:
        from scipy.signal import sosfiltfilt as scipy_sosfiltfilt  # only without the kernel

        return np.asarray(scipy_sosfiltfilt(s, xa, axis=axis), dtype=np.float64)
    n_sections = s.shape[0]
    ntaps = 2 * n_sections + 1 - min(int((s[:, 2] == 0).sum()), int((s[:, 5] == 0).sum()))
    edge = 3 * ntaps
    if xa.shape[axis] <= edge:
        raise ValueError(f"the input must be longer than the padding, {edge} samples")
    ext = _odd_ext(xa, edge, axis)
    zi_shape = [1] * xa.ndim
    zi_shape[axis] = 2
    zi = _sosfilt_zi(s).reshape([n_sections, *zi_shape])
    y, _ = _sosfilt(kernel, s, ext, axis, zi * _axis_slice(ext, None, 1, None, axis))
    y_0 = _axis_slice(y, -1, None, None, axis)
    y, _ = _sosfilt(kernel, s, _axis_slice(y, None, None, -1, axis), axis, zi * y_0)
    y = _axis_slice(y, None, None, -1, axis)
    return np.asarray(_axis_slice(y, edge, -edge, None, axis), dtype=np.float64)


def _axis_slice(a: FloatArray, start: int | None, stop: int | None, step: int | None,
                axis: int) -> FloatArray:
    index: list[slice] = [slice(None)] * a.ndim
    index[axis] = slice(start, stop, step)
    return a[tuple(index)]


def _odd_ext(x: FloatArray, n: int, axis: int) -> FloatArray:
    """``x`` extended by ``n`` samples at both ends, point-reflected about the end samples."""
    left_end = _axis_slice(x, 0, 1, None, axis)
    left_ext = _axis_slice(x, n, 0, -1, axis)
    right_end = _axis_slice(x, -1, None, None, axis)
    right_ext = _axis_slice(x, -2, -(n + 2), -1, axis)
    return np.concatenate((2 * left_end - left_ext, x, 2 * right_end - right_ext), axis=axis)


def next_fast_len_real(n: int) -> int:
    """Smallest 2^a 3^b 5^c >= ``n`` (``scipy.fft.next_fast_len(n, real=True)``)."""
    if n <= 6:
        return max(n, 1)
    best = 2 * n
    f5 = 1
    while f5 < best:
        f35 = f5
        while f35 < best:
            f = f35
            while f < n:
                f *= 2
            best = min(best, f)
            f35 *= 3
        f5 *= 5
    return best


class FftCorrelator:
    """:func:`correlate_full` of many pairs of 1-D arrays of lengths (``len_a``, ``len_b``),
    each array's spectrum computed once (:meth:`spectrum_a`, :meth:`spectrum_b`) and reused
    for every pair it is in: the same numbers as :func:`correlate_full` of each pair."""

    def __init__(self, len_a: int, len_b: int) -> None:
        if len_a < 1 or len_b < 1:
            raise ValueError("FftCorrelator needs non-empty arrays")
        self.len_a, self.len_b = len_a, len_b
        self.size = len_a + len_b - 1
        #: no FFT when one side has a single sample (scipy multiplies then)
        self.direct = len_a == 1 or len_b == 1
        self.nfft = self.size if self.direct else next_fast_len_real(self.size)

    def _check(self, x: npt.ArrayLike, n: int) -> FloatArray:
        arr = np.asarray(x, dtype=np.float64)
        if arr.ndim != 1 or arr.size != n:
            raise ValueError(f"expected a 1-D array of {n} samples, got shape {arr.shape}")
        return arr

    def spectrum_a(self, a: npt.ArrayLike) -> npt.NDArray[Any]:
        """Spectrum of a first argument (the array itself when :attr:`direct`)."""
        x = self._check(a, self.len_a)
        return x if self.direct else np.fft.rfft(x, self.nfft)

    def spectrum_b(self, b: npt.ArrayLike) -> npt.NDArray[Any]:
        """Spectrum of a second argument, reversed (the reversed array when :attr:`direct`)."""
        kernel = self._check(b, self.len_b)[::-1]
        return kernel if self.direct else np.fft.rfft(kernel, self.nfft)

    def correlate(self, spec_a: npt.NDArray[Any], spec_b: npt.NDArray[Any]) -> FloatArray:
        """The full correlation of the two arrays whose spectra these are."""
        if self.direct:
            return np.array(spec_a * spec_b, dtype=np.float64)
        return np.array(np.fft.irfft(spec_a * spec_b, self.nfft)[:self.size], dtype=np.float64)


def correlate_full(a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
    """Full cross-correlation ``c[k] = sum_i a[i + k - (len(b) - 1)] b[i]`` of real 1-D arrays
    by FFT, length ``len(a) + len(b) - 1``."""
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    if x.ndim != 1 or y.ndim != 1:
        raise ValueError("correlate_full takes 1-D arrays")
    if x.size == 0 or y.size == 0:
        return np.zeros(0)
    corr = FftCorrelator(x.size, y.size)
    return corr.correlate(corr.spectrum_a(x), corr.spectrum_b(y))


def correlation_lags_full(len_a: int, len_b: int) -> npt.NDArray[np.int64]:
    """Lag of each element of :func:`correlate_full` (``-(len_b - 1) .. len_a - 1``)."""
    return np.arange(-len_b + 1, len_a)
