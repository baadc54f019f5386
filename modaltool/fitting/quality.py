"""The quality model of a fitted mode: the evidence each mode carries, and the rule that decides
whether it is reported as a mode or listed as a doubtful candidate.

Every pole that survives the automatic selection gets these figures (``Mode.extra["quality"]``
in the report, and the same for a candidate):

- ``mpc`` — modal phase collinearity of its shape (Pappa et al. 1993), 1 for a real mode;
- ``mpd_deg`` — mean phase deviation (Reynders et al. 2012): the amplitude-weighted mean angle
  between the shape's components and the best straight line through them in the complex plane,
  0° for a real mode, up to 45° for a circular one;
- ``mcf`` — modal complexity factor: the fraction of the shape's energy out of phase with its
  best real rotation, ``λ₂/(λ₁ + λ₂)`` of the 2 × 2 covariance of its real and imaginary parts
  (0 real, 0.5 circular; ``MPC = (1 − 2 MCF)²``);
- ``coherence`` and ``coherence_noise`` — the coherence at the pole (the highest over the FRFs
  of each FRF's median over the three lines nearest it) and the level that noise alone exceeds
  with probability 1 % for the number of averages: an estimated coherence with ``n`` averages of
  two unrelated signals follows Beta(1, n − 1), so ``P(γ̂² > x) = (1 − x)^(n−1)`` and the 1 %
  level is ``1 − 0.01^(1/(n−1))`` (0.48 for 8 averages, 0.06 for 74); unknown (null) when the
  average count is not known;
- ``local_f`` and ``local_snr`` — its own share of the synthesis, judged in its own band (the
  lines within ten half-power bandwidths, at least 1 % of its frequency and 8 lines, of the
  pole): the F ratio of the residual sum of squares that the pole explains there per parameter
  over the noise variance *of that band* (of the residual off its poles' peaks: a
  resolution-limited peak's leakage is not noise), and its largest contribution to any FRF there in noise
  levels — a pole the rest of the band does not need is judged where it sits, not against the
  noise of the whole band;
- ``damping_ratio_vs_others`` and ``modal_mass_vs_others`` — its damping ratio and modal mass
  over the median of the other modes' (a factor; null without others).

The rule (:func:`verdict`): a pole is doubtful when its coherence is no better than noise gives,
or when its own band does not need it (``local_f`` < 25 or ``local_snr`` < 3 — the thresholds
of the global validation, :mod:`.select`), or when it shows two of the soft signs — a complex
shape (MPC < 0.7), a damping ratio 5 times the others' or under a twentieth of it, a weak pole
(under 5 noise levels in its own band), a modal mass 1000 times the others' or a thousandth of
it. Each reason is one phrase; doubtful
poles are reported under ``candidates:``, never as modes (docs/fitting.md).
"""
from __future__ import annotations

import math

import numpy as np

from modaltool.fitting.lsfd import lsfd, lsfd_basis

__all__ = ["mpd", "mcf", "coherence_noise_level", "local_share", "mode_quality", "verdict",
           "COHERENCE_ALPHA", "SOFT_MPC", "DAMPING_ABOVE", "DAMPING_BELOW", "SOFT_SNR",
           "MASS_FACTOR"]

#: the false-alarm probability of the coherence test (per pole)
COHERENCE_ALPHA = 0.01
#: a shape with MPC below this is complex (one soft sign)
SOFT_MPC = 0.7
#: a damping ratio this many times the other modes' median, or under 1/DAMPING_BELOW of it: a
#: soft sign (a heavily damped pole among light modes most often models a trend of the data)
DAMPING_ABOVE = 5.0
DAMPING_BELOW = 20.0
#: a pole whose largest contribution in its own band is under this many noise levels is weak
#: (a soft sign; under LOCAL_SNR_MIN it is not needed at all)
SOFT_SNR = 5.0
#: a modal mass this many times the other modes' median (or that fraction of it): a soft sign
MASS_FACTOR = 1000.0
#: the local validation's thresholds (the global ones of :func:`.select.eliminate`)
LOCAL_F_MIN = 25.0
LOCAL_SNR_MIN = 3.0


