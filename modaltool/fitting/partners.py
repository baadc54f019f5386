"""Close partners: the second mode of a close pair that the clustering took as the first's
scatter (step 4 of :func:`~modaltool.fitting.core.fit_modes`, after the local recovery).

Two modes a few lines apart (0.3 % on a lab frame's 125.2 / 125.6 Hz pair, one hammer point
and three sensors) lie inside one cluster's neighbourhood in the complex plane: the stable
clustering keeps one pole per order and drops the other as scatter, and the kept pole sits
between the two, too damped (0.45 % where either mode has 0.3-0.4 %). The diagram still shows
the pair: from some order on it holds **two pole series side by side at the same orders**. A
single mode's scatter does not make a second series that persists; a single peak fitted by two
poles does make one, but its two residues are a pair turned in phase the opposite ways about
the single pole's (their imaginary parts cancel to make one peak), which two lightly damped
modes are not.

A kept pole's partner is therefore taken when

- a diagram holds a second series beside the pole (:func:`twin_series`) over a third of its
  orders (:data:`SERIES_SHARE`), more than :data:`APART_LINES` lines from the kept pole at
  each order and from every other kept pole;
- refined as a pair with it (the other poles fixed), both stay where they started
  (:func:`~.refine.wandered`), stable, not over-damped, still :data:`APART_LINES` lines apart;
- both residues' lines lie within :data:`MAX_ROTATION` of the single pole's
  (:func:`residue_rotation`);
- the shapes differ by more than the noise allows (at least two FRFs: one FRF cannot show two
  shapes), and each is not complex (MPC ≥ 0.7) unless its band needs it ten times over (F ≥
  250, the validation's rule for a roving test's scatter);
- and its own band needs the new pole (F ≥ 25, ≥ 5 noise levels:
  :func:`~.quality.local_share`).

The pair is kept as refined, the other poles as they were: refined all together afterwards,
the neighbours of a pair moved (on one of the lab frame's hammer-point files its 130 Hz mode's
damping fell from 0.85 % to 0.24 %, and its 135 Hz mode became doubtful). What is taken still
goes through the quality model.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from modaltool.fitting.checks import line_spacing
from modaltool.fitting.lsfd import lsfd, refine_poles
from modaltool.fitting.processing import MAX_DAMPING, true_damping, window_shift
from modaltool.fitting.refine import near_lines, wandered
from modaltool.fitting.select import STRONG, noise_weights
from modaltool.fitting.stabilisation import SETTLED, StabilisationDiagram, mac_rows
from modaltool.model.modal import mpc, pole_from

__all__ = ["twin_series", "residue_rotation", "close_partners", "split_pair", "SERIES_SHARE", "APART_LINES",
           "MAX_ROTATION"]

#: the share of a diagram's orders the second series must span
SERIES_SHARE = 1.0 / 3.0
#: the two poles of a pair are at least this many lines apart (resolved by the record)
APART_LINES = 2.0
#: the largest angle (degrees) between a partner's residue line and the single pole's
MAX_ROTATION = 20.0
#: the series' poles lie within this fraction of their median frequency (the clustering's
#: neighbourhood)
SERIES_TOL = 0.003
#: a series is looked for within this fraction of the kept pole's frequency (at least
#: WINDOW_LINES lines); farther, a second mode makes a cluster of its own
WINDOW = 0.01
WINDOW_LINES = 3.0
#: the shapes of a pair differ when 1 − MAC exceeds this many times 1/snr² (what noise alone
#: gives two estimates of one shape)
DISTINCT_NOISE = 9.0


def twin_series(diagram: StabilisationDiagram, f0: float, df: float, *,
                share: float = SERIES_SHARE) -> complex | None:
    """The second pole series beside the frequency ``f0`` in a stabilisation diagram, or None.

    At each order, of the poles within :data:`WINDOW` (at least :data:`WINDOW_LINES` lines) of
    ``f0`` with a status in :data:`~.stabilisation.SETTLED`, the one nearest ``f0`` is the kept pole's
    and the nearest of the others that lies :data:`APART_LINES` lines or more from it is the
    twin. The twins within :data:`SERIES_TOL` of their median frequency make the series, when
    they span ``share`` of the diagram's orders (at least 3).

    Parameters
    ----------
    diagram : StabilisationDiagram
    f0 : float
        The kept pole's frequency, Hz.
    df : float
        The line spacing, Hz.
    share : float
        The share of the diagram's orders the series must span.

    Returns
    -------
    complex or None
        The series' median pole (median frequency and damping, rad/s).

    Examples
    --------
    >>> import numpy as np
    >>> from types import SimpleNamespace as D
    >>> from modaltool.model.modal import pole_from as pole
    >>> orders = list(range(2, 42, 2))
    >>> poles = [np.array([pole(100.0, 0.004)] + ([pole(99.6, 0.003)] if n > 20 else []))
    ...          for n in orders]
    >>> d = D(orders=orders, poles=poles, status=[["s"] * p.size for p in poles])
    >>> p = twin_series(d, 100.0, 0.1)   # 10 of 20 orders: half
    >>> round(abs(p) / (2 * np.pi), 2), round(-p.real / abs(p), 4)
    (99.6, 0.003)
    >>> twin_series(d, 100.0, 0.1, share=0.6) is None
    True
    """
    window = max(WINDOW * f0, WINDOW_LINES * df)
    twins = []
    for lam, st in zip(diagram.poles, diagram.status, strict=True):
        fr = np.abs(lam) / (2 * math.pi)
        idx = [i for i, s in enumerate(st) if s in SETTLED and abs(fr[i] - f0) <= window]
        if len(idx) < 2:
            continue
        own = min(idx, key=lambda i: abs(fr[i] - f0))
        others = [i for i in idx if abs(fr[i] - fr[own]) >= APART_LINES * df]
        if others:
            twins.append(lam[min(others, key=lambda i: abs(fr[i] - f0))])
    need = max(3, int(math.ceil(share * len(diagram.orders))))
    if len(twins) < need:
        return None
    tw = np.array(twins)
    wn = np.abs(tw)
    mid = float(np.median(wn))
    tw = tw[np.abs(wn - mid) <= SERIES_TOL * mid]
    if tw.size < need:
        return None
    return pole_from(float(np.median(np.abs(tw))) / (2 * math.pi),
                     float(np.median(-tw.real / np.abs(tw))))


def _line_deg(r: ArrayLike) -> float:
    """The angle (degrees, in (−90, 90]) of the line a complex vector's entries lie along:
    half the angle of ``Σ r²`` (each entry weighted by its magnitude squared)."""
    return 0.5 * math.degrees(float(np.angle(np.sum(np.asarray(r, complex) ** 2))))


def residue_rotation(a: ArrayLike, b: ArrayLike) -> float:
    """The angle (degrees, 0-90) between the lines in the complex plane along which two
    residue vectors' entries lie.

    A lightly damped mode's residues lie along one line (the imaginary axis for a normal mode's
    receptance residues); two poles fitted to one peak have residues turned the opposite ways
    about it, by tens of degrees.

    Examples
    --------
    >>> round(residue_rotation([1j, -0.5j], [2j, -1j]), 6)
    0.0
    >>> round(residue_rotation([1j, -0.5j], [1 + 1j, -0.5 - 0.5j]), 6)
    45.0
    """
    d = abs(_line_deg(a) - _line_deg(b)) % 180.0
    return min(d, 180.0 - d)


def _refine_pair(f, Y, quantity, lam, i, p0, wk, *, band, zmax):
    """The pole ``p0`` refined as a pair with the kept pole ``lam[i]``, the neighbouring poles
    fixed, on the lines near the two: ``(pair, fixed, lines)``, or None when either pole
    leaves its start (:func:`~.refine.wandered`), is unstable or over-damped (``zmax``), the two
    end under :data:`APART_LINES` lines apart, the new one lies outside ``band`` or within
    APART_LINES lines of a neighbour."""
    df = line_spacing(f)
    fr = np.abs(lam) / (2 * math.pi)
    s = near_lines(f, np.array([p0, lam[i]]), quantity)
    lo, hi = f[s][0], f[s][-1]
    fixed = [j for j in range(lam.size) if j != i and lo - (hi - lo) <= fr[j] <= hi + (hi - lo)]
    trial = np.concatenate([[p0, lam[i]], lam[fixed]])
    pair = refine_poles(f[s], Y[:, s], trial, quantity, frf_weights=wk, free=[0, 1])[:2]
    fp = np.abs(pair) / (2 * math.pi)
    zp = true_damping(pair, quantity)
    if (wandered(f, trial[:2], pair, quantity).any() or np.any(pair.real >= 0)
            or np.any(zp <= 0) or np.any(zp > zmax)
            or abs(fp[0] - fp[1]) < APART_LINES * df
            or not band[0] <= fp[0] <= band[1]
            or (fixed and np.min(np.abs(fr[fixed] - fp[0])) < APART_LINES * df)):
        return None
    return pair, fixed, s


def _with_pair(lam, i, pair) -> np.ndarray:
    """``lam`` with ``lam[i]`` replaced by the kept pole's refined value (``pair[1]``) and the
    partner (``pair[0]``) appended last."""
    out = lam.copy()
    out[i] = pair[1]
    return np.append(out, pair[0])


def _shares(f, Y, quantity, lam, wk, ks) -> list:
    """``(F, snr)`` in its own band (:func:`~.quality.local_share`) of each pole ``lam[k]``,
    ``k`` in ``ks``, with the residues of the whole fit."""
    from modaltool.fitting.quality import local_share

    res = lsfd(f, Y, lam, quantity).residues
    return [local_share(f, Y, lam, quantity, wk, k, res, shift=window_shift(quantity))
            for k in ks]


def split_pair(f: np.ndarray, Y: np.ndarray, quantity: Any, lam: np.ndarray, i: int,
               f_hz: float, *, band: tuple[float, float]) -> np.ndarray | None:
    """The kept pole ``lam[i]`` split into two at a frequency a person asked for (``fit --near``
    with two frequencies that the one pole stands for): a pole started at ``f_hz`` with
    ``lam[i]``'s damping, refined as a pair with it (:func:`_refine_pair`) and needed by its
    own band (F ≥ 25, ≥ 5 noise levels: :func:`~.quality.local_share`). Returns the poles
    with ``lam[i]`` replaced by its refined partner and the new pole appended (last), or None
    when the data do not hold the pair apart. The shapes are not compared (the person asking
    knows there are two modes); the modes asked for are judged by the quality model as any,
    and its doubts are warned.

    Examples
    --------
    >>> import numpy as np
    >>> f = np.arange(100.0, 150.0, 0.125)
    >>> s = 2j * np.pi * f
    >>> def acc(fz, z, shape):
    ...     p = pole_from(fz, z)
    ...     r = np.asarray(shape)[:, None] / (2j * p.imag)
    ...     return s ** 2 * (r / (s - p) + np.conj(r) / (s - np.conj(p)))
    >>> Y = acc(125.2, 0.003, [1.0, 0.5, -0.3]) + acc(125.6, 0.0036, [1.0, -0.6, 0.8])
    >>> lam = split_pair(f, Y, "accelerance", np.array([pole_from(125.45, 0.0045)]), 0, 125.6,
    ...                  band=(100.0, 150.0))
    >>> [round(float(abs(p)) / (2 * np.pi), 2) for p in lam]
    [125.2, 125.6]
    """
    if not band[0] <= f_hz <= band[1]:
        return None
    from modaltool.fitting.quality import LOCAL_F_MIN, SOFT_SNR

    z = float(np.clip(true_damping(lam[i:i + 1], quantity)[0], 1e-4, MAX_DAMPING))
    wk = noise_weights(f, Y, lam, quantity)
    got = _refine_pair(f, Y, quantity, lam, i, pole_from(f_hz, z), wk, band=band,
                       zmax=MAX_DAMPING)
    if got is None:
        return None
    out = _with_pair(lam, i, got[0])
    (F, snr), = _shares(f, Y, quantity, out, wk, [out.size - 1])
    return out if F >= LOCAL_F_MIN and snr >= SOFT_SNR else None


def close_partners(f: np.ndarray, Y: np.ndarray, quantity: Any, lam: np.ndarray,
                   diagrams: Sequence[StabilisationDiagram], *, shape_idx: Sequence[int] | None,
                   band: tuple[float, float]) -> tuple[np.ndarray, list[float]]:
    """The kept poles ``lam`` with the close partners the data show (module docstring).

    Parameters
    ----------
    f : ndarray, shape (n_f,)
        Lines, Hz.
    Y : ndarray, complex, shape (n_frf, n_f)
    quantity : str or FRFModel
    lam : ndarray, complex
        The poles kept so far (rad/s).
    diagrams : sequence of StabilisationDiagram
    shape_idx : sequence of int or None
        The FRFs a shape is read from (None: all).
    band : (float, float)
        The fitted band, Hz.

    Returns
    -------
    lam : ndarray, complex
        The poles, partners added (sorted by frequency).
    added : list of float
        The partners' frequencies, Hz.
    """
    from modaltool.fitting.quality import DAMPING_ABOVE, LOCAL_F_MIN, SOFT_MPC, SOFT_SNR

    idx = list(shape_idx) if shape_idx is not None else list(range(Y.shape[0]))
    if lam.size == 0 or len(idx) < 2 or not diagrams:
        return lam, []
    df = line_spacing(f)
    zmax = min(MAX_DAMPING, DAMPING_ABOVE * float(np.median(true_damping(lam, quantity))))
    wk = None
    added: list[float] = []
    start = lam.copy()
    for i0 in range(start.size):
        f0 = abs(start[i0]) / (2 * math.pi)
        fr = np.abs(lam) / (2 * math.pi)
        i = int(np.argmin(np.abs(fr - f0)))
        twins = [p for d in diagrams if d.band[0] <= f0 <= d.band[1]
                 for p in [twin_series(d, f0, df)] if p is not None]
        if not twins:
            continue
        p0 = twins[0]
        rest = np.delete(fr, i)
        if rest.size and np.min(np.abs(rest - abs(p0) / (2 * math.pi))) < APART_LINES * df:
            continue  # another kept pole's
        if wk is None:
            wk = noise_weights(f, Y, lam, quantity)
        got = _refine_pair(f, Y, quantity, lam, i, p0, wk, band=band, zmax=zmax)
        if got is None:
            continue
        pair, fixed, s = got
        fp = np.abs(pair) / (2 * math.pi)
        r = lsfd(f[s], Y[:, s], np.concatenate([pair, lam[fixed]]), quantity).residues
        single = lsfd(f[s], Y[:, s], np.concatenate([[lam[i]], lam[fixed]]), quantity).residues[0]
        ra, rb = r[0][idx], r[1][idx]
        if max(residue_rotation(ra, single[idx]), residue_rotation(rb, single[idx])) > MAX_ROTATION:
            continue
        cand = _with_pair(lam, i, pair)
        (F, snr), (F_b, snr_b) = _shares(f, Y, quantity, cand, wk, [cand.size - 1, i])
        if not (F >= LOCAL_F_MIN and snr >= SOFT_SNR):
            continue
        # a complex shape is doubtful unless the band needs the pole ten times over (a roving
        # test's frequency scatter turns each FRF's residue: the validation's rule, .select)
        if any(mpc(v) < SOFT_MPC and Fv < STRONG * LOCAL_F_MIN for v, Fv in ((ra, F), (rb, F_b))):
            continue
        if 1.0 - mac_rows(ra, rb) < DISTINCT_NOISE / min(snr, snr_b) ** 2:
            continue  # one shape, as far as the noise tells
        lam = cand
        added.append(float(fp[0]))
    return lam[np.argsort(np.abs(lam))], sorted(added)
