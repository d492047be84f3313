"""Tests of amblab.analysis.spectrum: amplitude spectrum, Welch PSD, decibels."""

import numpy as np
import pytest

from amblab.analysis.spectrum import DB_FLOOR, amplitude_spectrum, psd, to_db
from amblab.errors import ConfigError, SignalError

DT = 1e-4


@pytest.mark.parametrize("window", ["hann", None, "boxcar"])
@pytest.mark.parametrize("n", [2000, 2001])
def test_sinusoid_at_bin_reads_its_amplitude(window, n):
    t = np.arange(n) * DT
    df = 1.0 / (n * DT)
    k1, k2 = 37, 401
    x = 0.7 + 2.5 * np.cos(2 * np.pi * k1 * df * t + 0.3) + 0.4 * np.sin(2 * np.pi * k2 * df * t)
    f, a = amplitude_spectrum(x, DT, window=window)
    assert f.shape == a.shape == (n // 2 + 1,)
    np.testing.assert_allclose(f[[k1, k2]], [k1 * df, k2 * df])
    assert a[k1] == pytest.approx(2.5, rel=1e-10)
    assert a[k2] == pytest.approx(0.4, rel=1e-10)
    assert a[0] == pytest.approx(0.7, rel=1e-10)  # DC not doubled
    if window is None:  # rectangular: nothing leaks onto the other bins
        others = np.delete(a, [0, k1, k2])
        assert np.max(others) < 1e-12


def test_nyquist_bin_not_doubled():
    n = 1000
    x = 1.5 * np.cos(np.pi * np.arange(n) + 0.0)  # (-1)^i: the Nyquist frequency
    f, a = amplitude_spectrum(x, DT, window=None)
    assert f[-1] == pytest.approx(0.5 / DT)
    assert a[-1] == pytest.approx(1.5, rel=1e-12)


def test_hann_scalloping_loss_half_bin():
    """Half a bin off, the periodic Hann window reads 8/(3 pi) of the amplitude (-1.42 dB)."""
    n = 8192
    t = np.arange(n) * DT
    f_sig = 1000.5 / (n * DT)
    _, a = amplitude_spectrum(np.cos(2 * np.pi * f_sig * t), DT)
    assert a[1000] == pytest.approx(8 / (3 * np.pi), rel=1e-3)
    assert a[1001] == pytest.approx(8 / (3 * np.pi), rel=1e-3)


def test_two_dimensional_along_axis0():
    n = 1000
    t = np.arange(n) * DT
    x = np.column_stack([np.cos(2 * np.pi * 50 * t), 3 * np.sin(2 * np.pi * 120 * t)])
    f, a = amplitude_spectrum(x, DT)
    assert a.shape == (501, 2)
    assert a[np.argmin(abs(f - 50)), 0] == pytest.approx(1.0)
    assert a[np.argmin(abs(f - 120)), 1] == pytest.approx(3.0)
    np.testing.assert_allclose(a[:, 1], amplitude_spectrum(x[:, 1], DT)[1])


def test_custom_window_array():
    n = 500
    x = np.cos(2 * np.pi * 40 * np.arange(n) / n)
    _, a = amplitude_spectrum(x, 1.0 / n, window=np.hanning(n + 1)[:-1])
    assert a[40] == pytest.approx(1.0)


def test_psd_parseval_exact_single_rectangular_segment():
    x = np.random.default_rng(1).normal(0.3, 1.7, 4096)
    f, p = psd(x, DT, nperseg=x.size, window=None)
    assert f[1] == pytest.approx(1.0 / (x.size * DT))
    assert np.sum(p) * f[1] == pytest.approx(np.var(x), rel=1e-10)


def test_psd_white_noise_level_and_variance():
    """White noise of std sigma: one-sided density 2 sigma^2 dt, integral sigma^2."""
    sigma = 0.5
    x = np.random.default_rng(2).normal(0.0, sigma, (2**16, 2))
    f, p = psd(x, DT, nperseg=1024)
    assert p.shape == (513, 2)
    assert np.mean(p[1:-1]) == pytest.approx(2 * sigma**2 * DT, rel=0.02)
    np.testing.assert_allclose(np.sum(p, axis=0) * f[1], sigma**2, rtol=0.03)


def test_psd_sinusoid_integrates_to_half_amplitude_squared():
    t = np.arange(40000) * DT
    x = 2.0 * np.sin(2 * np.pi * 123.0 * t)
    f, p = psd(x, DT, nperseg=2048)
    assert np.sum(p) * f[1] == pytest.approx(2.0**2 / 2, rel=0.01)
    assert f[np.argmax(p)] == pytest.approx(123.0, abs=f[1])


def test_psd_default_nperseg():
    f, _ = psd(np.random.default_rng(0).normal(size=1000), DT)
    assert f.size == 129  # 256-sample segments
    f, _ = psd(np.random.default_rng(0).normal(size=100), DT)
    assert f.size == 51  # short signal: one segment


def test_spectrum_errors():
    x = np.ones(100)
    for bad_dt in (0.0, -1.0, np.nan, "a"):
        with pytest.raises(ConfigError):
            amplitude_spectrum(x, bad_dt)
        with pytest.raises(ConfigError):
            psd(x, bad_dt)
    y = x.copy()
    y[5] = np.nan
    with pytest.raises(SignalError):
        amplitude_spectrum(y, DT)
    with pytest.raises(SignalError):
        psd(y, DT)
    with pytest.raises(SignalError):
        amplitude_spectrum(np.ones((3, 3, 3)), DT)
    with pytest.raises(SignalError):
        amplitude_spectrum([1.0], DT)
    with pytest.raises(ConfigError):
        amplitude_spectrum(x, DT, window="no-such-window")
    with pytest.raises(ConfigError):
        amplitude_spectrum(x, DT, window=np.ones(99))
    for bad in (1, 101, 2.5, True):
        with pytest.raises(ConfigError):
            psd(x, DT, nperseg=bad)


def test_to_db():
    assert to_db(10.0) == pytest.approx(20.0)
    assert to_db(10.0, power=True) == pytest.approx(10.0)
    assert to_db(-0.5, ref=0.5) == pytest.approx(0.0)
    assert to_db(3.0) == pytest.approx(9.5424250943932)
    assert to_db(0.0) == DB_FLOOR == -300.0
    assert to_db(0.0, power=True) == DB_FLOOR
    assert to_db(np.inf) == np.inf
    assert np.isnan(to_db(np.nan))
    out = to_db(np.array([1e-3, 1.0, 1e3j]))
    assert isinstance(out, np.ndarray)
    np.testing.assert_allclose(out, [-60.0, 0.0, 60.0])
    assert isinstance(to_db(2.0), float)
    for bad in (0.0, -1.0, np.inf, None):
        with pytest.raises(ConfigError):
            to_db(1.0, ref=bad)
