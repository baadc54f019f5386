"""The automatic choice of the poles a fit is made of (step 4 of
:func:`~modaltool.fitting.core.fit_modes`): the clusters' centres validated (:mod:`.select`) and
refined (:mod:`.refine`), modes missed looked for in the residual (deflation), split poles of
one peak merged, clusters the global validation left out judged in their own band, ``near``
frequencies honoured, and the poles that model noise dropped; or the picks given.
"""
from __future__ import annotations

import math

import numpy as np

from modaltool.errors import FitError, opt
from modaltool.fitting.checks import (
    NOISE_COHERENCE,
    line_spacing,
    merge_unresolved,
    noise_coherence,
    second_cmif_peak,
)
from modaltool.fitting.lsfd import lsfd, refine_poles
from modaltool.fitting.mimo import participation
from modaltool.fitting.orders import compress, default_max_order, multiband_clusters
from modaltool.fitting.partners import close_partners, split_pair
from modaltool.fitting.picks import AUTOMATIC, automatic_picks, resolve_picks
from modaltool.fitting.processing import MAX_DAMPING, true_damping, window_shift
from modaltool.fitting.references import matrix_orders
from modaltool.fitting.refine import near_lines, refine, refine_arrivals, refine_eliminate
from modaltool.fitting.select import eliminate, noise_weights
from modaltool.model.modal import mpc

NEAR_TOL = 0.05
NEAR_LINES = 3


def _merge_split(f, Y, quantity, lam, *, n_modes, shape_idx, dims=None, rounds=3, refs=None):
    """Poles a fraction of a line apart that model one narrow peak (leakage, or a roving
    test's scatter), or two poles within one peak with one shape → one pole (unless ``dims``,
    ``(n_out, n_in)``, give a second CMIF curve that peaks there); again after the refinement,
    which can draw poles together."""
    merged_all = []
    second = None
    if dims is not None and min(dims) >= 2:
        H3 = Y.reshape(dims[0], dims[1], -1)

        def second(lo, hi):
            return second_cmif_peak(f, H3, lo, hi)
    for _ in range(rounds):
        if lam.size < 2:
            break
        res = lsfd(f, Y, lam, quantity)
        part = None
        if refs is not None and refs.n_ref > 1 and dims is not None:
            part = np.array([participation(r, dims, refs) for r in res.residues])
        new, merged = merge_unresolved(f, lam, res.residues,
                                       [mpc(r[shape_idx]) for r in res.residues],
                                       second_peak=second, participation=part)
        if not merged:
            break
        merged_all += merged
        lam = refine_eliminate(f, Y, quantity, new, n_modes=n_modes, shape_idx=shape_idx)
    return lam, merged_all


