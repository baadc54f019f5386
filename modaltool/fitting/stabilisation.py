"""Stabilisation diagram and the deterministic clustering of stable poles.

A pole of order n is compared with the nearest pole of the previous order (docs/references.md §3):
stable in frequency when ``|Δf|/f < 1 %``, in damping when ``|Δζ|/ζ < 5 %`` (MATLAB modalsd
defaults), in shape when ``MAC > 0.98`` (ATA IMAT). Status letters, as test-lab software prints
them: ``o`` new, ``f`` frequency, ``d`` frequency and damping, ``v`` frequency and shape, ``s``
all three, ``u`` unstable (negative damping) or over-damped (ζ > ``max_damping``).

:func:`cluster_poles` groups the fully stable poles across orders: repeatedly take the pole whose
neighbourhood holds poles of the most orders, gather the nearest pole of each order within that
neighbourhood, and stop when no neighbourhood spans enough orders. The neighbourhood is relative
to the pole and grows with its damping (``max(0.3 %, ζ/4)`` of |λ|), so that two modes 2 % apart
with light damping stay apart while the scatter of a heavily damped mode still clusters. The order
of operations is fixed and ties are broken by frequency, so the result is deterministic.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["StabilisationDiagram", "stabilisation_diagram", "cluster_poles", "Cluster",
           "frequency_clusters",
           "write_stabilisation_csv", "CRITERIA", "SETTLED", "mac_rows"]

#: default stability criteria
CRITERIA = {"frequency": 0.01, "damping": 0.05, "mac": 0.98}


@dataclass
class StabilisationDiagram:
    """Poles of every order with their stability status.

    Attributes
    ----------
    orders : list of int
    poles : list of ndarray (complex)
        Per order, the poles (rad/s, Im > 0) whose frequency lies in the band.
    shapes : list of ndarray (complex, (k, n_frf))
    status : list of list of str
    criteria : dict
    band : (float, float)
    """

    orders: list
    poles: list
    shapes: list
    status: list
    criteria: dict
    band: tuple
    max_damping: float = 0.2

    def to_dict(self, clusters=(), selected=()) -> dict:
        """JSON-able lists: one entry per pole (order, frequency, damping, status)."""
        order, freq, damp, stat = [], [], [], []
        for n, lam, st in zip(self.orders, self.poles, self.status, strict=True):
            for p, s in zip(lam, st, strict=True):
                fr = abs(p) / (2 * math.pi)
                order.append(int(n))
                freq.append(float(f"{fr:.7g}"))
                damp.append(float(f"{-p.real / abs(p):.6g}"))
                stat.append(s)
        return {
            "criteria": {"frequency": self.criteria["frequency"],
                         "damping": self.criteria["damping"], "mac": self.criteria["mac"]},
            "band_hz": [float(self.band[0]), float(self.band[1])],
            "orders": [int(n) for n in self.orders],
            "order": order, "frequency_hz": freq, "damping_ratio": damp, "status": stat,
            "clusters": [c.to_dict() for c in clusters],
            "selected_hz": [float(f"{s:.7g}") for s in selected],
        }


def mac_rows(a: np.ndarray, b: np.ndarray) -> float:
    """MAC of two complex vectors, ``|aᴴb|²/(aᴴa·bᴴb)`` (0 when either is zero)."""
    den = np.vdot(a, a).real * np.vdot(b, b).real
    return float(abs(np.vdot(a, b)) ** 2 / den) if den > 0 else 0.0


def stabilisation_diagram(per_order, band, *, criteria=None, max_damping: float = 0.2,
                          sigma_shift: float = 0.0,
                          repeated_tol: float | None = None) -> StabilisationDiagram:
    """Stability status of every pole in ``band`` against the previous order.

    Parameters
    ----------
    per_order : sequence of PolesAtOrder
        Poles and residue estimates per order, increasing order.
    band : (float, float)
        Band, Hz; poles outside are dropped.
    criteria : dict, optional
        ``{"frequency": 0.01, "damping": 0.05, "mac": 0.98}`` by default.
    max_damping : float
        Poles more damped than this are marked ``u``.
    sigma_shift : float
        Decay rate 1/τ (1/s) an exponential window added to every pole: the damping limits
        apply to ``(−Re λ − sigma_shift)/|λ|``, the damping the pole will have once corrected.
    repeated_tol : float, optional
        Poly-reference estimates: poles of one order within ``repeated_tol·ζ|λ|`` of each
        other are one repeated root, whose split into two rank-one residues changes from
        order to order while their sum does not; the shape criterion then compares the sums.

    Returns
    -------
    StabilisationDiagram
    """
    crit = dict(CRITERIA, **(criteria or {}))
    orders, poles, shapes, status = [], [], [], []
    prev_lam = prev_shape = None
    for po in per_order:
        lam = np.asarray(po.poles, complex)
        fr = np.abs(lam) / (2 * math.pi)
        sel = (fr >= band[0]) & (fr <= band[1])
        lam, sh = lam[sel], np.asarray(po.shapes)[sel]
        st = []
        for i, p in enumerate(lam):
            z = -p.real / abs(p)
            zc = (-p.real - sigma_shift) / abs(p)
            if not (0 < zc <= max_damping):
                st.append("u")
                continue
            if prev_lam is None or prev_shape is None or prev_lam.size == 0:  # set together
                st.append("o")
                continue
            j = int(np.argmin(np.abs(prev_lam - p)))
            q = prev_lam[j]
            fq, zq = abs(q) / (2 * math.pi), -q.real / abs(q)
            okf = abs(fr[sel][i] - fq) / fq < crit["frequency"]
            okd = zq > 0 and abs(z - zq) / zq < crit["damping"]
            a, b = sh[i], prev_shape[j]
            if repeated_tol is not None:
                tol = max(repeated_tol * max(zq, 0.0), 1e-6) * abs(q)
                now = np.abs(lam - p) <= tol
                before = np.abs(prev_lam - q) <= tol
                if now.sum() >= 2 and before.sum() >= 2:
                    a, b = sh[now].sum(axis=0), prev_shape[before].sum(axis=0)
            okv = mac_rows(a, b) > crit["mac"]
            st.append("s" if okf and okd and okv else "d" if okf and okd else
                      "v" if okf and okv else "f" if okf else "o")
        orders.append(int(po.order))
        poles.append(lam)
        shapes.append(sh)
        status.append(st)
        prev_lam, prev_shape = lam, sh
    return StabilisationDiagram(orders, poles, shapes, status, crit, (float(band[0]),
                                float(band[1])), max_damping)


@dataclass
class Cluster:
    """Stable poles of one physical mode across orders."""

    pole: complex
    members: list = field(default_factory=list)  # (order, pole)
    shape: np.ndarray | None = None
    #: 2 when most of its orders hold a second pole at the same place with another shape (a
    #: repeated root of a poly-reference estimate), else 1
    multiplicity: int = 1
    #: made of poles stable in frequency only (:func:`frequency_clusters`): judged in its own
    #: band, never by the global validation alone
    frequency_only: bool = False

    @property
    def frequency_hz(self) -> float:
        """Undamped natural frequency of the centre, Hz."""
        return abs(self.pole) / (2 * math.pi)

    @property
    def damping_ratio(self) -> float:
        """Damping ratio of the centre."""
        return -self.pole.real / abs(self.pole)

    @property
    def n_orders(self) -> int:
        """How many orders the cluster spans."""
        return len(self.members)

    def to_dict(self) -> dict:
        """JSON-able summary."""
        out = {"frequency_hz": float(f"{self.frequency_hz:.7g}"),
               "damping_ratio": float(f"{self.damping_ratio:.6g}"),
               "n_orders": self.n_orders,
               "orders": [int(n) for n, _ in self.members]}
        if self.frequency_only:
            out["frequency_only"] = True
        return out


#: the statuses of a pole stable in frequency and in damping or shape (or all three)
SETTLED = ("s", "d", "v")


def _poles_with(diagram: StabilisationDiagram, statuses) -> tuple:
    """The diagram's poles whose status is one of ``statuses``: their values (rad/s), the
    index of their order, and their shapes (a list)."""
    lam, ordk, shapes = [], [], []
    for k, (poles, st, sh) in enumerate(zip(diagram.poles, diagram.status, diagram.shapes,
                                            strict=True)):
        for i, s in enumerate(st):
            if s in statuses:
                lam.append(poles[i])
                ordk.append(k)
                shapes.append(sh[i])
    return np.array(lam, complex), np.array(ordk, int), shapes


def cluster_poles(diagram: StabilisationDiagram, *, min_orders: int | None = None,
                  statuses=("s",), rel_tol: float = 0.003, damping_tol: float = 0.25,
                  shape_mac: float | None = None, repeated_tol: float = 0.1) -> list:
    """Group stable poles across orders; clusters that span at least ``min_orders`` orders.

    Parameters
    ----------
    diagram : StabilisationDiagram
    min_orders : int, optional
        Persistence needed, default ``max(3, 15 % of the orders)``.
    statuses : tuple of str
        Which statuses count as stable.
    rel_tol, damping_tol : float
        Neighbourhood radius ``max(rel_tol, damping_tol·ζ)·|λ|``.
    shape_mac : float, optional
        When given (a poly-reference estimate, whose shapes carry the participation over the
        references), a pole is in another's neighbourhood only when their shapes' MAC is at
        least this, or when they lie within ``repeated_tol·ζ|λ|`` (one repeated root,
        whose shapes are any basis of its subspace): two modes of a close pair, both present
        at each order, make two clusters instead of one.

    Returns
    -------
    list of Cluster
        Sorted by frequency; centre = median frequency and median damping of the members.
    """
    n_ord = len(diagram.orders)
    if min_orders is None:
        min_orders = max(3, int(math.ceil(0.15 * n_ord)))
    lam, ordk, sh_l = _poles_with(diagram, statuses)
    if not lam.size:
        return []
    zeta = -lam.real / np.abs(lam)
    radius = np.maximum(rel_tol, damping_tol * zeta) * np.abs(lam)
    dist = np.abs(lam[:, None] - lam[None, :])
    within = dist <= radius[:, None]
    if shape_mac is not None:
        V = np.array(sh_l)
        norm = np.sum(np.abs(V) ** 2, axis=1)
        norm[norm == 0] = 1.0
        G = np.abs(V.conj() @ V.T) ** 2 / np.outer(norm, norm)
        within &= (G >= shape_mac) | (dist <= repeated_tol * zeta[:, None] * np.abs(lam)[:, None])
    alive = np.ones(lam.size, bool)
    clusters = []
    while alive.any():
        best: int | np.integer
        best, best_n = -1, 0
        for i in np.flatnonzero(alive):
            n = np.unique(ordk[within[i] & alive]).size
            if n > best_n or (n == best_n and best >= 0 and lam[i].imag < lam[best].imag):
                best, best_n = i, n
        if best_n < min_orders:
            break
        picked = []
        for k in np.unique(ordk[within[best] & alive]):
            cand = np.flatnonzero(within[best] & alive & (ordk == k))
            j = cand[np.argmin(dist[best, cand])]
            picked.append(j)
        members = np.array(picked)
        mult = 1
        if shape_mac is not None:  # orders with a second pole here, of another shape
            twin = (dist[members] <= repeated_tol * zeta[members, None] * np.abs(lam[members, None]))
            twin &= (ordk[None, :] == ordk[members, None]) & alive[None, :]
            twin &= G[members] < shape_mac
            n_twin = int(np.count_nonzero(twin.any(axis=1)))
            mult = 2 if n_twin >= max(2, 0.5 * members.size) else 1
        # centre: median frequency and damping
        wn = np.median(np.abs(lam[members]))
        z = np.median(zeta[members])
        centre = complex(-z * wn, wn * math.sqrt(1 - z * z))
        top = members[np.argmax(ordk[members])]
        clusters.append(Cluster(centre, [(diagram.orders[ordk[j]], complex(lam[j]))
                                         for j in members], np.asarray(sh_l[top]), mult))
        alive[members] = False
        # a pole that was within the neighbourhood but not taken is dropped too: it belongs to
        # this mode's scatter (one per order was kept)
        alive[within[best]] = False
    clusters.sort(key=lambda c: c.frequency_hz)
    return clusters


#: the share of a diagram's orders a frequency-only cluster must span
FREQUENCY_ONLY_SHARE = 0.5
#: ... within this fraction of its frequency
FREQUENCY_ONLY_TOL = 0.005


def frequency_clusters(diagram: StabilisationDiagram, *, share: float = FREQUENCY_ONLY_SHARE,
                       rel_tol: float = FREQUENCY_ONLY_TOL) -> list:
    """Clusters of poles stable in frequency (``s``, ``d``, ``v`` or ``f``) over at least
    ``share`` of the orders, grouped by frequency alone.

    A weak mode on the flank of a strong one (a shoulder) keeps its frequency from order to
    order while its damping wanders (4.8 % to 0.9 % between orders on a spruce plate's 133 Hz
    shoulder): no two of its poles are then within :func:`cluster_poles`'s neighbourhood in
    the complex plane, and it makes no cluster. Persistence in frequency over half the orders
    or more is the sign of a peak in the data; the damping of such a cluster (the median of
    its members') is only a start for the refinement, and the cluster is marked
    ``frequency_only``: the fit judges it in its own band (:mod:`.selection`).

    Parameters
    ----------
    diagram : StabilisationDiagram
    share : float
        The share of the diagram's orders a cluster must span (at least 3 orders).
    rel_tol : float
        Its poles lie within ``rel_tol`` of its frequency.

    Returns
    -------
    list of Cluster
        Sorted by frequency; ``frequency_only`` set; the centre is the median frequency and
        damping of the members (one per order, the nearest in frequency).

    Examples
    --------
    >>> import numpy as np
    >>> from types import SimpleNamespace as Po
    >>> from modaltool.model.modal import pole_from as pole
    >>> per = [Po(order=n, poles=np.array([pole(100 + 0.01 * n, 0.01 + 0.002 * (n % 3))]),
    ...           shapes=np.ones((1, 1), complex)) for n in range(2, 22, 2)]
    >>> d = stabilisation_diagram(per, (50.0, 150.0))
    >>> cluster_poles(d)   # the damping changes by 20-40 % from order to order
    []
    >>> [(round(c.frequency_hz, 2), c.n_orders) for c in frequency_clusters(d)]
    [(100.12, 9)]
    """
    lam, ordk, sh_l = _poles_with(diagram, (*SETTLED, "f"))
    need = max(3, int(math.ceil(share * len(diagram.orders))))
    if lam.size < need:
        return []
    wn = np.abs(lam)
    # sorted by frequency, each pole's neighbourhood is a run of the sorted poles: the orders
    # it holds are counted from per-order running sums (cost linear in the poles per cluster)
    srt = np.argsort(wn, kind="stable")
    lam, ordk, wn = lam[srt], ordk[srt], wn[srt]
    sh_l = [sh_l[i] for i in srt]
    lo = np.searchsorted(wn, wn * (1 - rel_tol), side="left")
    hi = np.searchsorted(wn, wn * (1 + rel_tol), side="right")
    n_ord = len(diagram.orders)
    alive = np.ones(lam.size, bool)
    out = []
    while alive.any():
        onehot = np.zeros((lam.size + 1, n_ord), np.int32)
        onehot[1:][np.flatnonzero(alive), ordk[alive]] = 1
        cum = np.cumsum(onehot, axis=0)
        counts = np.count_nonzero(cum[hi] - cum[lo] > 0, axis=1)
        counts[~alive] = 0
        best = int(np.argmax(counts))  # the lowest of the most persistent
        if counts[best] < need:
            break
        w = np.zeros(lam.size, bool)
        w[lo[best]:hi[best]] = True
        w &= alive
        members = np.array([c[np.argmin(np.abs(wn[c] - wn[best]))]
                            for k in np.unique(ordk[w])
                            for c in [np.flatnonzero(w & (ordk == k))]])
        w0 = float(np.median(wn[members]))
        z = float(np.median(-lam[members].real / wn[members]))
        centre = complex(-z * w0, w0 * math.sqrt(max(1 - z * z, 0.0)))
        top = members[np.argmax(ordk[members])]
        out.append(Cluster(centre, [(diagram.orders[ordk[j]], complex(lam[j]))
                                    for j in sorted(members, key=lambda j: ordk[j])],
                           np.asarray(sh_l[top]), frequency_only=True))
        alive[w] = False
    out.sort(key=lambda c: c.frequency_hz)
    return out


def write_stabilisation_csv(data: dict, path) -> None:
    """Write the diagram of :meth:`StabilisationDiagram.to_dict` as CSV (one row per pole)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["order", "frequency_hz", "damping_ratio", "status"])
        for row in zip(data["order"], data["frequency_hz"], data["damping_ratio"], data["status"],
                       strict=True):
            w.writerow(row)
