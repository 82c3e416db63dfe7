"""metrics/dsp.py gives scipy.signal's numbers bit for bit (butter, sosfiltfilt, correlate)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy import fft as sp_fft
from scipy import signal

from ductam_logs.metrics import dsp


@pytest.mark.parametrize("fs", [10.0, 50.0, 100.0, 200.0, 250.0, 1000.0, 1.0 / 0.005, 1.0 / 0.003])
def test_butter_is_scipys_bit_for_bit(fs: float) -> None:
    rng = np.random.default_rng(int(fs))
    fixed = [c for c in (0.5, 1.0, 2.0, 3.0, 5.0) if c < 0.5 * fs]
    cutoffs = [*fixed, 0.01 * fs, 0.49 * fs, *rng.uniform(1e-4, 0.4999, 40) * fs]
    for cutoff in cutoffs:
        ours = dsp.butter2_lowpass_sos(cutoff, fs)
        ref = signal.butter(2, cutoff, fs=fs, output="sos")
        assert ours.shape == ref.shape == (1, 6)
        assert ours.tobytes() == np.asarray(ref, np.float64).tobytes(), (cutoff, fs, ours, ref)


def test_butter_rejects_cutoffs_outside_nyquist() -> None:
    for cutoff in (0.0, -1.0, 50.0, 60.0):
        with pytest.raises(ValueError, match="cutoff"):
            dsp.butter2_lowpass_sos(cutoff, 100.0)


def _signal(rng: np.random.Generator, n: int) -> np.ndarray:
    t = np.arange(n) * 0.005
    return np.sin(0.7 * t) + 0.3 * np.sin(9.0 * t) + 0.05 * rng.standard_normal(n)


@pytest.mark.parametrize("n", [10, 16, 17, 100, 1001, 120_001])
def test_sosfiltfilt_is_scipys_bit_for_bit_1d(n: int) -> None:
    rng = np.random.default_rng(n)
    x = _signal(rng, n)
    for cutoff, fs in ((2.0, 200.0), (5.0, 100.0), (0.3, 50.0)):
        sos = dsp.butter2_lowpass_sos(cutoff, fs)
        ours = dsp.sosfiltfilt(sos, x)
        ref = np.asarray(signal.sosfiltfilt(sos, x), np.float64)
        assert ours.dtype == np.float64 and ours.shape == x.shape
        assert ours.tobytes() == ref.tobytes()


def test_sosfiltfilt_is_scipys_along_axis_0_and_1() -> None:
    rng = np.random.default_rng(3)
    x = np.stack([_signal(rng, 5000) for _ in range(3)], axis=1)          # (5000, 3)
    sos = dsp.butter2_lowpass_sos(5.0, 200.0)
    assert dsp.sosfiltfilt(sos, x, axis=0).tobytes() == np.asarray(
        signal.sosfiltfilt(sos, x, axis=0), np.float64).tobytes()
    xt = np.ascontiguousarray(x.T)
    assert dsp.sosfiltfilt(sos, xt, axis=1).tobytes() == np.asarray(
        signal.sosfiltfilt(sos, xt, axis=1), np.float64).tobytes()
    assert dsp.sosfiltfilt(sos, xt).tobytes() == np.asarray(
        signal.sosfiltfilt(sos, xt), np.float64).tobytes()


def test_sosfiltfilt_of_several_sections_is_scipys() -> None:
    """The padding and the cascaded initial state for more than one section (and a section with
    a zero coefficient, which shortens scipy's padding)."""
    rng = np.random.default_rng(5)
    x = _signal(rng, 3000)
    for order in (1, 3, 4, 5):
        sos = signal.butter(order, 4.0, fs=200.0, output="sos")
        assert dsp.sosfiltfilt(sos, x).tobytes() == np.asarray(
            signal.sosfiltfilt(sos, x), np.float64).tobytes(), order


def test_sosfiltfilt_rejects_short_inputs_and_bad_sections() -> None:
    sos = dsp.butter2_lowpass_sos(2.0, 200.0)
    with pytest.raises(ValueError, match="longer"):
        dsp.sosfiltfilt(sos, np.ones(9))
    with pytest.raises(ValueError, match="sos"):
        dsp.sosfiltfilt(np.ones((1, 5)), np.ones(100))


def test_sosfiltfilt_without_the_kernel_uses_scipys_public_function(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(dsp, "_load_kernel", lambda: None)
    x = _signal(np.random.default_rng(8), 2000)
    sos = dsp.butter2_lowpass_sos(2.0, 200.0)
    assert dsp.sosfiltfilt(sos, x).tobytes() == np.asarray(
        signal.sosfiltfilt(sos, x), np.float64).tobytes()


def test_filtering_imports_no_scipy_signal_and_leaves_it_importable() -> None:
    """In a fresh interpreter: the filter loads only scipy's kernel (no scipy.signal, stats,
    interpolate...); a later ``import scipy.signal`` still works and agrees."""
    code = (
        "import sys, numpy as np\n"
        "from ductam_logs.metrics import dsp\n"
        "x = np.sin(np.arange(5000) * 0.01)\n"
        "y = dsp.sosfiltfilt(dsp.butter2_lowpass_sos(2.0, 200.0), x)\n"
        "c = dsp.correlate_full(x, x[::-1])\n"
        "bad = [m for m in ('scipy.signal', 'scipy.stats', 'scipy.interpolate', 'scipy.fft')"
        " if m in sys.modules]\n"
        "assert not bad, bad\n"
        "from scipy import signal\n"
        "assert y.tobytes() == signal.sosfiltfilt(signal.butter(2, 2.0, fs=200.0,"
        " output='sos'), x).tobytes()\n"
        "assert signal.sosfilt(signal.butter(2, 2.0, fs=200.0, output='sos'), x).shape == x.shape\n"
        "print('ok')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"


def test_next_fast_len_is_scipys() -> None:
    sizes = [*range(1, 3000), 120_001, 240_001, 239_999, 1_000_003, 2**20 + 1]
    for n in sizes:
        assert dsp.next_fast_len_real(n) == sp_fft.next_fast_len(n, True), n


@pytest.mark.parametrize(("na", "nb"), [(1, 1), (1, 7), (7, 1), (2, 2), (5, 9), (100, 100),
                                        (1000, 999), (24_001, 23_000), (120_001, 119_500)])
def test_correlate_full_is_scipys_bit_for_bit(na: int, nb: int) -> None:
    rng = np.random.default_rng(na * 7 + nb)
    a, b = rng.standard_normal(na), rng.standard_normal(nb)
    ref = np.asarray(signal.correlate(a, b, mode="full", method="fft"), np.float64)
    ours = dsp.correlate_full(a, b)
    assert ours.tobytes() == ref.tobytes()
    lags = dsp.correlation_lags_full(na, nb)
    assert np.array_equal(lags, signal.correlation_lags(na, nb, mode="full"))
    # masks (0/1 floats) as the alignment correlates them, with a gap
    ma = (rng.uniform(size=na) > 0.1).astype(np.float64)
    mb = np.ones(nb)
    assert dsp.correlate_full(ma, mb).tobytes() == np.asarray(
        signal.correlate(ma, mb, mode="full", method="fft"), np.float64).tobytes()


def test_correlate_full_of_empty_inputs() -> None:
    assert dsp.correlate_full(np.zeros(0), np.ones(3)).size == 0
    with pytest.raises(ValueError, match="1-D"):
        dsp.correlate_full(np.ones((2, 2)), np.ones(2))


def test_correlator_reusing_spectra_is_scipys_for_every_pair() -> None:
    rng = np.random.default_rng(11)
    xs = [rng.standard_normal(3001) for _ in range(3)]
    ys = [rng.standard_normal(2500) for _ in range(3)]
    corr = dsp.FftCorrelator(3001, 2500)
    spec_x = [corr.spectrum_a(x) for x in xs]
    spec_y = [corr.spectrum_b(y) for y in ys]
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            ref = np.asarray(signal.correlate(x, y, mode="full", method="fft"), np.float64)
            assert corr.correlate(spec_x[i], spec_y[j]).tobytes() == ref.tobytes()
    with pytest.raises(ValueError, match="3001 samples"):
        corr.spectrum_a(ys[0])