def mpd(shape) -> float:
    """Mean phase deviation of a complex shape, degrees.

    The components ``φ_i`` are points in the complex plane; the best straight line through the
    origin is the leading right singular vector ``(v₁, v₂)`` of the ``n × 2`` matrix
    ``[Re φ, Im φ]``. MPD is the mean over the components, weighted by ``|φ_i|``, of the angle
    between each component and that line:
    ``arccos(|Re φ_i · v₁ + Im φ_i · v₂| / |φ_i|)`` (computed as the arctangent of the
    components across and along the line, which keeps its accuracy near 0).

    Parameters
    ----------
    shape : array_like, complex

    Returns
    -------
    float
        0 for a real (or uniformly rotated) shape, up to 45° for a circular one.

    Examples
    --------
    >>> round(mpd([1.0, 1j]), 6)
    45.0
    >>> mpd([1 + 1j, -2 - 2j])
    0.0
    """
    v = np.asarray(shape, complex).ravel()
    a = np.abs(v)
    if v.size < 2 or not np.any(a > 0):
        return 0.0
    X = np.column_stack([v.real, v.imag])
    _, _, vt = np.linalg.svd(X, full_matrices=False)
    d = vt[0]
    along = np.abs(X @ d)
    across = np.abs(X @ np.array([-d[1], d[0]]))
    ang = np.arctan2(across, along)  # the arccos of the definition, stable near 0
    return float(np.degrees(np.sum(a * ang) / np.sum(a)))


def mcf(shape) -> float:
    """Modal complexity factor: ``λ₂/(λ₁ + λ₂)`` of ``[[Sxx, Sxy], [Sxy, Syy]]``, the
    covariance of the shape's real and imaginary parts — the fraction of its energy out of
    phase with its best real rotation.

    Parameters
    ----------
    shape : array_like, complex

    Returns
    -------
    float
        0 for a real mode, 0.5 for a circular one; ``MPC = (1 − 2 MCF)²``.

    Examples
    --------
    >>> mcf([1.0, -2.0, 0.5])
    0.0
    >>> mcf([1.0, 1j])
    0.5
    """
    v = np.asarray(shape, complex).ravel()
    if v.size < 2 or not np.any(v):
        return 0.0
    sxx, syy, sxy = float(v.real @ v.real), float(v.imag @ v.imag), float(v.real @ v.imag)
    tr = sxx + syy
    disc = math.sqrt(max((sxx - syy) ** 2 / 4 + sxy * sxy, 0.0))
    return float(max(tr / 2 - disc, 0.0) / tr) if tr > 0 else 0.0


def coherence_noise_level(n_averages, alpha: float = COHERENCE_ALPHA):
    """The coherence that noise alone exceeds with probability ``alpha``, for ``n_averages``
    averages: ``1 − alpha^(1/(n−1))`` (the estimate of two unrelated signals' coherence follows
    Beta(1, n − 1); Bendat & Piersol, *Random Data*, §9.2.3). None for fewer than 2 averages
    (no coherence is measured).

    Examples
    --------
    >>> round(coherence_noise_level(8), 4)
    0.4821
    >>> coherence_noise_level(1) is None
    True
    """
    try:
        n = int(n_averages)
    except (TypeError, ValueError):
        return None
    if n < 2:
        return None
    return float(1.0 - alpha ** (1.0 / (n - 1)))


def _local_lines(f, lam, k, spec_shift, width=10.0):
    """Lines within ``width`` half-power bandwidths (at least 1 % and 8 lines) of pole ``k``."""
    p = lam[k]
    fn = abs(p) / (2 * math.pi)
    z = max(-p.real / abs(p), 0.0) + spec_shift / abs(p)
    df = float(np.median(np.diff(f))) if f.size > 1 else 1.0
    half = max(width * z * fn, 0.01 * fn, 8 * df)
    return np.abs(f - fn) <= half


