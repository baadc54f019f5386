"""Indicators over references (issue 23): the CMIF of every reference, how many modes share a
CMIF peak, the MMIF — against closed forms.

The sets are ``H = U diag(h_r) Vᵀ`` with orthonormal columns U (3 outputs) and an orthogonal V
(2 inputs): the singular values are then exactly |h_r| and the MMIF eigenvalues exactly
Re(h_r)²/|h_r|², those of each SDOF alone.
"""
import numpy as np
import pytest

from modaltool.errors import InputError
from modaltool.measure.indicators import cmif_curves, cmif_peak_counts, frf_noise, mmif

F = np.linspace(5.0, 45.0, 4001)   # 0.01 Hz lines
W = 2 * np.pi * F
ZETA = 0.015
C = 1 / np.sqrt(2)
U = np.array([[0.6, 0.0], [0.0, 1.0], [0.8, 0.0]])      # orthonormal columns, 3 outputs
V = np.array([[C, C], [C, -C]])                           # orthogonal, 2 inputs


def sdof(fn, zeta=ZETA):
    """Receptance of one unit-modal-mass mode, 1/(ωn² − ω² + 2jζωnω), m/N."""
    wn = 2 * np.pi * fn
    return 1 / (wn ** 2 - W ** 2 + 2j * zeta * wn * W)


def two_by_three(h1, h2):
    """H[3, 2, f] = U diag(h1, h2) Vᵀ."""
    return np.einsum("ok,kf,ik->oif", U, np.array([h1, h2]), V)


def at(fhz):
    return int(np.argmin(np.abs(F - fhz)))


def test_cmif_is_the_singular_values_of_every_reference():
    h1, h2 = sdof(20.0), sdof(30.0)
    S = cmif_curves(two_by_three(h1, h2))
    assert S.shape == (2, F.size)
    ref = np.sort(np.abs([h1, h2]), axis=0)[::-1]
    np.testing.assert_allclose(S, ref, rtol=1e-12)


def test_repeated_root_gives_two_at_its_peak_and_a_single_mode_one():
    # two modes at 20 Hz with orthogonal shapes, one at 30 Hz (with the first shape)
    H = two_by_three(sdof(20.0) + sdof(30.0), sdof(20.0))
    p = cmif_peak_counts(F, H)
    np.testing.assert_allclose(p.frequency_hz, [20.0, 30.0], atol=0.05)  # the other mode pulls
    assert p.count.tolist() == [2, 1]


def test_one_reference_sees_one_mode_per_peak():
    H = two_by_three(sdof(20.0) + sdof(30.0), sdof(20.0))[:, :1]
    assert cmif_peak_counts(F, H).count.tolist() == [1, 1]


def test_close_pair_with_two_shapes_gives_two():
    # the pair, 20.0 and 20.1 Hz at ζ 1.5 %: one CMIF peak, two modes
    p = cmif_peak_counts(F, two_by_three(sdof(20.0), sdof(20.1)))
    assert p.count.tolist() == [2]
    assert 20.0 <= p.frequency_hz[0] <= 20.1


def test_neighbour_on_the_flank_is_not_a_shared_peak():
    # 20 and 22 Hz: at 20 Hz σ2 = |h(22)| is only −17 dB below σ1 (rule 1 passes), but it
    # peaks at ~21 Hz, between the modes, outside the 20 Hz half-power band (rule 2)
    h1, h2 = sdof(20.0), sdof(22.0)
    i = at(20.0)
    assert 20 * np.log10(np.abs(h2[i]) / np.abs(h1[i])) > -20.0
    p = cmif_peak_counts(F, two_by_three(h1, h2))
    np.testing.assert_allclose(p.frequency_hz, [20.0, 22.0], atol=0.01)
    assert p.count.tolist() == [1, 1]


def test_weak_second_value_and_noise_do_not_count():
    # a repeated root whose second mode is 26 dB weaker: below the 20 dB rule
    H = two_by_three(sdof(20.0), 0.05 * sdof(20.0))
    assert cmif_peak_counts(F, H).count.tolist() == [1]
    assert cmif_peak_counts(F, H, shared_db=30.0).count.tolist() == [2]
    # equal modes, but the noise estimate above σ2 at the peak: one
    H = two_by_three(sdof(20.0), 0.5 * sdof(20.0))
    s2 = cmif_curves(H)[1, at(20.0)]
    assert cmif_peak_counts(F, H, noise=0.9 * s2).count.tolist() == [2]
    assert cmif_peak_counts(F, H, noise=1.1 * s2).count.tolist() == [1]


