"""Poly-reference least-squares complex frequency-domain estimator (pLSCF, "PolyMAX" proper).

Right matrix-fraction model in the z-domain (Guillaume et al. 2003; Peeters et al. 2004;
docs/references.md §3) of the FRFs ``H_o(ω)`` of every output ``o`` to the ``n_i`` references
(a row of ``n_i`` FRFs):

``H_o(ω) ≈ B_o(z) A(z)⁻¹``, ``z = exp(jωΔt)``, ``B_o(z) = Σ_k z^k β_ok`` (1 × n_i rows),
``A(z) = Σ_k z^k α_k`` (n_i × n_i matrices), real coefficients, ``α_n = I`` (monic),

with Δt = 1/(2 f_max) of the band. The linearised error ``B_o − H_o A`` is least-squares in
β and α; the numerators are eliminated exactly as in the common-denominator form
(:mod:`.lscf`): with ``Γ = [1, z, …, z^n]``, ``R = Re ΣΓᴴΓ``, ``S_o = −Re ΣΓᴴ(Γ⊗H_o)``,
``T_o = Re Σ(Γ⊗H_o)ᴴ(Γ⊗H_o)``, the reduced normal matrix is ``M = Σ_o (T_o − S_oᵀR⁻¹S_o)`` of
size ``(n+1)n_i``. Every block is Toeplitz in z^(l−k): ``R`` from ``Re Σ z^d``, ``S_o`` from
``−Re Σ H_oi z^d``, ``ΣT_o`` from ``Re Σ z^d Σ_o H_oi* H_oj`` — so the cost is outputs × n_i ×
lines × order for the sums plus outputs × (order·n_i)² for the reduction, and every lower order
takes the leading blocks of the highest (one Cholesky factor of R for all of them).

The poles are the eigenvalues ``z_r`` of the block companion matrix ``C`` of
``P(z) = Σ α_kᵀ z^k``; its right eigenvectors begin with the **participation vectors** ``l_r``
(``l_rᵀ A(z_r) = 0``) and its left ones (the rows of ``V⁻¹``) end with ``y_r`` (``A(z_r) y_r =
0``), paired so that ``A(z)⁻¹ = Σ_r y_r l_rᵀ/(z − z_r)`` (``P(z)⁻¹ = E₁ᵀ(zI − C)⁻¹E_n``, the
last block row of ``zI − C`` holding ``P``). The residue of output ``o`` is ``ψ_or l_rᵀ`` with
``ψ_or = B_o(z_r) y_r``, divided by ``Δt z_r`` in the s-domain: a rank-one residue matrix, one
shape and one participation vector per pole. Two modes at one frequency (a repeated root) are
two poles with their own participation vectors, which a common scalar denominator cannot give.

With ``n_i = 1`` the model is the common-denominator one of :func:`.lscf.lscf`, and so are its
poles (a test checks it).
"""
from __future__ import annotations

import numpy as np

from modaltool.errors import InputError
from modaltool.fitting.lscf import PolesAtOrder, _toeplitz_block
from modaltool.progress import each

__all__ = ["plscf", "PolesAtOrder"]


def _check(f, Y, orders):
    if not orders or min(orders) < 1:
        raise InputError("pLSCF orders must be integers ≥ 1")
    if f.ndim != 1 or f.size < 4 or Y.ndim != 3 or Y.shape[-1] != f.size:
        raise InputError("pLSCF needs at least 4 lines and H of shape (n_out, n_ref, n_f)")
    if np.any(f <= 0) or np.any(np.diff(f) <= 0):
        raise InputError("pLSCF frequencies must be positive and increasing")
    if Y.shape[1] < 1 or Y.shape[0] < 1:
        raise InputError("pLSCF needs at least one output and one reference")