def _select(f, Y, quantity, clusters, *, n_modes, near, shape_idx, band, dims=None, refs=None,
            diagrams=()):
    """Cluster centres → validated, refined poles.

    Returns
    -------
    lam : ndarray, complex
        Every pole of the model (sorted by frequency).
    report : ndarray of bool
        Which of them are reported (all, unless ``near`` picks some).
    notes : dict
        ``merged_hz`` (peaks whose split poles were merged), ``near_missing`` (``near``
        frequencies with no stable pole within the tolerance).
    """
    # the clusters stable in frequency only are judged in their own band (_recover_local)
    cand = np.array([c.pole for c in clusters if not c.frequency_only], complex)
    lam = cand[:0]
    nm = None if near else n_modes
    if cand.size:
        wk = noise_weights(f, Y, cand, quantity)
        # significance only before the refinement: the residues at unrefined cluster centres
        # (close pairs above all) are distorted, so their phase says little yet
        keep, _ = eliminate(f, Y, cand, quantity, wk, n_modes=nm, shape_idx=shape_idx,
                            min_mpc=-np.inf)
        lam = refine_eliminate(f, Y, quantity, cand[keep], n_modes=nm, shape_idx=shape_idx)
    lam = _deflate(f, Y, quantity, lam, n_modes=nm, shape_idx=shape_idx, band=band,
                   dims=dims, refs=refs)
    lam, merged = _merge_split(f, Y, quantity, lam, n_modes=nm, shape_idx=shape_idx, dims=dims,
                               refs=refs)
    fr = np.abs(lam) / (2 * math.pi)
    z = true_damping(lam, quantity)
    ok = (fr >= band[0]) & (fr <= band[1]) & (z > 0) & (z <= MAX_DAMPING)
    lam = lam[ok]
    lam = lam[np.argsort(np.abs(lam))]
    notes = {"merged_hz": merged, "near_missing": [], "recovered_hz": []}
    if not near:
        if n_modes is None:
            lam, notes["recovered_hz"] = _recover_local(f, Y, quantity, lam, clusters,
                                                        shape_idx=shape_idx, band=band)
            lam, partners = close_partners(f, Y, quantity, lam, diagrams, shape_idx=shape_idx,
                                           band=band)
            notes["recovered_hz"] = sorted(notes["recovered_hz"] + partners)
        return lam, np.ones(lam.size, bool), notes
    # --near: the validated mode at each frequency, else a stable cluster there that passes the
    # validation once refined with the others; never the nearest pole far away
    df = line_spacing(f)
    chosen: list = []  # (near frequency, pole index)
    added: list = []
    for fn in near:
        tol = max(NEAR_TOL * fn, NEAR_LINES * df)
        fr = np.abs(lam) / (2 * math.pi)
        d = np.abs(fr - fn)
        taken = [i for _, i in chosen]
        nearest = int(np.argmin(d)) if lam.size else -1
        if nearest in taken and d[nearest] <= tol:
            # two frequencies asked for where one pole stands (a close pair the clustering
            # merged): the pole split into two, if the data hold the pair apart
            split = split_pair(f, Y, quantity, lam, nearest, fn, band=band)
            if split is not None:
                lam = split
                chosen.append((fn, lam.size - 1))
                continue
        free = [i for i in np.argsort(d) if i not in taken and d[i] <= tol]
        if free:
            chosen.append((fn, int(free[0])))
            continue
        pool = [c.pole for c in clusters
                if abs(c.frequency_hz - fn) <= tol
                and all(abs(c.pole - p) > 1e-9 * abs(p) for p in lam)]
        if not pool:
            notes["near_missing"].append(fn)
            continue
        p = min(pool, key=lambda q: abs(abs(q) / (2 * math.pi) - fn))
        lam = np.append(lam, p)
        chosen.append((fn, lam.size - 1))
        added.append(lam.size - 1)
    if added:
        # the added cluster poles must pass the validation (MPC, driving point) once refined
        lam, _ = refine(f, Y, quantity, lam)
        wk = noise_weights(f, Y, lam, quantity)
        keep, _ = eliminate(f, Y, lam, quantity, wk, shape_idx=shape_idx, f_min=0.0,
                            snr_min=0.0, protect=[i for i in range(lam.size) if i not in added])
        notes["near_missing"] += [fn for fn, i in chosen if i not in keep]
        chosen = [(fn, keep.index(i)) for fn, i in chosen if i in keep]
        lam = lam[keep]
    notes["near_missing"].sort()
    chosen = [i for _, i in chosen]
    if not chosen:
        raise FitError("no stable pole within "
                       f"{NEAR_TOL:.0%} of " + ", ".join(f"{x:g}" for x in near) + " Hz",
                       hint=f"look at the stabilisation diagram ({opt('stabilisation')}) for the "
                       f"frequencies, or widen {opt('band')}")
    order = np.argsort(np.abs(lam))
    report = np.zeros(lam.size, bool)
    report[chosen] = True
    return lam[order], report[order], notes