def local_share(f, Y, lam, quantity, weights, k, residues, *, shift: float = 0.0) -> tuple:
    """``(F, snr)`` of pole ``k`` in its own band: the F ratio of the weighted residual sum of
    squares it explains there (per parameter: 2 per FRF and 2 for the pole) over the noise
    variance of that band, and its largest contribution to any FRF there in noise levels.

    The far poles' terms (from the global fit's ``residues``) are taken off the data of the
    band; the band's model is then the poles near it (within its width of it) and the lower
    and upper residual terms. (A band's residual terms alone would not take the far modes'
    damping tails, and a pole judged there would be credited with them.)

    Parameters
    ----------
    f : ndarray, shape (n_f,)
        Lines, Hz.
    Y : ndarray, complex, shape (n_frf, n_f)
    lam : ndarray, complex
        All poles of the model (rad/s).
    quantity : str or tuple
        The FRF model (:func:`~modaltool.fitting.lsfd.frf_model`).
    weights : ndarray, shape (n_frf,)
        1/noise per FRF (:func:`~modaltool.fitting.select.noise_weights`).
    k : int
        Index of the pole judged.
    residues : ndarray, complex, shape (n_poles, n_frf)
        The global LSFD residues of ``lam``.
    shift : float
        1/τ of an exponential window (1/s), 0 without one.
    """
    sel = _local_lines(f, lam, k, shift)
    fl = f[sel]
    lo, hi = fl[0], fl[-1]
    width = hi - lo
    fr = np.abs(lam) / (2 * math.pi)
    near = [j for j in range(lam.size) if lo - width <= fr[j] <= hi + width]  # k among them
    far = [j for j in range(lam.size) if j not in near]
    Yl = Y[:, sel]
    if far:
        A = lsfd_basis(fl, lam[far], quantity, lower=False, upper=False)
        R = np.asarray(residues)[far]  # (n_far, n_frf)
        X = np.empty((2 * len(far), R.shape[1]))
        X[0::2], X[1::2] = R.real, R.imag
        Yl = Yl - (A @ X).T
    Yw = Yl * weights[:, None]
    n_frf, n_f = Yw.shape
    others = [j for j in near if j != k]
    full = lsfd(fl, Yw, lam[near], quantity)
    ss = float(full.rss.sum())
    p_mode = 2 * n_frf + 2
    dof = 2 * n_f * n_frf - len(near) * p_mode - 4 * n_frf
    if dof < max(4, p_mode):
        return (float("inf"), float("inf"))
    level = float(np.mean(np.abs(Yw) ** 2)) / 2
    s2 = max(_noise_variance(fl, Yw, full.fitted.reshape(Yw.shape), lam[near], ss, dof),
             1e-10 * level, 1e-300)
    ss_i = float(lsfd(fl, Yw, lam[others], quantity).rss.sum())
    F = (ss_i - ss) / p_mode / s2
    j = near.index(k)
    A = lsfd_basis(fl, lam[near], quantity)
    a = full.residues[j]
    contrib = np.abs(A[:, 2 * j:2 * j + 2] @ np.vstack([a.real, a.imag]))
    snr = float(contrib.max() / math.sqrt(2 * s2))
    return (float(F), snr)


#: the lines within a pole's half-power half-width and this many lines more are its peak (the
#: noise of its band is judged off them)
PEAK_LINES = 1.5


def _noise_variance(fl, Yw, fitted, lam, ss, dof) -> float:
    """The noise variance per real degree of freedom of a band's weighted FRFs ``Yw``: of the
    model's residual off the peaks of its poles ``lam`` (the lines farther than ``ζf`` plus
    :data:`PEAK_LINES` lines from each), where at least 8 such lines remain; else ``ss/dof``.

    At a peak narrower than a line (a resolution-limited mode, its response cut by the record)
    the model's misfit at the two or three lines of the peak is leakage, not noise; counted as
    noise it made a peak 70 dB above its surroundings look unneeded by its band (F 19) on a real
    FRF. Off the peaks the residual is noise for a good model and a bad one alike. The
    degrees of freedom are shared out in proportion to the lines."""
    df = float(np.median(np.diff(fl))) if fl.size > 1 else 1.0
    fr = np.abs(lam) / (2 * math.pi)
    z = np.clip(-lam.real / np.abs(lam), 0.0, None)
    off = np.ones(fl.size, bool)
    for c, zc in zip(fr, z, strict=True):
        off &= np.abs(fl - c) > zc * c + PEAK_LINES * df
    n_off = int(np.count_nonzero(off))
    if n_off < 8 or n_off == fl.size:
        return ss / dof
    return float(np.sum(np.abs((Yw - fitted)[:, off]) ** 2)) / (dof * n_off / fl.size)


def _ratio_to_others(values, i):
    """``values[i]`` over the median of the others (positive finite ones), or None."""
    o = [v for j, v in enumerate(values) if j != i and v is not None and math.isfinite(v) and v > 0]
    v = values[i]
    if not o or v is None or not math.isfinite(v) or v <= 0:
        return None
    return float(v / float(np.median(o)))