def plscf(frequency_hz, H, orders, *, output_weights=None) -> list:
    """Poly-reference pLSCF poles, participation vectors and residues over model orders.

    Parameters
    ----------
    frequency_hz : array_like, shape (n_f,)
        Lines of the band, Hz, increasing, positive.
    H : array_like, complex, shape (n_out, n_ref, n_f)
        FRFs of every output to every reference (any form; accelerance as measured is best).
    orders : sequence of int
        Matrix-polynomial orders n (each ≥ 1); order n has ``n·n_ref`` poles.
    output_weights : array_like, shape (n_out,), optional
        Extra weight per output on top of the unit-RMS scaling (principal components pass
        their singular values).

    Returns
    -------
    list of PolesAtOrder
        One per order, in the order given: ``poles`` (rad/s, Im > 0), ``shapes`` (residues,
        shape (k, n_out·n_ref), output-major, in the form of the data) and ``participation``
        (k, n_ref), unit norm.

    Examples
    --------
    >>> import numpy as np
    >>> f = np.linspace(1, 50, 400); s = 2j * np.pi * f
    >>> lam = -0.02 * 2 * np.pi * 20 + 2j * np.pi * 20
    >>> psi = np.array([1.0, 0.5, -0.3]); l = np.array([1.0, 0.8])
    >>> R = np.outer(psi, l)[..., None]
    >>> H = R / (s - lam) + R.conj() / (s - lam.conjugate())
    >>> po = plscf(f, H, [6])[0]
    >>> r = np.argmin(np.abs(po.poles - lam))
    >>> bool(abs(po.poles[r] - lam) < 1e-3 * abs(lam))
    True
    >>> np.round(np.abs(po.participation[r] / po.participation[r][0]), 3)  # l, up to scale
    array([1. , 0.8])
    """
    f = np.asarray(frequency_hz, float)
    Y = np.asarray(H, complex)
    orders = [int(n) for n in orders]
    _check(f, Y, orders)
    n_o, n_i, _ = Y.shape
    nmax = max(orders)
    dt = 1.0 / (2.0 * f[-1])
    w = 2 * np.pi * f
    # unit RMS per reference column, then per output row (the residues are scaled back)
    c_in = np.sqrt(np.mean(np.abs(Y) ** 2, axis=(0, 2)))
    c_in[c_in == 0] = 1.0
    Y1 = Y / c_in[None, :, None]
    c_out = np.sqrt(np.mean(np.abs(Y1) ** 2, axis=(1, 2)))
    c_out[c_out == 0] = 1.0
    if output_weights is not None:
        c_out = c_out / np.asarray(output_weights, float)
    Ys = Y1 / c_out[:, None, None]
    d = np.arange(-nmax, nmax + 1)
    E = np.exp(1j * np.outer(w * dt, d))  # (n_f, 2N+1): z^d
    r = E.sum(axis=0).real
    s = -(Ys @ E).real  # (n_o, n_i, 2N+1)
    t = (np.einsum("oif,ojf->ijf", Ys.conj(), Ys) @ E).real  # (n_i, n_i, 2N+1)
    reduced = _reduced(r, s, t, nmax)
    out = []
    for n in each(orders, "fit: model orders"):
        M, numerators = reduced(n)
        theta = _monic_matrix(M, n, n_i)  # ((n+1)·n_i, n_i)
        lam, zr, lvec, yvec = _companion_poles(theta, n, n_i, dt)
        beta = numerators(theta)  # (n_o, n+1, n_i)
        shapes = _residues(beta, zr, lvec, yvec, n, dt)
        shapes = shapes * c_out[None, :, None] * c_in[None, None, :]
        part = lvec * c_in[None, :]
        norm = np.linalg.norm(part, axis=1)
        norm[norm == 0] = 1.0
        out.append(PolesAtOrder(n, lam, np.nan_to_num(shapes.reshape(lam.size, n_o * n_i)),
                                part / norm[:, None]))
    return out


