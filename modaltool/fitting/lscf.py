"""Poly-reference least-squares complex frequency-domain estimator (pLSCF, "PolyMAX").

Common-denominator z-domain model (Peeters et al. 2004; docs/references.md §3) of every FRF ``o``:

``H_o(ω) ≈ N_o(z)/D(z)``, ``z = exp(jωΔt)``, ``N_o(z) = Σ β_ok z^k``, ``D(z) = Σ α_k z^k``,

with Δt = 1/(2 f_max) of the band (the band's own sampling), real coefficients (the normal
equations are the real parts of the complex ones, so the fit honours ``H(−ω) = H(ω)*``) and
each FRF scaled to unit RMS. The numerators are eliminated: with ``R = Re ΩᴴΩ``,
``S_o = −Re Ωᴴ diag(H_o) Ω``, ``T_o = Re Ωᴴ diag(|H_o|²) Ω`` the reduced normal matrix is
``M = Σ_o (T_o − S_oᵀ R⁻¹ S_o)``, of size (n+1)², so the cost grows with outputs × order² ×
lines (the Toeplitz sums) plus outputs × order³ for the reduction — never (outputs × order)³.
All of R, S_o, T_o are Toeplitz in z^(l−k), so they are formed once for the highest order and
every lower order takes the leading block.
"""
from __future__ import annotations

import numpy as np

from modaltool.errors import InputError
from modaltool.progress import each

__all__ = ["lscf", "PolesAtOrder", "monic_solution"]


class PolesAtOrder:
    """Poles of one model order.

    Attributes
    ----------
    order : int
        Denominator order n.
    poles : ndarray, complex, shape (k,)
        Poles λ (rad/s) with Im λ > 0 (stable and unstable).
    shapes : ndarray, complex, shape (k, n_frf)
        Residue of each FRF at each pole (in the form of the data; for the MAC criterion).
    participation : ndarray, complex, shape (k, n_ref), or None
        Participation vector of each pole over the references (poly-reference estimators;
        None for a common-denominator fit).
    """

    __slots__ = ("order", "poles", "shapes", "participation")

    def __init__(self, order, poles, shapes, participation=None):
        self.order, self.poles, self.shapes = order, poles, shapes
        self.participation = participation


def monic_solution(M: np.ndarray, n: int) -> np.ndarray:
    """The coefficients ``[a_0 … a_{n-1}, 1]`` minimising ``xᵀ M x`` with the last one fixed
    at 1 (a monic denominator): ``M[:n, :n] a = −M[:n, n]``, ``M`` symmetrised first; least
    squares when that block is singular."""
    M = 0.5 * (M + M.T)
    try:
        a = np.linalg.solve(M[:n, :n], -M[:n, n])
    except np.linalg.LinAlgError:
        a = np.linalg.lstsq(M[:n, :n], -M[:n, n], rcond=None)[0]
    return np.append(a, 1.0)


def _toeplitz_block(v: np.ndarray, n: int) -> np.ndarray:
    """Matrix ``[v[l − k]]`` for k, l = 0..n, with ``v`` indexed from −N (centre at len//2)."""
    c = v.shape[-1] // 2
    idx = np.arange(n + 1)
    d = idx[None, :] - idx[:, None] + c
    return v[..., d]


