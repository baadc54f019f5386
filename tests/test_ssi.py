"""SSI-cov (output-only poles, issue 25): the correlation estimate, the realisation against the exact
correlations of a known state-space system, a simulated ambient response of a known modal model
through the stabilisation diagram and the clustering, and every error path."""
from __future__ import annotations

import math

import numpy as np
import pytest

from modaltool.errors import DataQualityWarning, InputError
from modaltool.fitting.era import hankel_rows
from modaltool.fitting.ssi import (MAX_TOEPLITZ_ROWS, MIN_RECORD_LAGS, output_correlations,
                                   ssi_block_rows, ssi_cov, ssi_from_correlations)
from modaltool.fitting.stabilisation import cluster_poles, mac_rows, stabilisation_diagram
from modaltool.model.modal import modal_from_pole


def pole(f, z):
    """Continuous pole λ = −ζω + jω√(1−ζ²), rad/s."""
    w = 2 * math.pi * f
    return complex(-z * w, w * math.sqrt(1 - z * z))


def direct(y, refs, max_lag):
    """Unbiased correlations by the defining sum, R_k = Σ_t y(t+k) y_ref(t)ᵀ / (n−k)."""
    n = y.shape[1]
    return np.array([y[:, k:] @ y[refs, :n - k].T / (n - k) for k in range(max_lag + 1)])


# ---- output correlations ------------------------------------------------------------------------

def test_correlations_hand_worked():
    y = np.array([[1.0, 2.0, 3.0], [0.0, 1.0, -1.0]])
    R = output_correlations(y, 10.0, refs=[1], max_lag=2)
    assert R.shape == (3, 2, 1)
    # channel 0 against 1: k=0 (0+2−3)/3, k=1 (2·0 + 3·1)/2, k=2 (3·0)/1
    assert R[:, 0, 0] == pytest.approx([-1 / 3, 1.5, 0.0], abs=1e-14)
    # channel 1 with itself: (0+1+1)/3, (1·0 + (−1)·1)/2, (−1·0)/1
    assert R[:, 1, 0] == pytest.approx([2 / 3, -0.5, 0.0], abs=1e-14)


@pytest.mark.parametrize("n, max_lag", [(5000, 40), (20000, 50), (20000, 9000)])
def test_correlations_are_the_linear_unbiased_sum(n, max_lag):
    """Several FFT blocks (n > 8192), and a lag longer than a block: the defining sum to 1e-12."""
    rng = np.random.default_rng(n + max_lag)
    y = rng.standard_normal((3, n)) + np.array([[0.5], [0.0], [-2.0]])
    refs = [2, 0]
    R = output_correlations(y, 100.0, refs=refs, max_lag=max_lag)
    lags = np.r_[0:5, max_lag - 3:max_lag + 1]
    want = direct(y, refs, max_lag)[lags] if max_lag < 100 else np.array(
        [y[:, k:] @ y[refs, :n - k].T / (n - k) for k in lags])
    assert R.shape == (max_lag + 1, 3, 2)
    scale = np.abs(want).max()
    assert np.abs(R[lags] - want).max() < 1e-12 * scale


def test_correlations_demeaned():
    rng = np.random.default_rng(5)
    y = rng.standard_normal((2, 10000)) + np.array([[3.0], [-1.0]])
    R = output_correlations(y, 50.0, max_lag=20, demean=True)
    yc = y - y.mean(axis=1, keepdims=True)
    assert np.abs(R - direct(yc, [0, 1], 20)).max() < 1e-12


def test_correlations_default_refs_and_one_channel():
    y = np.sin(np.arange(64) * 0.3)
    R = output_correlations(y, 1.0, max_lag=5)
    assert R.shape == (6, 1, 1)
    assert R[:, 0, 0] == pytest.approx(direct(y[None, :], [0], 5)[:, 0, 0], abs=1e-13)


# ---- block rows ----------------------------------------------------------------------------------

