"""Extra-insensitive shapers (EI, 2-hump EI, 3-hump EI) for a damped mode, by solving their
defining conditions (Singhose, Seering & Singer 1994; Singhose et al. 1997).

An EI-type shaper of ``n`` impulses trades the zero of a ZV-Dⁿ shaper at the design frequency for
a band where the residual vibration ``V`` (docs/references.md §4) stays at or below the tolerable
level ``V_tol``. Its curve ``V(f)`` around the design frequency f is fixed by:

- ``ei`` (3 impulses): a hump ``V = V_tol`` (a maximum, ``dV/df = 0``) at f, and one zero on
  each side;
- ``2hei`` (4 impulses): a zero at f, on each side a hump ``V = V_tol`` and then a zero;
- ``3hei`` (5 impulses): a hump ``V = V_tol`` at f, on each side a zero, a hump, a zero;

plus ``ΣA = 1``. Unknowns are the amplitudes, the times and the frequencies of the side zeros and
humps; the equations are as many, and :func:`ei_family` solves them with a Newton-type solver
(``scipy.optimize.fsolve``), continued in ζ from the exact undamped solution. So ``V ≤ V_tol``
holds between the outer zeros at every damping the design accepts (the damped curve fits of
Singhose — those Klipper uses — are approximations of these solutions that drift from
``V_tol`` as ζ grows). Beyond :data:`EI_MAX_DAMPING` the design is refused.

Frequencies are ratios ``r = f/f_design`` inside; times are in periods ``1/f_design``.
"""
from __future__ import annotations

import math

import numpy as np

from modaltool.errors import InputError

__all__ = ["EI_TYPES", "EI_MAX_DAMPING", "ei_family", "ei_undamped"]

EI_TYPES = ("ei", "2hei", "3hei")

#: largest damping ratio each EI-type design accepts: up to here the solved shaper has positive
#: impulses and keeps V ≤ V_tol between its outer zeros for every V_tol ≤ 5 % (the tests check
#: the range); a larger V_tol reaches less damping and is refused (FitError) where it fails
EI_MAX_DAMPING = {"ei": 0.5, "2hei": 0.3, "3hei": 0.2}

# structure of V(f): what sits at the design frequency, and outward on each side
_CENTRE = {"ei": "hump", "2hei": "zero", "3hei": "hump"}
_SIDE = {"ei": ("zero",), "2hei": ("hump", "zero"), "3hei": ("zero", "hump", "zero")}