def lscf(frequency_hz, H, orders, *, frf_weights=None) -> list:
    """pLSCF poles and residue estimates over a range of model orders.

    Parameters
    ----------
    frequency_hz : array_like, shape (n_f,)
        Lines of the band, Hz, increasing, positive.
    H : array_like, complex, shape (n_frf, n_f)
        FRFs (any form; accelerance as measured is best).
    orders : sequence of int
        Denominator orders to fit (each ≥ 2).
    frf_weights : array_like, shape (n_frf,), optional
        Extra weight per FRF on top of the unit-RMS scaling.

    Returns
    -------
    list of PolesAtOrder
        One per order, in the order given.
    """
    f = np.asarray(frequency_hz, float)
    Y = np.atleast_2d(np.asarray(H, complex))
    orders = [int(n) for n in orders]
    if not orders or min(orders) < 2:
        raise InputError("LSCF orders must be integers ≥ 2")
    if f.ndim != 1 or f.size < 4 or Y.shape[-1] != f.size:
        raise InputError("LSCF needs at least 4 lines and H of shape (n_frf, n_f)")
    if np.any(f <= 0) or np.any(np.diff(f) <= 0):
        raise InputError("LSCF frequencies must be positive and increasing")
    nmax = max(orders)
    dt = 1.0 / (2.0 * f[-1])
    w = 2 * np.pi * f
    scale = np.sqrt(np.mean(np.abs(Y) ** 2, axis=1))
    scale[scale == 0] = 1.0
    if frf_weights is not None:
        scale = scale / np.asarray(frf_weights, float)
    Ys = Y / scale[:, None]
    d = np.arange(-nmax, nmax + 1)
    E = np.exp(1j * np.outer(w * dt, d))  # (n_f, 2n+1): z^d
    r = E.sum(axis=0).real  # Σ z^d
    s = -(Ys @ E).real  # (n_frf, 2n+1): −Re Σ H z^d
    t = (np.abs(Ys) ** 2 @ E).real  # (n_frf, 2n+1)
    T_sum = t.sum(axis=0)
    reduced = _reduced_normal_matrices(r, s, T_sum, orders)
    out = []
    for n in each(orders, "fit: model orders"):
        M, residue_map = reduced(n)
        alpha = monic_solution(M, n)
        zr = np.roots(alpha[::-1])
        zr = zr[np.abs(zr) > 0]
        lam = np.log(zr.astype(complex)) / dt
        keep = lam.imag > 0
        lam, zr = lam[keep], zr[keep]
        order_idx = np.argsort(lam.imag)
        lam, zr = lam[order_idx], zr[order_idx]
        # numerators β_o = −R⁻¹ S_o α; residue of each FRF at each pole (s-domain)
        beta = residue_map(alpha)  # (n_frf, n+1)
        k = np.arange(n + 1)
        Zp = zr[:, None] ** k[None, :]  # (n_p, n+1)
        num = beta @ Zp.T  # (n_frf, n_p)
        dD = (alpha[1:] * k[1:]) @ (zr[:, None] ** (k[1:] - 1)[None, :]).T  # (n_p,)
        with np.errstate(divide="ignore", invalid="ignore"):
            shapes = (num / (dD * dt * zr)[None, :]) * scale[:, None]
        shapes = np.nan_to_num(shapes.T)
        out.append(PolesAtOrder(n, lam, shapes))
    return out


def _reduced_normal_matrices(r, s, T_sum, orders):
    """``n ↦ (M_n, α ↦ β)``: the reduced normal matrix ``M_n = T − Σ_o S_oᵀ R⁻¹ S_o`` of order n
    and the map from the denominator α to the numerators ``β_o = −R⁻¹ S_o α``.

    R, S_o and T are Toeplitz, so those of order n are the leading (n+1)² blocks of the highest
    order's. So is the Cholesky factor L of R (the diagonal, and so the regularisation
    ``1e-13·trace(R)/(n+1)``, is the same at every order), and so is its inverse, and, L⁻¹ being
    lower triangular, ``W_o = L⁻¹ S_o`` too. Hence ``M_n = T_n − Σ_o Σ_{k≤n} W_o[k, :n]ᵀ W_o[k, :n]``:
    one factorisation for all orders, and each order adds the rows of W it gains.
    """
    nmax = max(orders)
    R = _toeplitz_block(r, nmax)
    S = _toeplitz_block(s, nmax)  # (n_frf, n+1, n+1)
    T = _toeplitz_block(T_sum, nmax)
    try:
        L = np.linalg.cholesky(R + np.eye(nmax + 1) * (1e-13 * np.trace(R) / (nmax + 1)))
    except np.linalg.LinAlgError:
        return lambda n: _reduced_by_least_squares(r, s, T_sum, n)
    Linv = np.linalg.inv(L)  # lower triangular
    W = Linv[None] @ S  # (n_frf, k, i)
    gram: dict = {}

    def reduced(n):
        m = n + 1
        if not gram or gram["rows"] > m:
            gram.update(rows=0, G=np.zeros((nmax + 1, nmax + 1)))
        if gram["rows"] < m:  # add rows rows..m-1 of every W_o
            Wk = W[:, gram["rows"]:m, :].reshape(-1, nmax + 1)
            gram["G"] = gram["G"] + Wk.T @ Wk
            gram["rows"] = m
        M = T[:m, :m] - gram["G"][:m, :m]
        Wn = W[:, :m, :m]
        return M, lambda alpha: -(Wn @ alpha) @ Linv[:m, :m]

    return reduced


def _reduced_by_least_squares(r, s, T_sum, n):
    """The reduced normal matrix of order n and the numerator map when R is not numerically
    positive definite (least squares instead of the Cholesky factor)."""
    R = _toeplitz_block(r, n)
    S = _toeplitz_block(s, n)
    T = _toeplitz_block(T_sum, n)
    m = n + 1
    RiS = np.linalg.lstsq(R, S.transpose(1, 0, 2).reshape(m, -1), rcond=None)[0]
    RiS = RiS.reshape(m, S.shape[0], m).transpose(1, 0, 2)
    M = T - S.reshape(-1, m).T @ RiS.reshape(-1, m)
    return M, lambda alpha: -RiS @ alpha
