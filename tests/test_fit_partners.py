"""Close partners (fitting/partners.py): the second mode of a close pair that the stable
clustering took as the first's scatter, found from a second pole series in the diagram and
taken only when the data show two modes."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from modaltool.fitting.partners import (
    APART_LINES,
    MAX_ROTATION,
    SERIES_SHARE,
    close_partners,
    residue_rotation,
    twin_series,
)
from modaltool.model.modal import pole_from


def _diagram(rows, band=(100.0, 150.0), status="s"):
    """A diagram from rows of (f, ζ) per order (orders 2, 4, ...)."""
    poles = [np.array([pole_from(fz, z) for fz, z in row]) for row in rows]
    return SimpleNamespace(orders=list(range(2, 2 * len(rows) + 2, 2)), poles=poles,
                           status=[[status] * p.size for p in poles], band=band)


def test_a_second_series_over_a_third_of_the_orders():
    rows = [[(125.6, 0.004)] + ([(125.2 + 0.01 * (n % 2), 0.003)] if n >= 20 else [])
            for n in range(30)]
    p = twin_series(_diagram(rows), 125.6, 0.125)
    assert p is not None
    assert abs(p) / (2 * math.pi) == pytest.approx(125.205, abs=0.006)
    assert -p.real / abs(p) == pytest.approx(0.003, rel=1e-9)
    # 10 of 30 orders is a third; 9 of 29 is not
    assert SERIES_SHARE == pytest.approx(1 / 3)
    assert twin_series(_diagram(rows[:-1]), 125.6, 0.125) is None


@pytest.mark.parametrize("twin_hz, why", [(125.45, "1.2 lines from the kept pole"),
                                          (127.0, "beyond the 1 % window")])
def test_no_series_too_near_or_too_far(twin_hz, why):
    rows = [[(125.6, 0.004), (twin_hz, 0.003)] for n in range(30)]
    assert APART_LINES == 2.0
    assert twin_series(_diagram(rows), 125.6, 0.125) is None, why


def test_scattered_twins_make_no_series():
    """Second poles at the same orders but wandering 0.6 % (over SERIES_TOL): scatter."""
    rows = [[(125.6, 0.004), ((124.95, 126.3)[n % 2], 0.003)] for n in range(30)]
    assert twin_series(_diagram(rows), 125.6, 0.125) is None


def test_unstable_twins_make_no_series():
    rows = [[(125.6, 0.004), (125.2, 0.003)] for n in range(30)]
    d = _diagram(rows)
    d.status = [["s", "f"] for _ in rows]  # the twins stable in frequency only
    assert twin_series(d, 125.6, 0.125) is None


def test_residue_rotation_by_hand():
    single = np.array([1j, -0.5j, 0.3j])
    turned = single * np.exp(1j * math.radians(30))
    assert residue_rotation(single, turned) == pytest.approx(30.0, abs=1e-9)
    assert residue_rotation(turned, single * np.exp(-1j * math.radians(30))) == pytest.approx(
        60.0, abs=1e-9)
    # a line has no sense: a residue and its negative lie along one line
    assert residue_rotation(single, -single) == pytest.approx(0.0, abs=1e-9)
    assert MAX_ROTATION == 20.0


F = np.arange(100.0, 150.0, 0.125)


def _frf(modes, noise=1e-4, seed=0, turn=()):
    """Accelerances of normal modes: (f, ζ, shape at 3 sensors, hammer at sensor 0), unit
    modal mass, with relative noise; ``turn`` (degrees per mode) turns the residues."""
    s = 2j * math.pi * F
    Y = np.zeros((3, F.size), complex)
    for k, (fz, z, shape) in enumerate(modes):
        p = pole_from(fz, z)
        phi = np.asarray(shape, float)
        r = phi * phi[0] / (2j * p.imag) * np.exp(1j * math.radians(turn[k] if turn else 0.0))
        Y += s ** 2 * (r[:, None] / (s - p) + np.conj(r)[:, None] / (s - np.conj(p)))
    rng = np.random.default_rng(seed)
    scale = noise * np.abs(Y).max()
    return Y + scale * (rng.standard_normal(Y.shape) + 1j * rng.standard_normal(Y.shape))


PAIR = [(125.2, 0.003, [1.0, 0.5, -0.3]), (125.6, 0.0036, [1.0, -0.6, 0.8]),
        (140.0, 0.004, [1.0, 0.7, 0.2])]
#: what the clustering kept: one pole between the pair, too damped, and the 140 Hz mode
KEPT = np.array([pole_from(125.45, 0.0045), pole_from(140.0, 0.004)])


def _pair_diagram():
    rows = [[(125.58 + 0.01 * (n % 3), 0.004), (140.0, 0.004)]
            + ([(125.22 + 0.01 * (n % 2), 0.003)] if n >= 15 else []) for n in range(30)]
    return _diagram(rows)


def test_a_close_pair_gets_its_second_mode():
    lam, added = close_partners(F, _frf(PAIR), "accelerance", KEPT, [_pair_diagram()],
                                shape_idx=None, band=(100.0, 150.0))
    assert len(added) == 1 and added[0] == pytest.approx(125.2, abs=0.05)
    fr = np.abs(lam) / (2 * math.pi)
    assert fr == pytest.approx([125.2, 125.6, 140.0], abs=0.01)
    assert -lam.real / np.abs(lam) == pytest.approx([0.003, 0.0036, 0.004], rel=0.02)


def test_one_frf_cannot_show_two_shapes():
    lam, added = close_partners(F, _frf(PAIR)[:1], "accelerance", KEPT, [_pair_diagram()],
                                shape_idx=None, band=(100.0, 150.0))
    assert added == [] and lam.size == 2


def test_one_mode_gets_no_partner_from_a_series_the_data_do_not_need():
    """One mode at 125.45 Hz; the diagram (made up) holds a second series at 125.1 Hz."""
    one = [(125.45, 0.0045, [1.0, 0.5, -0.3]), (140.0, 0.004, [1.0, 0.7, 0.2])]
    rows = [[(125.45, 0.0045), (125.1, 0.003), (140.0, 0.004)] for n in range(30)]
    lam, added = close_partners(F, _frf(one), "accelerance", KEPT, [_diagram(rows)],
                                shape_idx=None, band=(100.0, 150.0))
    assert added == [] and lam.size == 2


def test_a_pair_of_one_shape_is_one_mode():
    """Two modes with the same shape 0.4 Hz apart: the data cannot show two shapes, so no
    partner (a single peak's split looks the same)."""
    same = [(125.2, 0.003, [1.0, 0.5, -0.3]), (125.6, 0.0036, [1.0, 0.5, -0.3]),
            (140.0, 0.004, [1.0, 0.7, 0.2])]
    lam, added = close_partners(F, _frf(same), "accelerance", KEPT, [_pair_diagram()],
                                shape_idx=None, band=(100.0, 150.0))
    assert added == [] and lam.size == 2


def test_a_pair_whose_residues_turn_the_opposite_ways_is_one_peak():
    """The signature of one peak fitted by two poles: residues turned by +35° and -35° about
    the single pole's line. Not split (nor, by this rule, a strongly complex close pair)."""
    lam, added = close_partners(F, _frf(PAIR, turn=(35.0, -35.0, 0.0)), "accelerance", KEPT,
                                [_pair_diagram()], shape_idx=None, band=(100.0, 150.0))
    assert added == [] and lam.size == 2
    # turned by 10° each way they are two modes
    lam, added = close_partners(F, _frf(PAIR, turn=(10.0, -10.0, 0.0)), "accelerance", KEPT,
                                [_pair_diagram()], shape_idx=None, band=(100.0, 150.0))
    assert len(added) == 1 and added[0] == pytest.approx(125.2, abs=0.05)


def test_complex_shapes_need_a_band_that_needs_them_ten_times_over(monkeypatch):
    """Both modes' residues turned by 0°, +70°, −70° at the three sensors (MPC 0.3 and 0.02, as
    a roving test's scatter makes them): taken while the band needs the partner ten times over
    (F ≥ STRONG × 25, here F ~10⁷), refused when it does not (STRONG raised out of reach)."""
    import modaltool.fitting.partners as P

    s = 2j * math.pi * F
    Y = np.zeros((3, F.size), complex)
    for k, (fz, z, shape) in enumerate(PAIR):
        p = pole_from(fz, z)
        phi = np.asarray(shape, float)
        r = phi * phi[0] / (2j * p.imag) * (np.exp(1j * np.radians([0.0, 70.0, -70.0]))
                                            if k < 2 else 1.0)
        Y += s ** 2 * (r[:, None] / (s - p) + np.conj(r)[:, None] / (s - np.conj(p)))
    Y += 1e-4 * np.abs(Y).max() * np.random.default_rng(0).standard_normal(Y.shape)
    args = (F, Y, "accelerance", KEPT, [_pair_diagram()])
    assert P.STRONG == 10.0
    _, added = close_partners(*args, shape_idx=None, band=(100.0, 150.0))
    assert len(added) == 1 and added[0] == pytest.approx(125.2, abs=0.05)
    monkeypatch.setattr(P, "STRONG", 1e12)
    assert close_partners(*args, shape_idx=None, band=(100.0, 150.0))[1] == []


def test_no_diagrams_or_no_poles_change_nothing():
    Y = _frf(PAIR)
    assert close_partners(F, Y, "accelerance", KEPT, [], shape_idx=None,
                          band=(100.0, 150.0))[1] == []
    lam, added = close_partners(F, Y, "accelerance", KEPT[:0], [_pair_diagram()],
                                shape_idx=None, band=(100.0, 150.0))
    assert lam.size == 0 and added == []


def test_doctests():
    import doctest

    import modaltool.fitting.partners as P

    result = doctest.testmod(P)
    assert result.attempted >= 6 and result.failed == 0


def test_split_pair_holds_a_pair_apart_and_not_one_mode():
    from modaltool.fitting.partners import split_pair

    lam = split_pair(F, _frf(PAIR), "accelerance", KEPT, 0, 125.6, band=(100.0, 150.0))
    assert lam is not None
    assert np.sort(np.abs(lam)) / (2 * math.pi) == pytest.approx([125.2, 125.6, 140.0], abs=0.01)
    # one mode at 125.45 Hz: a second pole started at 125.6 Hz does not stay apart from it
    one = [(125.45, 0.0045, [1.0, 0.5, -0.3]), (140.0, 0.004, [1.0, 0.7, 0.2])]
    assert split_pair(F, _frf(one), "accelerance", KEPT, 0, 125.6, band=(100.0, 150.0)) is None
    # a frequency outside the band
    assert split_pair(F, _frf(PAIR), "accelerance", KEPT, 0, 125.6, band=(130.0, 150.0)) is None


def test_near_two_frequencies_on_one_pole_split_it():
    """``fit --near 125.2,125.6`` where the clustering gave one pole at 125.45 Hz: both asked
    modes come back, each at its own frequency (not the 140 Hz mode for the second)."""
    from modaltool.fitting.selection import _select
    from modaltool.fitting.stabilisation import Cluster

    clusters = [Cluster(p, [(n, p) for n in range(2, 40, 2)], np.ones(3, complex))
                for p in KEPT]
    lam, report, notes = _select(F, _frf(PAIR), "accelerance", clusters, n_modes=None,
                                 near=[125.2, 125.6], shape_idx=None, band=(100.0, 150.0))
    asked = np.sort(np.abs(lam[report])) / (2 * math.pi)
    assert asked == pytest.approx([125.2, 125.6], abs=0.01)
    assert notes["near_missing"] == []