#: a stable cluster this close (fraction of its frequency, at least RECOVER_LINES lines) to a
#: kept pole is that pole's mode, not another
RECOVER_TOL = 0.01
RECOVER_LINES = 3
#: a cluster stable in frequency only is taken back only when its half-power bandwidth 2ζf
#: spans this many lines: a broad shoulder whose damping the estimator trades with its
#: neighbour's, not a narrow blip (a narrow mode's damping settles, unless the record limits it)
FREQUENCY_ONLY_LINES = 2.0
#: ... and when what the other poles leave of the data peaks at it, this many times the power
#: at the ends of its band (6 dB)
FREQUENCY_ONLY_RISE = 4.0


def _peak_rise(f, Y, others, quantity, fp) -> float:
    """What the ``others`` poles (with residual terms) leave of ``Y`` on the lines ``f``: its
    summed power at ``fp`` (the largest of the three nearest lines) over the larger of its
    medians over the first and the last tenth of the lines (at least 2). A mode's own peak
    stands over 20 dB above its band's ends (ten half-power bandwidths away); a pole that
    bends a smooth stretch of the data leaves a residual with no peak of its own."""
    R = Y - lsfd(f, Y, others, quantity).fitted.reshape(Y.shape) if others.size else Y
    P = np.sum(np.abs(R) ** 2, axis=0)
    i = int(np.argmin(np.abs(f - fp)))
    top = float(P[max(i - 1, 0):i + 2].max())
    k = max(2, f.size // 10)
    ends = max(float(np.median(P[:k])), float(np.median(P[-k:])))
    return top / ends if ends > 0 else math.inf


def _recover_local(f, Y, quantity, lam, clusters, *, shape_idx, band) -> tuple:
    """Stable clusters the global validation left out, judged in their own band.

    The global validation weighs every pole against the noise of the whole band: where one
    stretch of the band holds most of the energy (the wing's FRFs to their Nyquist line: 99.7 %
    over 800-1280 Hz), the weaker modes elsewhere fail it although their own stretch of the
    data needs them. Each cluster centre that is not a kept pole's mode is refined alone (the
    kept poles fixed) and taken back when, in its own band (:func:`.quality.local_share`), it
    is significant (F ≥ 25) and not weak (≥ 5 noise levels), its shape is not complex (MPC ≥
    0.7) and it is not heavily damped beside the kept modes (ζ ≤ 5× their median). A cluster
    stable in frequency only (:func:`.stabilisation.frequency_clusters`: a shoulder whose
    damping wanders from order to order) is judged so too, once its refined half-power
    bandwidth spans :data:`FREQUENCY_ONLY_LINES` lines. Where the refinement that follows
    carries a pole taken back away (:func:`.refine.refine_arrivals`: it stays where it
    started), the place it reached is judged the same way and added if its band needs it. What
    it takes back still goes through the quality model. With no pole kept at all (one FRF
    whose top holds far more energy than its modes: the global noise level then buries every
    mode), each cluster is judged alone in its own band, and the damping cap is the fit's until
    a first pole is taken. Returns the poles (sorted) and the frequencies taken back (Hz)."""
    from modaltool.fitting.quality import DAMPING_ABOVE, LOCAL_F_MIN, SOFT_MPC, SOFT_SNR, local_share

    if not clusters:
        return lam, []
    df = line_spacing(f)
    shift = window_shift(quantity)
    idx = shape_idx if shape_idx is not None else np.arange(Y.shape[0])
    taken = []
    fit0 = lsfd(f, Y, lam, quantity)
    wk = noise_weights(f, Y, lam, quantity, fit=fit0)
    res0 = fit0.residues

    def damping_cap():  # 5x the kept modes' median (none kept yet: the fit's own cap)
        if lam.size == 0:
            return MAX_DAMPING
        return min(MAX_DAMPING, DAMPING_ABOVE * float(np.median(true_damping(lam, quantity))))

    def apart(x):  # no kept pole is x's mode (within RECOVER_TOL, at least RECOVER_LINES lines)
        fr = np.abs(lam) / (2 * math.pi)
        return fr.size == 0 or np.min(np.abs(fr - x)) > max(RECOVER_TOL * x, RECOVER_LINES * df)

    zmax = damping_cap()

    def needed(p, residues):  # pole p beside lam (global residues): its own band needs it
        cand = np.append(lam, p)
        res = np.vstack([residues, np.zeros((1, Y.shape[0]), complex)])
        F, snr = local_share(f, Y, cand, quantity, wk, cand.size - 1, res, shift=shift)
        return F >= LOCAL_F_MIN and snr >= SOFT_SNR

    for c in sorted(clusters, key=lambda c: (c.frequency_only, -c.n_orders)):
        fc = c.frequency_hz
        fr = np.abs(lam) / (2 * math.pi)
        if not (band[0] <= fc <= band[1] and apart(fc)):
            continue
        s = near_lines(f, np.array([c.pole]), quantity)
        lo, hi = f[s][0], f[s][-1]
        fixed = [j for j in range(lam.size) if lo - (hi - lo) <= fr[j] <= hi + (hi - lo)]
        p = refine_poles(f[s], Y[:, s], np.concatenate([[c.pole], lam[fixed]]), quantity,
                         frf_weights=wk, free=[0])[0]
        zt = float(true_damping(np.array([p]), quantity)[0])
        fp = abs(p) / (2 * math.pi)
        if not (p.real < 0 and 0 < zt <= zmax and band[0] <= fp <= band[1] and apart(fp)):
            continue
        if c.frequency_only and (2 * zt * fp < FREQUENCY_ONLY_LINES * df
                                 or _peak_rise(f[s], Y[:, s], lam[fixed], quantity, fp)
                                 < FREQUENCY_ONLY_RISE):
            continue  # narrow (a blip, a line), or no peak of its own: not a shoulder
        if not needed(p, res0):
            continue
        r = lsfd(f[s], Y[:, s], np.concatenate([[p], lam[fixed]]), quantity).residues[0]
        if len(idx) >= 2 and mpc(r[idx]) < SOFT_MPC:
            continue
        lam = np.append(lam, p)
        res0 = np.vstack([res0, np.zeros((1, Y.shape[0]), complex)])
        taken.append(float(fp))
        zmax = damping_cap()
    if taken:
        lam, _, arrivals = refine_arrivals(f, Y, quantity, lam)
        # where a pole taken back was carried (it stays where it started): a peak of its own
        # when its band needs it, as a cluster taken back
        residues = lsfd(f, Y, lam, quantity).residues if arrivals.size else None
        added = [p for p in arrivals if needed(p, residues)]
        if added:
            lam, _ = refine(f, Y, quantity, np.concatenate([lam, added]))
            taken += [float(abs(p) / (2 * math.pi)) for p in added]
    return lam[np.argsort(np.abs(lam))], sorted(taken)


def _deflate(f, Y, quantity, lam, *, n_modes, shape_idx, band, rounds=3, dims=None,
             refs=None):
    """Look for modes the first selection missed in what the model leaves unexplained.

    The residual FRFs (data − LSFD model) go through pLSCF, the stabilisation diagram and the
    clustering again; new cluster centres join the poles, all are refined together and the
    validation decides. Weak modes hidden beside strong ones and the second mode of a close pair
    show up this way; noise gives no persistent cluster, or none that passes the validation.
    With several references (``refs``, ``dims`` = (n_out, n_in)) the residuals go through the
    poly-reference estimate.
    """
    poly = refs is not None and refs.n_ref > 1 and dims is not None
    if n_modes is not None and lam.size >= n_modes:
        return lam
    for _ in range(rounds):
        res = lsfd(f, Y, lam, quantity) if lam.size else None
        R = Y - res.fitted if res is not None else Y
        mo = min(40, default_max_order(f, R))
        ords, pcs = list(range(2, mo + 1, 2)), False
        if poly:
            R, pcs = compress(refs.rows(R, *dims))
            ords = matrix_orders(ords, refs.n_ref)
        _, cl, _ = multiband_clusters("lscf", f, R, ords, band, shift=window_shift(quantity),
                                       pcs=pcs)
        new = np.array([c.pole for c in cl], complex)
        if new.size == 0:
            break
        cand = np.concatenate([lam, new])
        # a cheap first screening with the poles fixed, then the joint refinement
        wk = noise_weights(f, Y, cand, quantity)
        # (significance only: unrefined poles of a close pair have distorted residues)
        keep, _ = eliminate(f, Y, cand, quantity, wk, n_modes=n_modes, shape_idx=shape_idx,
                            min_mpc=-np.inf, protect=range(lam.size))
        if not any(k >= lam.size for k in keep):
            break
        ref = refine_eliminate(f, Y, quantity, cand[keep], n_modes=n_modes,
                                shape_idx=shape_idx)
        old_kept = sum(any(abs(r - p) < 0.01 * abs(p) for r in ref) for p in lam)
        if ref.size <= old_kept:
            break
        lam = ref
        if n_modes is not None and lam.size >= n_modes:
            break
    return lam


def poles_to_fit(f, Y, spec, clusters, diagrams, b, inner, digest, acc, sel, picks, *,
                  n_modes, near, shape_idx, refs, fit_opts) -> tuple:
    """The poles the model is made of: the automatic selection (:func:`_select`) or the
    picks given (:func:`.picks.resolve_picks`), less the noise poles. Returns the poles, which
    are reported, the selection's notes, whether a person picked them, the choice as picks
    (for ``fit --picks-out``) and the noise poles' warning (or "")."""
    person = picks is not None and not picks.automatic
    if picks is not None:
        lam, report, notes = resolve_picks(picks, list(diagrams), b, frf_sha256=digest)
    else:
        lam, report, notes = _select(f, Y, spec, clusters, n_modes=n_modes, near=near,
                                     shape_idx=shape_idx, band=inner,
                                     dims=(acc.n_out, acc.n_in), refs=refs,
                                     diagrams=diagrams)
    lam, report, noise_hz, text = _drop_noise_poles(f, acc.fit_coherence, sel, lam, report,
                                                    near or person)
    notes["noise_poles_hz"] = list(notes.get("noise_poles_hz") or []) + noise_hz
    chosen = automatic_picks(lam, report, notes, list(diagrams), frf_sha256=digest,
                             fit=fit_opts, picked_by=_picked_by(picks, person, near, n_modes))
    return lam, report, notes, person, chosen, text


def _picked_by(picks, person: bool, near, n_modes) -> str:
    """Who chose a fit's poles, for its picks (``fit --picks-out``): the person of the picks
    given, the options that asked for modes, or the automatic selection."""
    if person:
        return picks.picked_by
    if near:
        return "fit --near " + ",".join(f"{x:g}" for x in near)
    if n_modes is not None:
        return f"fit --n-modes {n_modes}"
    return AUTOMATIC


def _drop_noise_poles(f, coherence, sel, lam, report, near):
    """Poles where every FRF's coherence is near zero (:func:`~.checks.noise_coherence`): the
    FRF there is noise (a zero of the force spectrum, most often). Dropped, and the warning to
    give; with ``near`` (the user asked for them) kept, with the warning."""
    if coherence is None or lam.size == 0:
        return lam, report, [], ""
    C = coherence[..., sel].reshape(-1, f.size)
    g = noise_coherence(f, C, lam)
    bad = (g < NOISE_COHERENCE) & report
    if not bad.any():
        return lam, report, [], ""
    hz = [float(abs(p) / (2 * math.pi)) for p in lam[bad]]
    lst = ", ".join(f"{x:.5g}" for x in hz)
    worst = float(g[bad].max())
    s = "s" if len(hz) > 1 else ""
    if near:
        return lam, report, hz, (
            f"the coherence at the mode{s} at {lst} Hz is at most {worst:.2g}: the FRF there is "
            "mostly noise (a zero of the force spectrum?); treat the estimate with doubt")
    return lam[~bad], report[~bad], hz, (
        f"dropped the pole{s} at {lst} Hz: every FRF's coherence there is at most {worst:.2g}, "
        f"so {'they model' if s else 'it models'} noise (a zero of the force spectrum, most "
        "often: a harder hammer tip moves it up; or fit a --band below it)")
