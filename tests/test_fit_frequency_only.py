"""Clusters of poles stable in frequency only (a shoulder whose damping wanders from order to
order): found in the diagrams, kept apart from the stable clusters, and judged in their own band
(fitting/stabilisation.py, orders.py, selection.py)."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from modaltool.fitting.orders import FREQUENCY_ONLY_APART, frequency_only_clusters
from modaltool.fitting.selection import FREQUENCY_ONLY_LINES, _recover_local
from modaltool.fitting.stabilisation import (
    Cluster,
    cluster_poles,
    frequency_clusters,
    stabilisation_diagram,
)
from modaltool.model.modal import pole_from


def _diagram(per_order_hz_zeta, band=(10.0, 500.0)):
    per = [SimpleNamespace(order=n, poles=np.array([pole_from(fz[0], fz[1]) for fz in row]),
                           shapes=np.ones((len(row), 1), complex))
           for n, row in zip(range(2, 2 * len(per_order_hz_zeta) + 2, 2), per_order_hz_zeta,
                             strict=True)]
    return stabilisation_diagram(per, band)


def test_a_wandering_damping_makes_a_frequency_only_cluster():
    """20 orders: a mode at 100 Hz steady in damping (a stable cluster) and a shoulder at
    133 Hz whose damping jumps between 1 % and 4 % from order to order (never 'd' or 's')."""
    rows = [[(100.0, 0.01), (133.0 + 0.05 * (n % 3), 0.01 if n % 2 else 0.04)] for n in range(20)]
    d = _diagram(rows)
    strict = cluster_poles(d)
    assert [round(c.frequency_hz) for c in strict] == [100]
    loose = frequency_clusters(d)
    assert [round(c.frequency_hz) for c in loose] == [100, 133]
    assert all(c.frequency_only for c in loose)
    # the frequency-only 100 Hz cluster is the stable one's mode: only 133 Hz is added
    added = frequency_only_clusters((d,), strict)
    assert [round(c.frequency_hz) for c in added] == [133]
    assert added[0].n_orders == 19  # order 2 is new ('o'), the 19 after it stable in frequency
    assert added[0].to_dict()["frequency_only"] is True
    assert "frequency_only" not in strict[0].to_dict()


def test_under_half_the_orders_is_not_a_cluster():
    rows = [[(100.0, 0.01)] + ([(133.0, 0.01 if n % 2 else 0.04)] if n >= 11 else [])
            for n in range(20)]
    assert [round(c.frequency_hz) for c in frequency_clusters(_diagram(rows))] == [100]


def test_frequency_only_clusters_of_several_diagrams_one_per_peak():
    """The same shoulder in the band's diagram and a sub-band's: the one over more orders is
    kept; one 0.5 % away is the same peak (within FREQUENCY_ONLY_APART)."""
    a = _diagram([[(133.0 + 0.02 * (n % 2), 0.01 if n % 2 else 0.04)] for n in range(20)])
    b = _diagram([[(133.6, 0.01 if n % 2 else 0.04)] for n in range(12)])
    assert FREQUENCY_ONLY_APART == 0.01
    out = frequency_only_clusters((b, a), [])
    assert len(out) == 1 and out[0].n_orders == 19


def _frf(f, modes):
    s = 2j * math.pi * f
    rec = sum(r / (s - p) + np.conj(r) / (s - np.conj(p)) for p, r in modes)
    return (s ** 2 * rec)[None, :]


@pytest.mark.parametrize("zeta, only, taken", [(0.02, True, True), (0.0005, True, False),
                                               (0.0005, False, True)])
def test_a_frequency_only_cluster_is_taken_back_only_when_broad(zeta, only, taken):
    """A strong mode at 100 Hz (kept) and a second mode at 130 Hz, as a cluster the global
    validation left out: taken back when it is a stable cluster; as a frequency-only cluster
    only when its half-power bandwidth 2ζf spans FREQUENCY_ONLY_LINES lines (0.5 Hz lines:
    ζ 2 % spans 10, ζ 0.05 % a quarter of one)."""
    f = np.arange(50.0, 200.0, 0.5)
    p1, p2 = pole_from(100.0, 0.01), pole_from(130.0, zeta)
    Y = _frf(f, [(p1, -1j * 1e-3), (p2, -1j * 3e-4 * (zeta / 0.02))])
    rng = np.random.default_rng(7)
    Y = Y + 1e-4 * np.max(np.abs(Y)) * (rng.standard_normal(Y.shape)
                                        + 1j * rng.standard_normal(Y.shape))
    c = Cluster(p2, [(n, p2) for n in range(2, 40, 2)], np.ones(1, complex), 1, only)
    lam, back = _recover_local(f, Y, "accelerance", np.array([p1]), [c], shape_idx=None,
                               band=(55.0, 195.0))
    assert FREQUENCY_ONLY_LINES == 2.0
    assert (back == pytest.approx([130.0], abs=0.5)) if taken else back == []
    assert lam.size == (2 if taken else 1)


def test_peak_rise_of_a_mode_and_of_a_smooth_stretch():
    """A mode's own peak over its band's ends, by hand: an SDOF accelerance at 130 Hz, ζ 2 %
    (ζf = 2.6 Hz), on 0.5 Hz lines over ±26 Hz (ten half-power half-widths): the end tenths lie
    8 to 10 half-widths away, where |H|² is 1/65 to 1/100 of the peak's, and the accelerance's
    ω⁴ lifts the upper end (×2 at 156 Hz): a rise of about 50.
    A smooth ramp of the data (what a pole bending a stretch leaves) rises by under 1."""
    from modaltool.fitting.selection import FREQUENCY_ONLY_RISE, _peak_rise

    f = np.arange(104.0, 156.5, 0.5)
    p = pole_from(130.0, 0.02)
    Y = _frf(f, [(p, -1j * 1e-3)])
    rise = _peak_rise(f, Y, np.array([], complex), "accelerance", 130.0)
    s = 2j * math.pi * f
    H = (s ** 2 * (-1j * 1e-3 / (s - p) + 1j * 1e-3 / (s - np.conj(p))))
    k = f.size // 10
    by_hand = np.max(np.abs(H[(f >= 129.5) & (f <= 130.5)]) ** 2) / max(
        np.median(np.abs(H[:k]) ** 2), np.median(np.abs(H[-k:]) ** 2))
    assert rise == pytest.approx(by_hand, rel=1e-9)
    assert 35 < rise < 80
    ramp = (1e-2 * (1 + 0.01 * (f - 104.0)))[None, :].astype(complex)
    assert _peak_rise(f, ramp, np.array([], complex), "accelerance", 130.0) < 1.0
    assert FREQUENCY_ONLY_RISE == 4.0
