"""Harmonics are not modes: the kurtosis test of a band-passed response.

In operation a structure also carries periodic components — motor orders, gear mesh, a
spindle's tooth-pass, a pump — which show in the output spectra as sharp peaks with almost no
damping, and which a modal estimator fits as poles. They are told apart from modes by the
distribution of the response band-passed around the peak (Brincker, Andersen & Møller 2007,
"Identification of harmonic components in operational modal analysis"): a mode driven by
broadband random forces gives a narrow-band Gaussian signal, kurtosis 3; a sinusoid ``A cos(ωt
+ φ)`` has the bimodal density ``1/(π√(A² − x²))`` and kurtosis 1.5. A harmonic on top of a
mode gives a value between.
"""
from __future__ import annotations

import math

import numpy as np

from modaltool.errors import InputError

__all__ = ["band_kurtosis", "HARMONIC_KURTOSIS", "MIXED_KURTOSIS"]

#: below this the band-passed response is a sinusoid more than noise: a harmonic
HARMONIC_KURTOSIS = 2.0
#: below this (and above the first) a harmonic shares the peak with a mode
MIXED_KURTOSIS = 2.6


def band_kurtosis(y, fs: float, f_hz: float, half_width_hz: float) -> np.ndarray:
    """Kurtosis ``E[x⁴]/E[x²]²`` of each channel band-passed to ``f ± half_width``.

    The band-pass is ideal (the record's spectrum zeroed outside the band, one FFT each
    way); the band holds at least 3 lines of the record.

    Parameters
    ----------
    y : array_like, shape (n_ch, n)
        Responses.
    fs : float
        Sample rate, Hz.
    f_hz, half_width_hz : float
        Centre and half-width of the band, Hz.

    Returns
    -------
    ndarray, shape (n_ch,)
        3 for Gaussian noise, 1.5 for a sinusoid (nan for a silent channel).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(200_000) / 100.0
    >>> rng = np.random.default_rng(0)
    >>> y = np.vstack([np.cos(2 * np.pi * 12.5 * t + 0.3), rng.standard_normal(t.size)])
    >>> k = band_kurtosis(y, 100.0, 12.5, 0.5)
    >>> round(float(k[0]), 2), bool(abs(k[1] - 3) < 0.2)
    (1.5, True)
    """
    y = np.atleast_2d(np.asarray(y, float))
    if y.ndim != 2 or y.shape[1] < 64:
        raise InputError(f"responses must be (n_ch, n ≥ 64), got shape {y.shape}")
    fs, f_hz, hw = float(fs), float(f_hz), float(half_width_hz)
    if not (fs > 0 and 0 < f_hz < fs / 2 and hw > 0 and math.isfinite(hw)):
        raise InputError(f"band {f_hz:g} ± {hw:g} Hz is not inside 0 … fs/2 = {fs / 2:g} Hz")
    n = y.shape[1]
    df = fs / n
    hw = max(hw, 1.5 * df)
    Y = np.fft.rfft(y - y.mean(axis=1, keepdims=True), axis=1)
    f = np.arange(Y.shape[1]) * df
    Y[:, np.abs(f - f_hz) > hw] = 0
    x = np.fft.irfft(Y, n, axis=1)
    m2 = np.mean(x ** 2, axis=1)
    m4 = np.mean(x ** 4, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(m2 > 0, m4 / np.where(m2 > 0, m2, 1) ** 2, np.nan)
