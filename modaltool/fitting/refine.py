"""Pole refinement by variable-projection least squares on all FRFs (step 5 of
:func:`~modaltool.fitting.core.fit_modes`), on the lines near the poles, block by block over
many lines or many poles; and refinement alternated with the validation until nothing changes.
"""
from __future__ import annotations

import math

import numpy as np

from modaltool.fitting.checks import line_spacing
from modaltool.fitting.lsfd import refine_poles
from modaltool.fitting.processing import MAX_DAMPING, true_damping, window_shift
from modaltool.fitting.select import eliminate, noise_weights


def _half_widths(f, lam, spec, width=10.0):
    """Half-width (Hz) of the lines each pole's refinement looks at: ``width`` half-power
    bandwidths, at least 1 % of its frequency and 8 lines."""
    fr = np.abs(lam) / (2 * math.pi)
    z = np.clip(true_damping(lam, spec), 0.0, None) + window_shift(spec) / np.abs(lam)
    df = line_spacing(f)
    return fr, np.maximum.reduce([width * z * fr, 0.01 * fr, np.full(fr.shape, 8 * df)])


def near_lines(f, lam, spec, width=10.0):
    """Lines within ``width`` half-power bandwidths (at least 1 % and 8 lines) of any pole:
    where the data say something about the poles. The refinement runs on these only."""
    fr, half = _half_widths(f, lam, spec, width)
    sel = np.zeros(f.size, bool)
    for c, h in zip(fr, half, strict=True):
        sel |= np.abs(f - c) <= h
    return sel if sel.sum() >= 16 else np.ones(f.size, bool)


#: a refinement over more lines than this, or of more poles than MAX_BLOCK, is done block by
#: block (poles whose line ranges overlap, at most MAX_BLOCK of them)
BLOCK_LINES = 3000
MAX_BLOCK = 6
#: Gauss-Seidel sweeps over the blocks when a chain of overlapping modes was cut
SWEEPS = 4
#: a fixed pole enters a block's model when REACH times its half-width reaches the block
REACH = 3.0
#: a pole the refinement moves by more than WANDER half-power half-widths (ζ·f) and more than
#: WANDER_LINES lines has left the peak it started at (a weak pole in a broad stretch, drawn to
#: the next peak): it is kept where it started
WANDER = 2.0
WANDER_LINES = 3.0


