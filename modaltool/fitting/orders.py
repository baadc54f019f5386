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
    SETTLED,
    StabilisationDiagram,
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


def neighbours(a, b) -> bool:
    """Whether two clusters lie within either's neighbourhood, ``max(0.3 %, ζ/4)`` of its
    ``|λ|`` (:func:`~.stabilisation.cluster_poles`'s): one mode, unless their shapes say two."""
    return abs(a.pole - b.pole) <= max(max(0.003, 0.25 * a.damping_ratio) * abs(a.pole),
                                       max(0.003, 0.25 * b.damping_ratio) * abs(b.pole))


#: the highest order the default reaches, from the peaks or by extension
ORDER_CAP = 160
#: the top fraction of a diagram's orders looked at for poles still converging
TOP_FRACTION = 0.2
#: a track still converging is a mode when its peak is at least this fraction of the data
TRACK_STRENGTH = 0.3
#: ... and the diagram is still finding modes when this share of its clusters start late
LATE_SHARE = 0.25


def unconverged_tracks(diagram, clusters, f, Y) -> list:
    """Modes still converging at the top of a stabilisation diagram, Hz.

    A track is a run of poles stable in frequency and in damping or shape (status ``d``,
    ``v`` or ``s``) through at least 60 % of the top :data:`TOP_FRACTION` of the orders (at
    least 4 orders), within one cluster neighbourhood (:func:`~.stabilisation.cluster_poles`).
    It is a mode still converging when no cluster of the whole diagram (``clusters``) lies
    within its neighbourhood — it has begun to stabilise but has not yet persisted over enough
    orders to be a cluster — and when it is strong: its peak ``‖R‖/σ`` (the residues over the
    rows at its highest order, ``σ = −Re λ``) is at least :data:`TRACK_STRENGTH` of the norm of
    the data ``Y`` at its frequency. The tracks a high order adds where it fits noise are
    weaker (under 0.2 on the real frame). Deterministic (the clustering is).

    Parameters
    ----------
    diagram : StabilisationDiagram
    clusters : sequence of Cluster
        The clusters of ``diagram``.
    f : ndarray, shape (n_f,)
        Lines, Hz.
    Y : ndarray, complex, shape (rows, n_f) or (rows, references, n_f)
        The data the diagram's poles were estimated from (its residues are in their form).

    Returns
    -------
    list of float
        The tracks' frequencies, Hz, increasing; empty when the top has converged.

    Examples
    --------
    A pole of unit residue, stable in frequency and damping over the top orders only:

    >>> from modaltool.fitting.stabilisation import StabilisationDiagram
    >>> import numpy as np
    >>> lam = 2 * np.pi * 50 * (-0.01 + 1j * np.sqrt(1 - 0.01 ** 2))
    >>> f = np.linspace(1.0, 100.0, 100)
    >>> Y = (1 / (2j * np.pi * f - lam))[None, :]
    >>> st = ["o"] * 5 + ["d"] * 4
    >>> d = StabilisationDiagram(list(range(2, 20, 2)), [np.array([lam])] * 9,
    ...                          [np.ones((1, 1))] * 9, [[s] for s in st], {}, (1.0, 100.0))
    >>> [round(x, 3) for x in unconverged_tracks(d, [], f, Y)]
    [50.0]
    """
    k = len(diagram.orders)
    t = max(4, int(np.ceil(TOP_FRACTION * k)))
    if k < t + 1:
        return []
    top = StabilisationDiagram(diagram.orders[-t:], diagram.poles[-t:], diagram.shapes[-t:],
                               diagram.status[-t:], diagram.criteria, diagram.band,
                               diagram.max_damping)
    tracks = cluster_poles(top, min_orders=int(np.ceil(0.6 * t)), statuses=SETTLED)
    rows = Y.reshape(-1, Y.shape[-1])
    out = []
    for tr in tracks:
        if any(neighbours(tr, c) for c in clusters):
            continue
        win = np.abs(f - tr.frequency_hz) <= 0.01 * tr.frequency_hz
        if not win.any():
            continue
        data = np.max(np.linalg.norm(rows[:, win], axis=0))
        if np.linalg.norm(tr.shape) >= TRACK_STRENGTH * max(-tr.pole.real, 1e-12) * data > 0:
            out.append(tr.frequency_hz)
    return out