def ei_undamped(type: str, vtol: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact undamped EI-type shaper (amplitudes, times in periods of the design mode).

    EI ``[(1+V)/4, (1−V)/2, (1+V)/4]`` at ``[0, ½, 1]``; 2-hump and 3-hump EI from Singhose et
    al. 1997 on the half-period grid.
    """
    V = float(vtol)
    if type == "ei":
        A = np.array([(1 + V) / 4, (1 - V) / 2, (1 + V) / 4])
    elif type == "2hei":
        V2 = V * V
        X = (V2 * (math.sqrt(1 - V2) + 1)) ** (1 / 3)
        a1 = (3 * X * X + 2 * X + 3 * V2) / (16 * X)
        A = np.array([a1, 0.5 - a1, 0.5 - a1, a1])
    elif type == "3hei":
        a1 = 0.0625 * (1 + 3 * V + 2 * math.sqrt(2 * (V + 1) * V))
        a2 = 0.25 * (1 - V)
        A = np.array([a1, a2, 0.5 * (1 + V) - 2 * a1, a2, a1])
    else:
        raise InputError(f"EI type must be one of {', '.join(EI_TYPES)}, got {type!r}")
    return A / A.sum(), 0.5 * np.arange(A.size)


def _q(A, t, r, z):
    """Complex residual sum ``Q`` (|Q| = V for ΣA = 1) and dQ/dr at ratios ``r`` (design f = 1)."""
    r = np.atleast_1d(np.asarray(r, float))[:, None]
    w = 2 * np.pi * r
    d = math.sqrt(1 - z * z)
    u = t - t[-1]
    e = A * np.exp(z * w * u + 1j * w * d * t)
    return e.sum(axis=1), (e * 2 * np.pi * (z * u + 1j * d * t)).sum(axis=1)


def _equations(x, n, type, z, vtol):
    A = x[:n]
    t = np.concatenate([[0.0], x[n:2 * n - 1]])
    rest = x[2 * n - 1:]
    kinds = list(_SIDE[type]) * 2  # low side then high side
    out = [A.sum() - 1.0]
    pts = [(1.0, _CENTRE[type])] + list(zip(rest, kinds, strict=True))
    Q, dQ = _q(A, t, [p[0] for p in pts], z)
    for (_, kind), q, dq in zip(pts, Q, dQ, strict=True):
        if kind == "zero":
            out += [q.real, q.imag]
        else:  # V = vtol and dV²/dr = 0
            out += [abs(q) - vtol, (np.conj(q) * dq).real]
    return np.array(out)


def _features(A, t, z, type):
    """Frequency ratios of the side zeros and humps of (A, t), from a grid: low side outward,
    then high side outward."""
    r = np.linspace(0.2, 1.8, 16001)
    V = np.abs(_q(A, t, r, z)[0])
    mins = [i for i in range(1, r.size - 1) if V[i] <= V[i - 1] and V[i] < V[i + 1]]
    maxs = [i for i in range(1, r.size - 1) if V[i] >= V[i - 1] and V[i] > V[i + 1]]
    out = []
    for side in (-1, 1):
        picked: list = []
        for kind in _SIDE[type]:
            pool = mins if kind == "zero" else maxs
            last = picked[-1] if picked else 1.0
            cand = [r[i] for i in pool if side * (r[i] - last) > 1e-3]
            if not cand:
                return None
            picked.append(min(cand, key=lambda c: abs(c - last)))
        out += picked
    return np.array(out)


def _valid(A, t, z, type, vtol, rest) -> bool:
    if np.any(A <= 0) or np.any(np.diff(t) <= 0):
        return False
    lo, hi = min(rest), max(rest)
    r = np.linspace(lo, hi, 4001)
    return float(np.abs(_q(A, t, r, z)[0]).max()) <= vtol * (1 + 1e-8)


def _solve(type, z, vtol, x0):
    from scipy.optimize import fsolve

    n = {"ei": 3, "2hei": 4, "3hei": 5}[type]
    x, info, ok, _ = fsolve(_equations, x0, args=(n, type, z, vtol), full_output=True,
                            xtol=1e-13)
    good = np.max(np.abs(_equations(x, n, type, z, vtol))) < 1e-11
    return x, good


def ei_family(type: str, damping_ratio: float, vtol: float = 0.05
              ) -> tuple[np.ndarray, np.ndarray]:
    """EI, 2-hump or 3-hump EI shaper of a damped mode, in units of the design period.

    Parameters
    ----------
    type : {"ei", "2hei", "3hei"}
    damping_ratio : float
        Damping ratio ζ of the mode, ``0 ≤ ζ ≤ EI_MAX_DAMPING[type]``.
    vtol : float
        Tolerable residual vibration V_tol, 0.001 ≤ V_tol ≤ 0.25.

    Returns
    -------
    amplitudes : ndarray, sum 1, all > 0
    times : ndarray
        Impulse times in periods of the design mode (multiply by ``1/f``, s), from 0.

    Raises
    ------
    InputError
        For ζ above :data:`EI_MAX_DAMPING` (the conditions have no positive solution that keeps
        V ≤ V_tol far beyond it), or V_tol out of range.
    """
    if type not in EI_TYPES:
        raise InputError(f"EI type must be one of {', '.join(EI_TYPES)}, got {type!r}")
    z = float(damping_ratio)
    zmax = EI_MAX_DAMPING[type]
    if not (math.isfinite(z) and 0 <= z <= zmax):
        raise InputError(f"{type} shapers hold V ≤ V_tol for damping ratios up to {zmax:g}, "
                         f"got ζ {z:g}", hint="use zv, zvd or mzv (exact at any damping) or si")
    V = float(vtol)
    if not 0.001 <= V <= 0.25:
        raise InputError(f"`vtol` of an {type} shaper must be in [0.001, 0.25], got {vtol!r}")
    n = {"ei": 3, "2hei": 4, "3hei": 5}[type]
    A, t = ei_undamped(type, V)
    x = np.concatenate([A, t[1:], _features(A, t, 0.0, type)])
    steps = max(1, int(math.ceil(z / 0.02)))
    for zi in np.linspace(0.0, z, steps + 1)[1:]:
        x, good = _solve(type, float(zi), V, x)
        if not good:
            break
    A, t = x[:n], np.concatenate([[0.0], x[n:2 * n - 1]])
    if not (good and _valid(A, t, z, type, V, x[2 * n - 1:])):
        from modaltool.errors import FitError

        raise FitError(f"no {type} shaper with positive impulses for ζ {z:g}, V_tol {V:g}",
                       hint="use zv, zvd or mzv, or si")
    return A / A.sum(), t