def mode_quality(f, Y, coherence, n_averages, lam, residues, quantity, weights, *,
                 shape_idx=None, shift: float = 0.0, damping=None, masses=None) -> list:
    """The quality figures of every pole (see the module docstring).

    Parameters
    ----------
    f : ndarray, shape (n_f,)
    Y : ndarray, complex, shape (n_frf, n_f)
    coherence : ndarray, shape (n_frf, n_f), or None
    n_averages : int or None
        Averages behind the coherence (None or 1: not known).
    lam : ndarray, complex, shape (n,)
    residues : ndarray, complex, shape (n, n_frf)
    quantity : str or tuple
    weights : ndarray, shape (n_frf,)
    shape_idx : array of int, optional
        FRFs forming the shape (one reference); all by default.
    shift : float
        1/τ of an exponential window, 1/s.
    damping, masses : sequence of float or None, optional
        Each pole's (window-corrected) damping ratio and modal mass (kg), for the comparison
        with the others.

    Returns
    -------
    list of dict
        One per pole, JSON-able.
    """
    from modaltool.fitting.checks import noise_coherence
    from modaltool.model.modal import mpc

    lam = np.asarray(lam, complex)
    idx = np.arange(Y.shape[0]) if shape_idx is None else np.asarray(shape_idx)
    gamma_n = coherence_noise_level(n_averages)
    coh = (noise_coherence(f, coherence, lam) if coherence is not None
           else np.full(lam.size, np.nan))
    out = []
    for k in range(lam.size):
        v = np.asarray(residues[k])[idx]
        F, snr = local_share(f, Y, lam, quantity, weights, k, residues, shift=shift)
        q = {"mpc": _r(mpc(v)), "mpd_deg": _r(mpd(v)), "mcf": _r(mcf(v)),
             "coherence": None if not math.isfinite(coh[k]) else _r(float(coh[k])),
             "coherence_noise": None if gamma_n is None else _r(gamma_n),
             "n_averages": None if gamma_n is None else int(n_averages),
             "local_f": _r(F), "local_snr": _r(snr)}
        q["damping_ratio_vs_others"] = (None if damping is None
                                        else _r(_ratio_to_others(list(damping), k)))
        q["modal_mass_vs_others"] = (None if masses is None
                                     else _r(_ratio_to_others(list(masses), k)))
        out.append(q)
    return out


def _r(x):
    """4 significant digits (a report is read by people); None and inf kept as None."""
    if x is None or not math.isfinite(float(x)):
        return None
    return float(f"{float(x):.4g}")


def _off(ratio, factor) -> bool:
    return ratio is not None and (ratio > factor or ratio < 1.0 / factor)


def verdict(q: dict, *, n_shape: int = 1) -> list:
    """The reasons a pole with quality figures ``q`` is doubtful (empty: it is a mode).

    Parameters
    ----------
    q : dict
        Figures of :func:`mode_quality`.
    n_shape : int
        Components of its shape (MPC and MPD say nothing about a shape of one).

    Returns
    -------
    list of str
        One phrase per reason.
    """
    hard, soft = [], []
    c, gn = q.get("coherence"), q.get("coherence_noise")
    if c is not None and gn is not None and c < gn:
        n = q.get("n_averages")
        hard.append(f"coherence {c:.2f}, below what noise alone reaches (1 % level {gn:.2f}"
                    + (f" for {n} averages)" if n else ")"))
    F, snr = q.get("local_f"), q.get("local_snr")
    if F is not None and F < LOCAL_F_MIN:
        hard.append(f"its own band's fit does not need it (F {F:.3g} < {LOCAL_F_MIN:g})")
    elif snr is not None and snr < LOCAL_SNR_MIN:
        hard.append(f"only {snr:.2g} noise levels in its own band (< {LOCAL_SNR_MIN:g})")
    if n_shape >= 2 and q["mpc"] < SOFT_MPC:
        soft.append(f"complex shape (MPC {q['mpc']:.2f}, MPD {q['mpd_deg']:.0f}°)")
    dz = q.get("damping_ratio_vs_others")
    if dz is not None and (dz > DAMPING_ABOVE or dz < 1.0 / DAMPING_BELOW):
        soft.append(f"damping {dz:.2g}× the others'")
    if snr is not None and LOCAL_SNR_MIN <= snr < SOFT_SNR:
        soft.append(f"weak ({snr:.2g} noise levels in its own band)")
    dm = q.get("modal_mass_vs_others")
    if _off(dm, MASS_FACTOR):
        soft.append(f"modal mass {dm:.2g}× the others'")
    return hard + (soft if len(soft) >= 2 else [])
