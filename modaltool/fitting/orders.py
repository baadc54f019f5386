"""Poles over a range of model orders and the stabilisation diagram they make (steps 2-3 of
:func:`~modaltool.fitting.core.fit_modes`).

The default highest order comes from the number of peaks; the rows the estimator fits are the
FRFs, or their principal components above :data:`MAX_DIRECT_FRFS` FRFs (:func:`compress`), or
rows against references for the poly-reference pLSCF (:func:`pole_rows`). The band and nested
lower sub-bands each get a diagram (a low mode converges at low order in its own sub-band), and
their clusters of stable poles are pooled (:func:`multiband_clusters`).
"""
from __future__ import annotations

import numpy as np

from modaltool.errors import InputError, opt
from modaltool.fitting.checks import peaks
from modaltool.fitting.lscf import lscf
from modaltool.fitting.plscf import plscf
from modaltool.fitting.processing import MAX_DAMPING, window_shift
from modaltool.fitting.references import choose_references, matrix_orders
from modaltool.fitting.stabilisation import (
    cluster_poles,
    frequency_clusters,
    stabilisation_diagram,
)
from modaltool.registry import FIT_METHODS


def default_max_order(f, Y) -> int:
    """Twice-plus-margin the number of peaks of the summed magnitude, within 40 … 160 (``Y``
    rows of FRFs, or rows × references)."""
    Y = Y.reshape(-1, Y.shape[-1])
    s = 10 * np.log10(np.sum(np.abs(Y) ** 2, axis=0) + 1e-300)
    n = max(3, int(0.002 * s.size) | 1)
    s = np.convolve(s, np.ones(n) / n, mode="same")
    n_peaks = peaks(s[n:-n] if s.size > 4 * n else s, 3.0).size
    return int(min(160, max(40, 2 * (2 * n_peaks + 12))))


def model_orders(max_order: int, method: str):
    if method == "lscf":
        return list(range(2, max_order + 1, 2))
    return list(range(2, max_order + 1, 2))


def _poles_per_order(method, f, Y, orders, pcs=False):
    """Poles per order; ``pcs``: the rows are principal components (:func:`compress`), whose
    RMS is their weight (pLSCF would otherwise scale each to unit RMS). ``Y`` of shape
    (rows, references, lines) goes to the poly-reference pLSCF (``orders`` matrix orders)."""
    if method == "lscf":
        if Y.ndim == 3:
            w = np.sqrt(np.mean(np.abs(Y) ** 2, axis=(1, 2))) if pcs else None
            return plscf(f, Y, orders, output_weights=w)
        w = np.sqrt(np.mean(np.abs(Y) ** 2, axis=1)) if pcs else None
        return lscf(f, Y, orders, frf_weights=w)
    if method != "rfp":  # a method registered in modaltool.registry.FIT_METHODS
        return FIT_METHODS.load(method)(f, Y, orders)
    from modaltool.fitting.rfp import rfp_orders

    return rfp_orders(f, Y, orders)


def _subbands(f, band):
    """The band and nested lower sub-bands [f0, f1/3^k] (at least 40 lines, f1/3^k > 4·f0).

    pLSCF resolves a pole by its angle ``ωΔt`` on the unit circle; with Δt = 1/(2 f1) a mode
    far below f1 sits near z = 1 and needs a high order to converge. Each sub-band has its own
    sampling, so low (and heavily damped) modes converge at low order there.
    """
    out = [(band[0], band[1], band[1])]
    hi = band[1]
    while True:
        hi /= 3.0
        if np.count_nonzero((f >= band[0]) & (f <= hi)) < 40 or hi < 4 * max(band[0], f[0]):
            break
        out.append((band[0], hi, 0.9 * hi))
    return out


#: references) have a MAC below this are different modes (a close or repeated pair)
SAME_MODE_MAC = 0.8
#: ... if they lie more than this fraction of their half-power half-width ζ|λ| apart; closer, the
#: pair is one pole of a repeated root
RESOLVABLE = 0.1