def _reduced(r, s, t, nmax):
    """``n ↦ (M_n, θ ↦ β)``: the reduced normal matrix of matrix order n and the map from the
    denominator coefficients θ = [α_0; …; α_n] to the numerators β_o = −R⁻¹S_oθ.

    The blocks of order n are the leading blocks of the highest order's (Toeplitz), and so are
    the Cholesky factor of R, its inverse and W_o = L⁻¹S_o; each order adds the rows of W it
    gains to the Gram matrix Σ_o W_oᵀW_o (as :func:`.lscf._reduced_normal_matrices`)."""
    n_o, n_i, _ = s.shape
    m_all = nmax + 1
    R = _toeplitz_block(r, nmax)
    Sk = _toeplitz_block(s, nmax)  # (n_o, n_i, k, l)
    S = Sk.transpose(0, 2, 3, 1).reshape(n_o, m_all, m_all * n_i)  # column l·n_i + i
    T = _toeplitz_block(t, nmax).transpose(2, 0, 3, 1).reshape(m_all * n_i, m_all * n_i)
    reg = np.eye(m_all) * (1e-13 * np.trace(R) / m_all)
    try:
        L = np.linalg.cholesky(R + reg)
    except np.linalg.LinAlgError:
        L = None
    if L is None:  # R not numerically positive definite: least squares per order
        def reduced_ls(n):
            m, k = n + 1, (n + 1) * n_i
            Sn = S[:, :m, :k]
            RiS = np.stack([np.linalg.lstsq(R[:m, :m], So, rcond=None)[0] for So in Sn])
            M = T[:k, :k] - np.einsum("okp,okq->pq", Sn, RiS)
            return M, lambda theta: -RiS @ theta
        return reduced_ls
    Linv = np.linalg.inv(L)
    W = Linv[None] @ S  # (n_o, k, (N+1)·n_i)
    gram: dict = {"rows": 0, "G": np.zeros((m_all * n_i, m_all * n_i))}

    def reduced(n):
        m, k = n + 1, (n + 1) * n_i
        if gram["rows"] > m:
            gram.update(rows=0, G=np.zeros_like(gram["G"]))
        if gram["rows"] < m:
            Wk = W[:, gram["rows"]:m, :].reshape(-1, m_all * n_i)
            gram["G"] = gram["G"] + Wk.T @ Wk
            gram["rows"] = m
        M = T[:k, :k] - gram["G"][:k, :k]
        Wn = W[:, :m, :k]
        Li = Linv[:m, :m]
        return M, lambda theta: -np.einsum("jk,ojr->okr", Li, Wn @ theta)

    return reduced


def _monic_matrix(M: np.ndarray, n: int, n_i: int) -> np.ndarray:
    """θ = [α_0; …; α_{n−1}; I] minimising ``trace θᵀMθ`` with the last block fixed at I:
    ``M[:nn, :nn] θ_r = −M[:nn, nn:]``; least squares when that block is singular."""
    M = 0.5 * (M + M.T)
    nn = n * n_i
    try:
        th = np.linalg.solve(M[:nn, :nn], -M[:nn, nn:])
    except np.linalg.LinAlgError:
        th = np.linalg.lstsq(M[:nn, :nn], -M[:nn, nn:], rcond=None)[0]
    return np.vstack([th, np.eye(n_i)])


def _companion_poles(theta, n, n_i, dt):
    """Poles (rad/s, Im > 0, by frequency), their z, and the first block of each right and the
    last block of each left eigenvector (``V⁻¹``) of the block companion matrix of
    ``P(z) = Σ α_kᵀ z^k``: ``P(z)⁻¹ = E₁ᵀ(zI − C)⁻¹E_n = Σ_r l_r y_rᵀ/(z − z_r)``, so
    ``A(z)⁻¹ = Σ_r y_r l_rᵀ/(z − z_r)`` — paired exactly, also for two poles at one place."""
    nn = n * n_i
    C = np.zeros((nn, nn))
    if n > 1:
        C[:nn - n_i, n_i:] = np.eye(nn - n_i)
    for k in range(n):
        C[nn - n_i:, k * n_i:(k + 1) * n_i] = -theta[k * n_i:(k + 1) * n_i].T
    zr, V = np.linalg.eig(C)
    try:
        Vinv = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        Vinv = np.linalg.pinv(V)
    ok = np.abs(zr) > 0
    lam = np.full(zr.shape, complex(np.nan))
    lam[ok] = np.log(zr[ok].astype(complex)) / dt
    keep = ok & (lam.imag > 0)
    idx = np.flatnonzero(keep)[np.argsort(lam.imag[keep])]
    return lam[idx], zr[idx], V[:n_i, idx].T, Vinv[idx, nn - n_i:]


def _residues(beta, zr, lvec, yvec, n, dt):
    """Residues ``B_o(z_r) y_r l_rᵀ/(Δt z_r)`` (s-domain, scaled data) of every output at
    every pole, shape (n_p, n_o, n_i)."""
    n_i = lvec.shape[1] if lvec.ndim == 2 else beta.shape[2]
    if zr.size == 0:
        return np.zeros((0, beta.shape[0], n_i), complex)
    k = np.arange(n + 1)
    Zp = zr[:, None] ** k[None, :]  # (n_p, n+1)
    B = np.einsum("okj,pk->poj", beta, Zp)  # (n_p, n_o, n_i): B_o(z_r)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        psi = np.einsum("poj,pj->po", B, yvec) / (dt * zr)[:, None]
        res = np.nan_to_num(psi)[:, :, None] * lvec[:, None, :]
    return np.nan_to_num(res)
