"""Notch filters for the modes of a report (REFERENCES.md §6).

Continuous ``N(s) = (s² + 2ζ_z ω_n s + ω_n²)/(s² + 2ζ_p ω_n s + ω_n²)``: unit gain at DC and far
above, depth ``ζ_z/ζ_p`` at ω_n, −3 dB width ≈ ``2 ζ_p f_n`` for a deep notch. Discrete by the
bilinear transform prewarped at ω_n (``Ω = tan(π f_n/f_s)``), so the discrete notch sits exactly at
f_n::

    b = [1 + 2ζ_zΩ + Ω², 2(Ω² − 1), 1 − 2ζ_zΩ + Ω²]/a0
    a = [1, 2(Ω² − 1)/a0, (1 − 2ζ_pΩ + Ω²)/a0],   a0 = 1 + 2ζ_pΩ + Ω²
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import InputError
from ..modal import ModalModel
from ._common import DesignMode, DesignWarning, check_positive, pick_modes

__all__ = ["NotchFilter", "NotchDesign", "notch_biquad", "notch_response", "design_notch"]

DEFAULT_ZETA_POLE = 0.1


def notch_biquad(frequency_hz: float, zeta_zero: float, zeta_pole: float, fs: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Discrete notch biquad by the bilinear transform prewarped at ``frequency_hz``.

    Parameters
    ----------
    frequency_hz : float
        Notch frequency f_n, Hz (0 < f_n < fs/2).
    zeta_zero, zeta_pole : float
        Damping of the zeros and poles (depth ζ_z/ζ_p).
    fs : float
        Sample rate, Hz.

    Returns
    -------
    b, a : ndarray, shape (3,)
        Numerator and denominator in z⁻¹, ``a[0] = 1``.
    """
    fn = check_positive("frequency_hz", frequency_hz)
    fs = check_positive("fs", fs)
    if fn >= fs / 2:
        raise InputError(f"notch frequency {fn:g} Hz is at or above Nyquist ({fs / 2:g} Hz)",
                         hint="raise --fs or drop that mode")
    W = math.tan(math.pi * fn / fs)
    a0 = 1 + 2 * zeta_pole * W + W * W
    b = np.array([1 + 2 * zeta_zero * W + W * W, 2 * (W * W - 1), 1 - 2 * zeta_zero * W + W * W]) / a0
    a = np.array([1.0, 2 * (W * W - 1) / a0, (1 - 2 * zeta_pole * W + W * W) / a0])
    return b, a


def notch_response(b, a, frequency_hz, fs: float):
    """Frequency response of a discrete biquad ``(b, a)`` at ``frequency_hz`` (complex)."""
    f = np.asarray(frequency_hz, float)
    z1 = np.exp(-2j * np.pi * f / fs)
    return (b[0] + b[1] * z1 + b[2] * z1 ** 2) / (a[0] + a[1] * z1 + a[2] * z1 ** 2)


@dataclass(frozen=True)
class NotchFilter:
    """One notch: continuous ``num/den`` in s (rad/s) and discrete ``b/a`` in z⁻¹."""

    mode: DesignMode
    frequency_hz: float
    zeta_zero: float
    zeta_pole: float
    fs: float
    b: tuple
    a: tuple
    num: tuple
    den: tuple
    depth_db: float
    phase_deg_at_crossover: float | None
    phase_deg_at_crossover_continuous: float | None

    def to_dict(self) -> dict:
        d = {"frequency_hz": self.frequency_hz, "zeta_zero": self.zeta_zero,
             "zeta_pole": self.zeta_pole, "b": list(self.b), "a": list(self.a),
             "continuous": {"num": list(self.num), "den": list(self.den)},
             "depth_db": self.depth_db, "mode": self.mode.to_dict()}
        if self.phase_deg_at_crossover is not None:
            d["phase_deg_at_crossover"] = self.phase_deg_at_crossover
            d["phase_deg_at_crossover_continuous"] = self.phase_deg_at_crossover_continuous
        return d