def multiband_clusters(method, f, Y, orders, inner, *, auto_order=True, shift=0.0, pcs=False):
    """Stabilisation diagram of the band and clusters pooled over its sub-bands.

    Returns the band's diagram (for the report), the pooled clusters (a cluster dropped when it
    lies within the neighbourhood of one that persists over more orders — and, from a
    poly-reference estimate (``Y`` 3-D: rows × references × lines), whose shape it shares)
    and the diagrams of the lower sub-bands (also for the report: the low modes stabilise
    there).
    """
    from modaltool.fitting.stabilisation import mac_rows

    poly = Y.ndim == 3 and method == "lscf"
    n_ref = Y.shape[1] if poly else 1
    mac = SAME_MODE_MAC if poly else None
    diagram, pooled, subs = None, [], []
    for lo, hi, keep_hi in _subbands(f, inner):
        sel = (f >= lo) & (f <= hi)
        fs, Ys = (f, Y) if diagram is None else (f[sel], Y[..., sel])
        if fs.size < 8:
            continue
        if diagram is None or not auto_order:
            ords = orders
        else:
            mo = min(orders[-1], default_max_order(fs, Ys))
            ords = [n for n in orders if n <= max(mo // n_ref, 8 if poly else 2)]
        per_order = _poles_per_order(method, fs, Ys, ords, pcs)
        d = stabilisation_diagram(per_order, (inner[0], min(inner[1], keep_hi)),
                                  max_damping=MAX_DAMPING, sigma_shift=shift,
                                  repeated_tol=RESOLVABLE if poly else None)
        if diagram is None:
            diagram = d
        else:
            subs.append(d)
        pooled.extend(cluster_poles(d, shape_mac=mac, repeated_tol=RESOLVABLE))
    pooled.sort(key=lambda c: (-c.n_orders, c.frequency_hz))
    def apart(c, k):
        d = abs(c.pole - k.pole)
        if d > max(max(0.003, 0.25 * c.damping_ratio) * abs(c.pole),
                   max(0.003, 0.25 * k.damping_ratio) * abs(k.pole)):
            return True
        # another shape, far enough for the LSFD to tell the two apart (closer: one pole,
        # whose residue matrix of rank two says it is a repeated root, _split_repeated)
        return (mac is not None and mac_rows(c.shape, k.shape) < mac
                and d > RESOLVABLE * max(c.damping_ratio, k.damping_ratio) * abs(c.pole))

    kept: list = []
    for c in pooled:
        close = [k for k in kept if not apart(c, k)]
        if not close:
            kept.append(c)
        elif mac is not None and mac_rows(c.shape, close[0].shape) < mac:
            close[0].multiplicity = 2  # another shape at the same place: a repeated root
    kept.sort(key=lambda c: c.frequency_hz)
    return diagram, kept, subs


MAX_DIRECT_FRFS = 12
#: at most this many principal components
MAX_PCS = 24


def compress(Y: np.ndarray, *, rel: float = 1e-3) -> tuple:
    """Principal components of FRFs scaled to unit RMS each, for the pole estimate.

    pLSCF with a common denominator and free numerators has the same cost for any unitary
    mixing of its rows, so the rows ``s_k v_kᴴ`` of the SVD of the scaled set give the poles of
    the whole set; the components under ``rel`` of the largest singular value (noise) are
    dropped, at most :data:`MAX_PCS` kept. The cost of the pole estimate is then independent of
    the number of FRFs, and a mode's MAC across orders is judged on a short vector.

    Parameters
    ----------
    Y : ndarray, complex, shape (n_frf, n_f) or (n_rows, n_ref, n_f)
        FRFs; or the rows of a poly-reference estimate against their references (each
        reference scaled to unit RMS first, the rows mixed, the references kept apart).

    Returns
    -------
    (ndarray, bool)
        The rows to fit, and whether they are principal components.
    """
    if Y.shape[0] <= MAX_DIRECT_FRFS:
        return Y, False
    tail = Y.shape[1:]
    if Y.ndim == 3:  # rows × references: each reference to unit RMS, then the rows
        c = np.sqrt(np.mean(np.abs(Y) ** 2, axis=(0, 2)))
        Y = Y / np.where(c > 0, c, 1.0)[None, :, None]
    Y = Y.reshape(Y.shape[0], -1)
    rms = np.sqrt(np.mean(np.abs(Y) ** 2, axis=1))
    Yn = Y[rms > 0] / rms[rms > 0, None]
    _, sv, vh = np.linalg.svd(Yn, full_matrices=False)
    k = int(min(MAX_PCS, max(MAX_DIRECT_FRFS, int(np.count_nonzero(sv >= rel * sv[0])))))
    k = min(k, sv.size)
    return (sv[:k, None] * vh[:k]).reshape((k,) + tail), True


#: a frequency-only cluster this close (fraction of its frequency) to a stable cluster is that
#: cluster's mode
FREQUENCY_ONLY_APART = 0.01


def frequency_only_clusters(diagrams, clusters) -> list:
    """The clusters of poles stable in frequency only (:func:`.stabilisation.frequency_clusters`)
    of the band's and the sub-bands' diagrams that lie more than :data:`FREQUENCY_ONLY_APART`
    from every stable cluster and from each other (the one over more orders kept): peaks whose
    damping the estimator does not settle, judged in their own band by the selection."""
    found = sorted((c for d in diagrams for c in frequency_clusters(d)),
                   key=lambda c: (-c.n_orders, c.frequency_hz))
    kept: list = []
    for c in found:
        if all(abs(c.frequency_hz - k.frequency_hz) > FREQUENCY_ONLY_APART * c.frequency_hz
               for k in (*clusters, *kept)):
            kept.append(c)
    return sorted(kept, key=lambda c: c.frequency_hz)


def diagram_and_clusters(method, f, Yp, orders, inner, spec, auto_order, pcs, pole_estimate):
    """The stabilisation diagram, its clusters (pooled over the sub-bands), the sub-bands'
    diagrams and the orders: of the pLSCF (or RFP), or of ``pole_estimate`` given."""
    if pole_estimate is None:
        d, cl, subs = multiband_clusters(method, f, Yp, orders, inner, shift=window_shift(spec),
                                          auto_order=auto_order, pcs=pcs)
        return d, cl + frequency_only_clusters((d, *subs), cl), subs, orders
    d = stabilisation_diagram(pole_estimate, inner, max_damping=MAX_DAMPING,
                              sigma_shift=window_shift(spec))
    return d, cluster_poles(d), [], [int(po.order) for po in pole_estimate]


def pole_rows(method, acc, sel, Y, references, orders):
    """The references (:func:`.references.choose_references`; one for an estimator other than
    pLSCF), the rows the pole estimate fits (compressed), whether they are principal
    components, and its orders (matrix orders with several references)."""
    refs = choose_references(acc.outputs, acc.inputs, references, acc.H[..., sel])
    if method != "lscf" and refs.n_ref > 1:
        if refs.chosen == "given":
            raise InputError(f"{opt('references')} needs the pLSCF estimator, not {method}",
                             hint=f"leave out {opt('method')}, or {opt('references')}")
        refs = choose_references(acc.outputs, acc.inputs, "none")
    Yp, pcs = compress(refs.rows(Y, acc.n_out, acc.n_in))
    est_orders = orders if refs.n_ref == 1 else matrix_orders(orders, refs.n_ref)
    return refs, Yp, pcs, est_orders