def still_converging(diagram, clusters, f, Y, covered=()) -> bool:
    """Whether the top of a stabilisation diagram is still converging: a strong pole still
    stabilising at its top (:func:`unconverged_tracks`) while at least :data:`LATE_SHARE` of
    its clusters first appear in the top third of its orders (modes still being found as the
    order grows).

    A diagram whose clusters have long settled is not extended for a strong pole alone (a
    heavily damped or close mode the higher orders would split), nor for late clusters
    alone (they are found already). ``covered``: clusters found elsewhere (the sub-bands),
    which cover a track as the diagram's own do. A diagram without any cluster is left to the
    deflation (step 5 of the fit), as before.

    Parameters
    ----------
    diagram : StabilisationDiagram
    clusters : sequence of Cluster
        The clusters of ``diagram``.
    f, Y : ndarray
        Lines (Hz) and the data the poles were estimated from (:func:`unconverged_tracks`).
    covered : sequence of Cluster
        Clusters found elsewhere.

    Returns
    -------
    bool

    Examples
    --------
    A strong pole stable over the top orders, and one of two clusters first found at order 36
    of 2 … 40:

    >>> from modaltool.fitting.stabilisation import Cluster, StabilisationDiagram
    >>> import numpy as np
    >>> lam = 2 * np.pi * 50 * (-0.01 + 1j * np.sqrt(1 - 0.01 ** 2))
    >>> f = np.linspace(1.0, 100.0, 100)
    >>> Y = (1 / (2j * np.pi * f - lam))[None, :]
    >>> d = StabilisationDiagram(list(range(2, 42, 2)), [np.array([lam])] * 20,
    ...                          [np.ones((1, 1))] * 20, [["o"]] * 16 + [["s"]] * 4, {},
    ...                          (1.0, 100.0))
    >>> early, late = Cluster(-1 + 60j, [(4, 0j)]), Cluster(-1 + 500j, [(36, 0j)])
    >>> still_converging(d, [early, late], f, Y), still_converging(d, [early] * 4, f, Y)
    (True, False)
    """
    if not clusters or len(diagram.orders) < 2:
        return False
    o0, o1 = diagram.orders[0], diagram.orders[-1]
    late = sum(1 for c in clusters if c.members[0][0] > o0 + 2 * (o1 - o0) / 3)
    return (late >= LATE_SHARE * len(clusters)
            and bool(unconverged_tracks(diagram, list(clusters) + list(covered), f, Y)))


def scalar_order(matrix_order: int, n_ref: int) -> int:
    """The (even) scalar max order whose matrix orders (:func:`.references.matrix_orders`)
    reach ``matrix_order`` with ``n_ref`` references, at most :data:`ORDER_CAP`; with one
    reference ``matrix_order`` itself.

    >>> scalar_order(60, 1), scalar_order(107, 3), scalar_order(20, 3)
    (60, 160, 30)
    """
    if n_ref <= 1:
        return int(matrix_order)
    from modaltool.fitting.references import FACTOR

    m = int(np.ceil(matrix_order * n_ref / FACTOR))
    return int(min(ORDER_CAP, m + m % 2))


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


def band_diagram(method, f, Y, orders, band, *, shift=0.0, pcs=False, poly=False,
                 extend_to=None, covered=()):
    """Stabilisation diagram of one band and its clusters, the orders extended while the top
    of the diagram is still converging.

    With ``extend_to`` (an order above ``orders[-1]``), when the top is still converging
    (:func:`still_converging`), the orders are doubled once, at most to ``extend_to`` (same
    step); only the new orders are estimated (each order's poles do not depend on the
    others'). A diagram that has converged costs one look at its top orders. ``covered``:
    clusters found elsewhere (the lower sub-bands, where a low mode converges), which a track
    need not become.

    Returns
    -------
    (StabilisationDiagram, list of Cluster)
    """
    mac = SAME_MODE_MAC if poly else None
    orders = list(orders)
    per_order = _poles_per_order(method, f, Y, orders, pcs)

    def diagram_of(per_order):
        d = stabilisation_diagram(per_order, band, max_damping=MAX_DAMPING, sigma_shift=shift,
                                  repeated_tol=RESOLVABLE if poly else None)
        return d, cluster_poles(d, shape_mac=mac, repeated_tol=RESOLVABLE)

    d, cl = diagram_of(per_order)
    if extend_to is None or len(orders) < 2:
        return d, cl
    step = orders[-1] - orders[-2]
    top = min(extend_to, 2 * orders[-1])
    if top <= orders[-1] or not still_converging(d, cl, f, Y, covered):
        return d, cl
    new = list(range(orders[-1] + step, top + 1, step))
    d, cl = diagram_of(per_order + _poles_per_order(method, f, Y, new, pcs))
    return d, cl


