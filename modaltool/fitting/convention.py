"""Which sign convention the FRFs are in, told by the data: the phase through a resonance.

A mode's term ``r/(jω − λ) + r̄/(jω − λ̄)`` (``λ = −ζωn + jωd``, the convention of
:mod:`modaltool.model.modal`) turns the phase of any FRF it dominates *down* by π through its
resonance, whatever the sign or phase of its residue: driving point or transfer, receptance,
mobility or accelerance (the factors ``jω`` are smooth across a peak). FRFs written in the
``e^(−jωt)`` convention, or exported as their complex conjugates, turn it *up*, and every pole
fitted to them has negative damping: no mode is stable, and the fit finds none. So the phase
slope at the clear peaks tells the convention; the fit conjugates FRFs whose peaks all say
``e^(−jωt)``, and says so (:func:`modaltool.fitting.core.fit_modes`).

The test at each peak: the lines around it where the summed power ``Σ|H|²`` is at least a
quarter of the peak's (its half-power band widened to about ±√3 half-widths, where one mode
turns the phase by about 120°), and one line more on each side. Over them, each FRF's phase
increments from line to line, weighted by the product of the two magnitudes, give its mean
step, times the number of steps: its turn (weighted to the peak's centre, where the phase moves
fastest, so a lone mode gives 130–150°, the 2 % SDOF of the example −2.6 rad). The FRFs'
turns are averaged with their share of the peak's power as weights (the FRFs the mode dominates
count most, the noise between peaks little). A peak votes when its turn is more than
:data:`MIN_TURN` either way. Only clear peaks vote, :data:`MIN_PROMINENCE_DB` above their
surroundings (noise between modes makes peaks of 10 dB whose phase turns either way), one
vote each: a strong peak among many has no more say than the others, since one mode of a
real set can show a rising phase (a modelling artefact of two close modes, or a channel's
fault). The FRFs are conjugated when :data:`AGREE` of the votes say "rising".
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["phase_turns", "conjugated", "MIN_TURN", "AGREE", "MIN_PROMINENCE_DB", "MAX_PEAKS"]

#: a peak votes when its weighted phase turn is at least this (rad) up or down
MIN_TURN = math.pi / 4
#: the share of the votes that must say "rising" for the FRFs to be conjugated
AGREE = 0.9
#: the peaks that vote stand this far (dB) above their surroundings in ``Σ|H|²``
MIN_PROMINENCE_DB = 20.0
#: at most this many peaks vote (the strongest)
MAX_PEAKS = 12


def phase_turns(f: np.ndarray, Y: np.ndarray) -> list[tuple[float, float, float]]:
    """The clear peaks of the summed power and the phase turn through each.

    Parameters
    ----------
    f : ndarray, shape (n_f,)
        Lines, Hz.
    Y : ndarray, complex, shape (n_frf, n_f)
        FRFs, any quantity.

    Returns
    -------
    list of (frequency_hz, turn_rad, power)
        Per peak (the :data:`MAX_PEAKS` strongest of those :data:`MIN_PROMINENCE_DB` above
        their surroundings): its line's frequency, the weighted phase turn across it (negative
        for a resonance in the ``e^(+jωt)`` convention) and its summed power.

    Examples
    --------
    >>> import numpy as np
    >>> f = np.arange(1.0, 100.0, 0.25)
    >>> lam = -0.02 * 2 * np.pi * 40 + 2j * np.pi * 40
    >>> s = 2j * np.pi * f
    >>> H = 1 / (s - lam) + 1 / (s - np.conj(lam))
    >>> [(hz, round(turn, 1)) for hz, turn, _ in phase_turns(f, H[None, :])]
    [(40.0, -2.6)]
    """
    from modaltool.fitting.checks import peaks

    f = np.asarray(f, float)
    Y = np.asarray(Y, complex).reshape(-1, f.size)
    p = np.sum(np.abs(Y) ** 2, axis=0)
    if f.size < 5 or not np.any(p > 0):
        return []
    db = 10 * np.log10(p + 1e-300 * max(float(p.max()), 1e-300))
    idx = peaks(db, MIN_PROMINENCE_DB)
    idx = idx[np.argsort(-p[idx])][:MAX_PEAKS]
    out = []
    for i in idx:
        lo = i
        while lo > 0 and p[lo - 1] >= p[i] / 4:
            lo -= 1
        hi = i
        while hi < f.size - 1 and p[hi + 1] >= p[i] / 4:
            hi += 1
        lo, hi = max(lo - 1, 0), min(hi + 1, f.size - 1)
        a, b = Y[:, lo:hi], Y[:, lo + 1:hi + 1]
        w = np.abs(a) * np.abs(b)
        if not np.any(w > 0):
            continue
        steps = np.angle(b * np.conj(a))  # (n_frf, lines): each FRF's increments
        # each FRF's turn, weighted over the FRFs by their share of the peak's power
        row_w = np.sum(w, axis=1)
        turn = np.sum(steps * w, axis=1) / np.where(row_w > 0, row_w, 1.0) * (hi - lo)
        out.append((float(f[i]), float(np.sum(turn * row_w) / np.sum(row_w)), float(p[i])))
    return out


def conjugated(f: np.ndarray, Y: np.ndarray) -> tuple[bool, list[float]]:
    """Whether the FRFs are in the ``e^(−jωt)`` convention (their phase rises through the clear
    peaks), and the peaks that say so (Hz).

    Parameters
    ----------
    f : ndarray, shape (n_f,)
        Lines, Hz.
    Y : ndarray, complex, shape (n_frf, n_f)
        FRFs, any quantity (the band the fit will use).

    Returns
    -------
    (bool, list of float)
        True when :data:`AGREE` of the voting peaks (:func:`phase_turns`, a turn over
        :data:`MIN_TURN` either way) rise; the rising peaks' frequencies, Hz (else ``[]``).

    Examples
    --------
    >>> import numpy as np
    >>> f = np.arange(1.0, 100.0, 0.25)
    >>> lam = -0.02 * 2 * np.pi * 40 + 2j * np.pi * 40
    >>> s = 2j * np.pi * f
    >>> H = (1 / (s - lam) + 1 / (s - np.conj(lam)))[None, :]
    >>> conjugated(f, H)
    (False, [])
    >>> conjugated(f, H.conj())
    (True, [40.0])
    """
    turns = phase_turns(f, Y)
    up = [hz for hz, t, _ in turns if t >= MIN_TURN]
    down = [hz for hz, t, _ in turns if t <= -MIN_TURN]
    if up and len(up) >= AGREE * (len(up) + len(down)):
        return True, sorted(up)
    return False, []