@dataclass(frozen=True)
class NotchDesign:
    """Notches for the chosen modes, their total phase at the crossover frequency."""

    filters: tuple
    fs: float
    crossover_hz: float | None
    phase_deg_at_crossover: float | None

    def to_dict(self) -> dict:
        d = {"fs": self.fs, "filters": [f.to_dict() for f in self.filters]}
        if self.crossover_hz is not None:
            d["crossover_hz"] = self.crossover_hz
            d["phase_deg_at_crossover"] = self.phase_deg_at_crossover
        return d


def design_notch(target, *, fs: float, depth_db: float = 20.0, width_hz: float | None = None,
                 modes: Sequence[int] | None = None, crossover_hz: float | None = None,
                 damping_ratio: float | None = None, name: str | None = None) -> NotchDesign:
    """Notch biquads for the dominant (or chosen) modes of a report.

    Parameters
    ----------
    target : ModalModel, float or sequence of float
        A report, or notch frequencies in Hz.
    fs : float
        Controller sample rate, Hz.
    depth_db : float
        Depth at the notch frequency, dB (> 0; default 20 → ζ_z = ζ_p/10).
    width_hz : float, optional
        Width of each notch, Hz: ``ζ_p = width/(2 f_n)``; default ζ_p = 0.1 (20 % of f_n).
    modes : sequence of int, optional
        1-based mode numbers (default the dominant mode).
    crossover_hz : float, optional
        Report the phase the notches add at this frequency (negative = lag), degrees.
    damping_ratio : float, optional
        Unused for the design; recorded with plain frequencies.
    name : str, optional
        Report file name, for messages.

    Returns
    -------
    NotchDesign

    Warns
    -----
    DesignWarning
        For a notch above 0.4 fs, where the discrete filter is cramped near Nyquist.
    """
    fs = check_positive("fs", fs)
    depth_db = check_positive("depth_db", depth_db)
    if crossover_hz is not None:
        crossover_hz = check_positive("crossover_hz", crossover_hz)
    if isinstance(target, ModalModel):
        dms = pick_modes(target, modes, name)
    else:
        fl = [target] if np.isscalar(target) else list(target)
        dms = [DesignMode(check_positive("frequency_hz", f), float(damping_ratio or 0.0)) for f in fl]
    filters = []
    total, total_c = 0.0, 0.0
    for dm in dms:
        fn = dm.frequency_hz
        zp = DEFAULT_ZETA_POLE if width_hz is None else check_positive("width_hz", width_hz) / (2 * fn)
        zz = zp * 10 ** (-depth_db / 20)
        if fn > 0.4 * fs and fn < fs / 2:
            warnings.warn(f"notch at {fn:.4g} Hz is above 0.4 fs ({0.4 * fs:.4g} Hz): the discrete "
                          "notch is cramped near Nyquist and adds phase lag; raise the sample rate",
                          DesignWarning, stacklevel=2)
        b, a = notch_biquad(fn, zz, zp, fs)
        wn = 2 * math.pi * fn
        ph = phc = None
        if crossover_hz is not None:
            if crossover_hz >= fs / 2:
                raise InputError(f"crossover {crossover_hz:g} Hz is above Nyquist ({fs / 2:g} Hz)")
            ph = math.degrees(np.angle(notch_response(b, a, crossover_hz, fs)))
            s = 2j * math.pi * crossover_hz
            phc = math.degrees(np.angle((s * s + 2 * zz * wn * s + wn * wn)
                                        / (s * s + 2 * zp * wn * s + wn * wn)))
            total += ph
            total_c += phc
        filters.append(NotchFilter(dm, fn, zz, zp, fs, tuple(float(x) for x in b),
                                   tuple(float(x) for x in a), (1.0, 2 * zz * wn, wn * wn),
                                   (1.0, 2 * zp * wn, wn * wn), float(depth_db), ph, phc))
    return NotchDesign(tuple(filters), fs, crossover_hz, total if crossover_hz is not None else None)