#: two poles whose shapes (residues over rows × references) have a MAC below this are
#: different modes (a close or repeated pair)
SAME_MODE_MAC = 0.8
#: ... if they lie more than this fraction of their half-power half-width ζ|λ| apart; closer, the
#: pair is one pole of a repeated root
RESOLVABLE = 0.1


def multiband_clusters(method, f, Y, orders, inner, *, auto_order=True, shift=0.0, pcs=False,
                       extend_to=None):
    """Stabilisation diagram of the band and clusters pooled over its sub-bands.

    Returns the band's diagram (for the report), the pooled clusters (a cluster dropped when it
    lies within the neighbourhood of one that persists over more orders — and, from a
    poly-reference estimate (``Y`` 3-D: rows × references × lines), whose shape it shares)
    and the diagrams of the lower sub-bands (also for the report: the low modes stabilise
    there). ``extend_to``: the band's diagram grows past ``orders`` up to this order while
    its top is still converging (:func:`band_diagram`); its ``orders`` say how far it went.
    """
    from modaltool.fitting.stabilisation import mac_rows

    poly = Y.ndim == 3 and method == "lscf"
    n_ref = Y.shape[1] if poly else 1
    mac = SAME_MODE_MAC if poly else None
    spans = _subbands(f, inner)
    subs: list = []
    sub_cl: list = []  # the sub-bands first: a low mode they find is no reason to extend
    for lo, hi, keep_hi in spans[1:]:
        sel = (f >= lo) & (f <= hi)
        if np.count_nonzero(sel) < 8:
            continue
        if auto_order:
            mo = min(orders[-1], default_max_order(f[sel], Y[..., sel]))
            ords = [n for n in orders if n <= max(mo // n_ref, 8 if poly else 2)]
        else:
            ords = orders
        d, cl = band_diagram(method, f[sel], Y[..., sel], ords, (inner[0], min(inner[1], keep_hi)),
                             shift=shift, pcs=pcs, poly=poly)
        subs.append(d)
        sub_cl.append(cl)
    diagram, band_cl = None, []
    if f.size >= 8:
        diagram, band_cl = band_diagram(method, f, Y, orders,
                                        (inner[0], min(inner[1], spans[0][2])), shift=shift,
                                        pcs=pcs, poly=poly, extend_to=extend_to,
                                        covered=[c for cl in sub_cl for c in cl])
    pooled = list(band_cl) + [c for cl in sub_cl for c in cl]
    pooled.sort(key=lambda c: (-c.n_orders, c.frequency_hz))
    def apart(c, k):
        if not neighbours(c, k):
            return True
        d = abs(c.pole - k.pole)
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
    diagrams and the orders: of the pLSCF (or RFP), or of ``pole_estimate`` given.

    With ``auto_order`` (no ``max_order`` given) the pLSCF's band diagram is extended past
    ``orders`` while its top is still converging (:func:`band_diagram`), up to
    :data:`ORDER_CAP` (its matrix order with several references); the orders returned are
    those the diagram holds."""
    if pole_estimate is None:
        extend_to = None
        if auto_order and method == "lscf":
            extend_to = (matrix_orders([ORDER_CAP], Yp.shape[1])[-1] if Yp.ndim == 3
                         else ORDER_CAP)
        d, cl, subs = multiband_clusters(method, f, Yp, orders, inner, shift=window_shift(spec),
                                          auto_order=auto_order, pcs=pcs, extend_to=extend_to)
        return (d, cl + frequency_only_clusters((d, *subs), cl), subs,
                orders if extend_to is None else list(d.orders))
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