def _blocks(f, lam, spec) -> tuple:
    """Groups of pole indices whose refinement line ranges overlap (sorted by frequency), a
    group of more than :data:`MAX_BLOCK` cut into consecutive pieces; and whether any was cut
    (then neighbouring pieces interact)."""
    fr, half = _half_widths(f, lam, spec)
    groups: list = []
    cur: list = []
    top = -np.inf
    for i in np.argsort(fr):
        if cur and fr[i] - half[i] > top:
            groups.append(cur)
            cur, top = [], -np.inf
        cur.append(int(i))
        top = max(top, fr[i] + half[i])
    if cur:
        groups.append(cur)
    out, cut = [], False
    for g in groups:
        n = -(-len(g) // MAX_BLOCK)
        cut = cut or n > 1
        out += [list(piece) for piece in np.array_split(g, n)]
    return out, cut


def refine(f, Y, quantity, lam):
    """Refined poles, each kept where the refinement makes it unstable or over-damped, or
    carries it away from its peak (:func:`wandered`)."""
    new, wk, _ = refine_arrivals(f, Y, quantity, lam)
    return new, wk


#: a wandered pole's refined place this far (fraction of its frequency, at least WANDER_LINES
#: lines) from every pole is a peak no pole models: an arrival
ARRIVAL_APART = 0.01


def refine_arrivals(f, Y, quantity, lam):
    """:func:`refine`, and the arrivals: where the poles that wandered were carried, when
    no pole lies within :data:`ARRIVAL_APART` (and :data:`WANDER_LINES` lines) of it and it is
    stable and not over-damped there. The pole that left its peak stays at its start (its peak
    is not lost); the place it reached is a peak the start poles did not model (a harmonic's
    line in an output-only record, reached by a pole that had started on a heavily damped
    mode), which the selection judges in its own band (:mod:`.selection`).

    Over many lines (a fine resolution) or many poles the refinement runs block by block:
    each group of poles whose line ranges overlap (at most :data:`MAX_BLOCK`) is refined on its
    own lines with the other poles that reach them in the model, fixed (the far ones are smooth
    there, and the residual terms take them) — the joint optimum where the blocks do not
    interact (:data:`SWEEPS` times over, Gauss-Seidel, where a chain of overlapping modes was
    cut),
    at a cost linear in the number of poles instead of growing with their cube."""
    wk = noise_weights(f, Y, lam, quantity)
    sel = near_lines(f, lam, quantity)
    blocks, cut = _blocks(f, lam, quantity)
    if (sel.sum() <= BLOCK_LINES and lam.size <= MAX_BLOCK) or len(blocks) == 1:
        new = refine_poles(f[sel], Y[:, sel], lam, quantity, frf_weights=wk)
    else:
        new = lam.copy()
        for _ in range(SWEEPS if cut else 1):
            fr, half = _half_widths(f, new, quantity)
            for g in blocks:
                s = near_lines(f, new[g], quantity)
                lo, hi = f[s][0], f[s][-1]
                # the block's poles, and the fixed ones whose peaks reach its lines (the far
                # ones are smooth there: the residual terms take them)
                near = [j for j in range(new.size) if j not in g
                        and fr[j] + REACH * half[j] >= lo and fr[j] - REACH * half[j] <= hi]
                sub = list(g) + near
                new[g] = refine_poles(f[s], Y[:, s], new[sub], quantity, frf_weights=wk,
                                      free=range(len(g)))[:len(g)]
    zt = true_damping(new, quantity)
    valid = (new.real < 0) & (zt > 0) & (zt <= MAX_DAMPING)
    away = wandered(f, lam, new, quantity)
    kept = np.where(valid & ~away, new, lam)
    taken = list(np.abs(kept) / (2 * math.pi))  # the poles, then the arrivals
    lines = WANDER_LINES * line_spacing(f)
    arrivals: list[complex] = []
    for p in new[valid & away]:
        fp = abs(p) / (2 * math.pi)
        if min(abs(x - fp) for x in taken) > max(ARRIVAL_APART * fp, lines):
            arrivals.append(p)
            taken.append(fp)
    return kept, wk, np.array(arrivals, complex)


def wandered(f, start, new, quantity) -> np.ndarray:
    """Which refined poles have left the peak they started at: moved by more than
    :data:`WANDER` half-power half-widths ``ζ·f`` (the larger damping of the two) and more than
    :data:`WANDER_LINES` lines. A weak pole on a broad stretch of the data can slide hundreds of
    lines to the next peak, where it models what another pole already does; the peak it came
    from is then lost.

    Examples
    --------
    >>> import numpy as np
    >>> f = np.arange(0.0, 200.0, 0.5)
    >>> lam0 = np.array([-0.01 * 2 * np.pi * 100 + 2j * np.pi * 100])
    >>> bool(wandered(f, lam0, lam0 * (101.0 / 100), "accelerance")[0])  # 1 Hz: one ζf
    False
    >>> bool(wandered(f, lam0, lam0 * (110.0 / 100), "accelerance")[0])  # 10 Hz: ten ζf
    True
    """
    start, new = np.asarray(start, complex), np.asarray(new, complex)
    f0, f1 = np.abs(start) / (2 * math.pi), np.abs(new) / (2 * math.pi)
    z = np.maximum(np.clip(true_damping(start, quantity), 0.0, None),
                   np.clip(true_damping(new, quantity), 0.0, None))
    move = np.abs(f1 - f0)
    return (move > WANDER * z * np.maximum(f0, f1)) & (move > WANDER_LINES * line_spacing(f))


def refine_eliminate(f, Y, quantity, lam, *, n_modes, shape_idx, rounds=4):
    """Refine the poles, drop what the validation rejects, and again until nothing changes."""
    for _ in range(rounds):
        if lam.size == 0:
            break
        new, wk = refine(f, Y, quantity, lam)
        keep, _ = eliminate(f, Y, new, quantity, wk, n_modes=n_modes, shape_idx=shape_idx)
        lam = new[keep]
        if len(keep) == new.size:
            break
    return lam