def test_frf_noise_closed_form():
    # γ² = 0.5, n = 8: each FRF's error |H|·√(0.5/(2·8·0.5)) = |H|/4; six FRFs of |H| = 2
    H = np.full((3, 2, 4), 2.0 + 0j)
    g2 = np.full(H.shape, 0.5)
    np.testing.assert_allclose(frf_noise(H, g2, 8), np.sqrt(6) * 0.5, rtol=1e-14)
    g2[0, 0, 1] = 0.0  # no coherence: the error is unbounded
    assert np.isinf(frf_noise(H, g2, 8)[1]) and np.isfinite(frf_noise(H, g2, 8)[0])
    g2[:] = 1.0
    np.testing.assert_array_equal(frf_noise(H, g2, 8), 0.0)


def test_mmif_sdof_closed_form():
    h = sdof(20.0)
    lam = mmif(h[None, None, :], "receptance")
    np.testing.assert_allclose(lam[0], h.real ** 2 / np.abs(h) ** 2, rtol=1e-10, atol=1e-15)
    assert lam[0, at(20.0)] < 1e-6   # ω = ωn falls on a line: Re h = 0 there
    # accelerance is −ω² × receptance: the same λ; mobility jω ×: the same after its turn
    np.testing.assert_allclose(mmif((-(W ** 2) * h)[None, None, :], "accelerance"), lam,
                               rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(mmif((1j * W * h)[None, None, :], "mobility"), lam,
                               rtol=1e-10, atol=1e-15)


def test_mmif_two_by_three_closed_form_and_repeated_root():
    h1, h2 = sdof(20.0), sdof(30.0)
    lam = mmif(two_by_three(h1, h2), "receptance")
    ref = np.sort([h1.real ** 2 / np.abs(h1) ** 2, h2.real ** 2 / np.abs(h2) ** 2], axis=0)
    np.testing.assert_allclose(lam, ref, atol=1e-9)
    i20, i30 = at(20.0), at(30.0)
    # separate modes: one eigenvalue dips at each, the other stays up
    assert lam[0, i20] < 1e-6 and lam[1, i20] > 0.9
    assert lam[0, i30] < 1e-6 and lam[1, i30] > 0.9
    # a repeated root: both dip at 20 Hz
    rep = mmif(two_by_three(sdof(20.0), sdof(20.0)), "receptance")
    assert rep[0, i20] < 1e-6 and rep[1, i20] < 1e-6
    # more inputs than outputs: the transpose (reciprocity) gives the same
    np.testing.assert_allclose(mmif(np.swapaxes(two_by_three(h1, h2), 0, 1), "receptance"),
                               lam, atol=1e-9)


def test_mmif_zero_lines_and_bad_form():
    H = np.zeros((3, 2, 3), complex)
    H[..., 1] = two_by_three(sdof(20.0), sdof(30.0))[..., 100]
    lam = mmif(H)
    assert np.isnan(lam[:, 0]).all() and np.isfinite(lam[:, 1]).all()
    assert np.isnan(mmif(np.zeros((3, 2, 2)))).all()
    with pytest.raises(InputError, match="`quantity` must be accelerance, receptance or "
                                         "mobility, got 'inertance'"):
        mmif(H, "inertance")


def test_ripple_on_a_flank_is_not_a_peak():
    # σ2 = |h(22)| with a ±0.4 dB ripple (0.05 Hz period): local maxima inside the 20 Hz
    # half-power band, none 3 dB above its bases (rule 2 asks σ1's prominence of σ2's peaks)
    h2 = sdof(22.0) * (1 + 0.05 * np.sin(2 * np.pi * F / 0.05))
    H = two_by_three(sdof(20.0), h2)
    s2 = cmif_curves(H)[1]
    band = np.flatnonzero(np.abs(F - 20.0) < 0.3)
    inner = s2[band]
    assert np.any((inner[1:-1] > inner[:-2]) & (inner[1:-1] >= inner[2:]))  # wiggles there
    for prominence, n in ((3.0, 1), (0.1, 2)):
        p = cmif_peak_counts(F, H, prominence_db=prominence)
        assert p.frequency_hz[0] == pytest.approx(20.0, abs=0.01) and p.count[0] == n