def test_block_rows_rule():
    # ⌈1000/5⌉ = 200 against hankel_rows(4, 60) = 31, under the cap 4000 // 16 = 250
    assert hankel_rows(4, 60) == 31
    assert ssi_block_rows(1000.0, 16, 4, 60, f_min_hz=5.0) == (200, False)
    # no f_min: what the order needs, 2·40/2 + 1 = 41
    assert ssi_block_rows(100.0, 5, 2, 40) == (41, False)
    # ⌈100/3⌉ = 34 < 41
    assert ssi_block_rows(100.0, 5, 2, 40, f_min_hz=3.0) == (41, False)
    assert ssi_block_rows(100.0, 5, 2, 40, f_min_hz=1.5) == (67, False)
    # 40 channels: at most 4000 // 40 = 100 block rows
    assert ssi_block_rows(1000.0, 40, 4, 60, f_min_hz=5.0) == (MAX_TOEPLITZ_ROWS // 40, True)


# ---- (a) exact correlations of a known state-space system -------------------------------------------

FS_A = 100.0
MODES_A = [(5.0, 0.02), (12.0, 0.01), (20.0, 0.03)]


def exact_system():
    """Discrete ``x_{t+1} = A x_t + w``, ``y = C x + v``: A block-diagonal ``[[a, b], [−b, a]]``
    with ``a + jb = exp(λ/fs)``, whose eigenvector ``[1, j]`` makes the shape of mode r
    ``C[:, 2r] + j C[:, 2r+1]``; Σ from the Lyapunov equation Σ = AΣAᵀ + Q; R_0 = CΣCᵀ + R_v,
    R_k = C A^k Σ Cᵀ = C A^{k−1} G with G = AΣCᵀ (k ≥ 1)."""
    from scipy.linalg import solve_discrete_lyapunov

    rng = np.random.default_rng(7)
    lam = np.array([pole(f, z) for f, z in MODES_A])
    mu = np.exp(lam / FS_A)
    A = np.zeros((6, 6))
    for r, m in enumerate(mu):
        A[2 * r:2 * r + 2, 2 * r:2 * r + 2] = [[m.real, m.imag], [-m.imag, m.real]]
    C = rng.standard_normal((4, 6))
    Mq = rng.standard_normal((6, 6))
    Q = Mq @ Mq.T + 0.1 * np.eye(6)
    Sigma = solve_discrete_lyapunov(A, Q)
    shapes = np.array([C[:, 2 * r] + 1j * C[:, 2 * r + 1] for r in range(3)])
    return lam, shapes, A, C, Sigma


def exact_correlations(A, C, Sigma, refs, n_lag):
    R = [C @ Sigma @ C[refs].T + 0.3 * np.eye(4)[:, refs]]
    Ak = np.eye(A.shape[0])
    for _ in range(1, n_lag):
        Ak = Ak @ A
        R.append(C @ Ak @ Sigma @ C[refs].T)
    return np.array(R)


@pytest.mark.parametrize("refs", [[0, 1, 2, 3], [0, 2], [3]])
def test_exact_correlations_give_the_exact_poles_and_shapes(refs):
    lam, shapes, A, C, Sigma = exact_system()
    R = exact_correlations(A, C, Sigma, refs, 41)
    per = ssi_from_correlations(R, FS_A, [6], block_rows=20)
    (po,) = per
    assert po.order == 6 and po.participation is None
    assert po.poles.size == 3 and po.shapes.shape == (3, 4)
    assert np.abs(po.poles - lam).max() < 1e-8 * np.abs(lam).min()
    for r in range(3):
        assert mac_rows(po.shapes[r], shapes[r]) > 1 - 1e-8
    # sorted by frequency; the default block rows (n_lag // 2 = 20) are the same
    assert np.all(np.diff(po.poles.imag) > 0)
    again = ssi_from_correlations(R, FS_A, [6])[0].poles
    assert np.abs(again - po.poles).max() < 1e-9 * np.abs(lam).min()
    # above the true order the extra states fit round-off; the true poles stay
    for over in ssi_from_correlations(R, FS_A, [8, 12], block_rows=20):
        assert max(np.abs(over.poles - p).min() / abs(p) for p in lam) < 1e-8


def test_orders_in_the_order_given_and_lower_order_is_a_subset():
    lam, _, A, C, Sigma = exact_system()
    R = exact_correlations(A, C, Sigma, [0, 1], 41)
    per = ssi_from_correlations(R, FS_A, [6, 2, 4], block_rows=20)
    assert [p.order for p in per] == [6, 2, 4]
    gen = ssi_from_correlations(R, FS_A, (n for n in (6, 2)), block_rows=20)
    assert [p.order for p in gen] == [6, 2]
    # fewer states than modes: fewer poles (at most n/2 with Im > 0), still shapes over 4 channels
    assert per[1].poles.size <= 1 and per[1].shapes.shape == (per[1].poles.size, 4)
    assert per[2].poles.size <= 2


# ---- (b) a simulated ambient response of a known modal model ------------------------------------

FS_B = 100.0
MODES_B = [(6.0, 0.015), (11.0, 0.02), (17.5, 0.01)]
PHI_B = np.array([[1.0, 0.8, 0.3, -0.4, -1.0],
                  [0.6, -0.2, -1.0, -0.3, 0.7],
                  [0.4, -0.9, 0.5, 0.9, -0.6]])


def ambient(n=60000, seed=11, noise=0.05):
    """Exact modal-coordinate recursion ``q_{t+1} = μ q_t + e_t`` (μ = exp(λ/fs), e complex white):
    ``Re q`` is the output of the real 2-state system with poles μ, μ̄ driven by white noise, so
    ``y = Σ_r φ_r Re q_r`` (plus white sensor noise, ``noise`` of each channel's RMS) has exactly
    the poles λ_r and the real shapes φ_r."""
    from scipy.signal import lfilter

    rng = np.random.default_rng(seed)
    y = np.zeros((PHI_B.shape[1], n))
    for (f, z), phi in zip(MODES_B, PHI_B, strict=True):
        mu = np.exp(pole(f, z) / FS_B)
        e = rng.standard_normal(n) + 1j * rng.standard_normal(n)
        q = lfilter([1.0], [1.0, -mu], e)
        y += np.outer(phi, q.real / np.std(q.real))
    y += noise * y.std(axis=1, keepdims=True) * rng.standard_normal(y.shape)
    return y


@pytest.fixture(scope="module")
def ambient_poles():
    y = ambient()
    return ssi_cov(y, FS_B, list(range(2, 42, 2)), refs=[0, 2], f_min_hz=4.0)


def test_ambient_response_frequencies_and_damping(ambient_poles):
    po = {p.order: p for p in ambient_poles}[20]
    f, z = np.array([modal_from_pole(p) for p in po.poles]).T
    for (f0, z0), phi in zip(MODES_B, PHI_B, strict=True):
        j = int(np.argmin(np.abs(f - f0)))
        assert abs(f[j] - f0) / f0 < 0.005
        assert abs(z[j] - z0) / z0 < 0.3
        assert mac_rows(po.shapes[j], phi) > 0.99


def test_ambient_poles_cluster_at_the_true_modes(ambient_poles):
    diag = stabilisation_diagram(ambient_poles, (3.0, 30.0))
    clusters = cluster_poles(diag)
    assert len(clusters) == len(MODES_B)
    for c, (f0, z0) in zip(clusters, MODES_B, strict=True):
        assert abs(c.frequency_hz - f0) / f0 < 0.005
        assert abs(c.damping_ratio - z0) / z0 < 0.3


def test_ssi_cov_block_rows_given_and_mean_removed():
    """An offset on every channel changes nothing (the mean is removed); block rows given."""
    y = ambient(n=20000, seed=3, noise=0.0)
    a = ssi_cov(y, FS_B, [6], block_rows=30)[0].poles
    b = ssi_cov(y + 5.0, FS_B, [6], block_rows=30)[0].poles
    assert a.size == 3 and np.abs(a - b).max() < 1e-6 * np.abs(a).min()


def test_docstring_examples():
    import doctest

    from modaltool.fitting import ssi

    res = doctest.testmod(ssi)
    assert res.attempted >= 10 and res.failed == 0


# ---- (c) error paths ------------------------------------------------------------------------------

Y = np.random.default_rng(0).standard_normal((3, 4000))


@pytest.mark.parametrize("kwargs, match", [
    (dict(y=np.zeros((2, 3, 4))), "channels, samples"),
    (dict(y=np.zeros((2, 1))), "channels, samples"),
    (dict(y=np.where(np.arange(4000) == 7, np.nan, Y)), "NaN"),
    (dict(fs=0.0), "positive number of Hz"),
    (dict(fs="fast"), "sample rate must be a number"),
    (dict(refs=[3]), "distinct channel indices"),
    (dict(refs=[0, 0]), "distinct channel indices"),
    (dict(refs=[]), "non-empty list"),
    (dict(refs=[0.5]), "non-empty list"),
    (dict(max_lag=4000), "too short for lags up to 4000"),
    (dict(max_lag=-1), "integer ≥ 0"),
    (dict(max_lag=2.5), "integer ≥ 0"),
])
def test_correlation_errors(kwargs, match):
    args = dict(y=Y, fs=100.0, refs=None, max_lag=10) | kwargs
    with pytest.raises(InputError, match=match):
        output_correlations(args.pop("y"), args.pop("fs"), **args)


@pytest.mark.parametrize("kwargs, match", [
    (dict(orders=[3]), "even integers ≥ 2"),
    (dict(orders=[0]), "even integers ≥ 2"),
    (dict(orders=[]), "even integers ≥ 2"),
    (dict(orders=[4.5]), "even integers ≥ 2"),
    (dict(orders="ab"), "even integers ≥ 2"),
    (dict(orders=4), "even integers ≥ 2"),
    # min(10·3 singular values, 9·3 rows of the shift equation)
    (dict(orders=[28]), r"order 28 exceeds 27, the rank of the Toeplitz matrix of 10 block rows "
                        r"x 3 channels x 3 references"),
    (dict(orders=[22], refs=[1, 2]), "order 22 exceeds 20, the rank"),
    (dict(block_rows=1), "integer ≥ 2"),
    (dict(block_rows=3.0), "integer ≥ 2"),
    (dict(block_rows=300), r"too short for SSI-cov with 300 block rows: it needs 10 x 599"),
    (dict(f_min_hz=0.0), "between 0 and fs/2"),
    (dict(f_min_hz=60.0), "between 0 and fs/2"),
    (dict(f_min_hz="low"), "between 0 and fs/2"),
    (dict(y=np.zeros((2, 3, 4))), "channels, samples"),
    (dict(y=np.zeros(5)), r"record of 5 samples \(0.05 s\) is too short"),
    (dict(fs=-1.0), "positive number of Hz"),
    (dict(refs=[5]), "distinct channel indices"),
])
def test_ssi_cov_errors(kwargs, match):
    args = dict(y=Y, fs=100.0, orders=[2, 4], block_rows=10) | kwargs
    with pytest.raises(InputError, match=match):
        ssi_cov(args.pop("y"), args.pop("fs"), args.pop("orders"), **args)


def test_ssi_cov_too_short_for_the_f_min_rule():
    # f_min 1 Hz at 100 Hz: 100 block rows, lags to 199, so 1990 samples at least
    assert MIN_RECORD_LAGS * 199 == 1990
    with pytest.raises(InputError, match=r"record of 1989 samples \(19.9 s\) is too short"):
        ssi_cov(Y[:, :1989], 100.0, [2], f_min_hz=1.0)
    assert len(ssi_cov(Y[:, :1990], 100.0, [2], f_min_hz=1.0)) == 1


def test_ssi_cov_warns_when_the_row_cap_cuts_the_block_rows():
    y = np.random.default_rng(1).standard_normal((40, 3000))
    with pytest.warns(DataQualityWarning, match=r"100 block rows .* less than two periods of "
                                                r"5 Hz; decimate"):
        per = ssi_cov(y, 1000.0, [2], refs=[0], f_min_hz=5.0)
    assert len(per) == 1


@pytest.mark.parametrize("R, kwargs, match", [
    (np.zeros((3, 2, 2)), {}, r"lags ≥ 4"),
    (np.zeros((10, 2)), {}, r"lags ≥ 4"),
    (np.full((10, 2, 2), np.inf), {}, "NaN or infinite"),
    (np.ones((10, 2, 2)), dict(block_rows=6), "6 block rows need correlations up to lag 11, got 9"),
    (np.ones((10, 2, 2)), dict(block_rows=0), "integer ≥ 2"),
    (np.ones((10, 2, 2)), dict(fs=float("nan")), "positive number of Hz"),
    (np.ones((10, 2, 2)), dict(orders=[1]), "even integers ≥ 2"),
    (np.ones((10, 2, 2)), dict(orders=[10]), "order 10 exceeds 8, the rank"),
])
def test_from_correlations_errors(R, kwargs, match):
    args = dict(fs=100.0, orders=[2]) | kwargs
    with pytest.raises(InputError, match=match):
        ssi_from_correlations(R, args.pop("fs"), args.pop("orders"), **args)
