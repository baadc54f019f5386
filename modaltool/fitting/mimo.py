"""What several references say about one mode: participation, consistency, masses.

A mode's receptance residues over the outputs and inputs form a matrix of rank one,
``R = φ φ_refᵀ/(2jω_d)`` (docs/references.md §2): each reference sees the same shape, scaled by
its participation ``φ_ref``. The leading singular pair of the LSFD residue matrix gives both;
the shape seen from each reference alone (its column, or its row when the fixed sensors are the
references by reciprocity) should agree with the others — the MAC between them is the test of a
multi-reference fit (a wrong channel label, a reference that moved, a non-linear structure
spoil it); and each reference with a driving point gives the effective modal mass there,
``1/Re(2jω_d R_ee)``.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from modaltool.errors import DataQualityWarning
from modaltool.fitting.checks import second_cmif_peak
from modaltool.model.modal import channel_weights, mac, mpc, scale_mode

__all__ = ["reference_figures", "participation", "split_repeated", "MIN_PARTICIPATION",
           "RANK_TWO"]

#: a reference whose column of residues is below this fraction of the largest sees the mode
#: too weakly for its shape to be compared with the others'
MIN_PARTICIPATION = 0.25


def reference_figures(pole: complex, residues: np.ndarray, outputs, inputs, refs, *,
                      masses: bool = True) -> dict:
    """Participation, consistency between references and modal mass at each driving point.

    Parameters
    ----------
    pole : complex
        λ, rad/s.
    residues : ndarray, complex, shape (n_out, n_in)
        Receptance residues of the mode.
    outputs, inputs : sequence of Channel
    refs : References
        The references of the fit (:mod:`.references`); ``side`` "inputs" or "outputs".
    masses : bool
        False when the residues carry no force scale (output-only spectra): no masses.

    Returns
    -------
    dict
        ``participation`` (reference name → real participation, the largest 1, phase of the
        largest removed), ``reference_mac`` (the lowest MAC between the shapes seen from the
        references whose residues reach :data:`MIN_PARTICIPATION` of the largest reference's;
        absent with fewer than two of them) and ``modal_mass_per_reference_kg`` (name → kg at that reference's
        driving point, None where it has none or its residue has the wrong sign), and
        ``modal_mass_at``: the reference with the smallest of them, where the mode moves most
        and its shape is scaled (the mode's ``modal_mass_kg``).

    Examples
    --------
    >>> import numpy as np
    >>> from modaltool.model.capture import Channel
    >>> from modaltool.fitting.references import choose_references
    >>> outs = [Channel.from_name(n, "acceleration") for n in ("t:+X", "t:+Y", "t:+Z")]
    >>> ins = [Channel.from_name(n, "force") for n in ("t:+X", "t:+Y")]
    >>> lam = complex(-1.0, 2 * np.pi * 20); phi = np.array([0.5, 0.25, 0.1])
    >>> R = np.outer(phi, phi[:2]) / (2j * lam.imag)
    >>> d = reference_figures(lam, R, outs, ins, choose_references(outs, ins))
    >>> d["participation"], d["reference_mac"], d["modal_mass_per_reference_kg"]["t:+X"]
    ({'t:+X': 1.0, 't:+Y': 0.5}, 1.0, 4.0)
    """
    R = np.asarray(residues, complex)
    if refs.side == "outputs":  # the fixed sensors are the references: rows
        R = R.T
        dofs, ref_chans = inputs, [outputs[i] for i in refs.index]
    else:
        dofs, ref_chans = outputs, [inputs[i] for i in refs.index]
    cols = list(refs.index)
    Rr = R[:, cols]  # (n_dof, n_ref): the shape seen from each reference
    U, sv, Vh = np.linalg.svd(Rr, full_matrices=False)
    v = Vh[0].conj() * sv[0]
    big = int(np.argmax(np.abs(v)))
    v = v * np.exp(-1j * np.angle(v[big])) / abs(v[big]) if abs(v[big]) > 0 else v
    names = [c.name for c in ref_chans]
    out: dict = {"participation": {n: float(f"{x.real:.4g}") for n, x in zip(names, v,
                                                                              strict=True)}}
    norms = np.linalg.norm(Rr, axis=0)
    strong = [k for k in range(len(cols)) if norms[k] >= MIN_PARTICIPATION * norms.max()]
    if len(strong) >= 2:
        low = min(mac(Rr[:, a], Rr[:, b]) for i, a in enumerate(strong) for b in strong[i + 1:])
        out["reference_mac"] = float(f"{low:.4g}")
    if not masses:
        return out
    wd = float(pole.imag)
    R1 = sv[0] * np.outer(U[:, 0], Vh[0])
    per_ref: dict = {}
    for k, ch in enumerate(ref_chans):
        w = channel_weights(dofs, ch.point, ch.direction)
        m = None
        if w is not None:
            phi2 = 2j * wd * complex(w @ R1[:, k])
            if phi2.real > 0 and math.isfinite(phi2.real):
                m = float(f"{1.0 / phi2.real:.5g}")
        per_ref[ch.name] = m
    out["modal_mass_per_reference_kg"] = per_ref
    known = {n: m for n, m in per_ref.items() if m is not None}
    if known:  # the reference the mode's shape is scaled at (model.modal.scale_mode)
        out["modal_mass_at"] = min(known, key=known.__getitem__)
    return out


def participation(residues, dims, refs) -> np.ndarray:
    """A pole's participation over the references: the leading singular vector, on the
    references' side, of its residues as an (n_out, n_in) matrix.

    Parameters
    ----------
    residues : ndarray, complex, shape (n_out·n_in,)
        The pole's residues, output-major.
    dims : (int, int)
        ``(n_out, n_in)``.
    refs : References

    Returns
    -------
    ndarray, complex, shape (n_ref,)
        Unit norm.
    """
    R = np.asarray(residues).reshape(dims)
    R = (R.T if refs.side == "outputs" else R)[:, list(refs.index)]
    return np.linalg.svd(R, full_matrices=False)[2][0].conj()


#: a mode's residue matrix whose second singular value is at least this fraction of the first,
#: where the second CMIF curve peaks too, holds two modes at one frequency (a repeated root)
RANK_TWO = 0.1


def split_repeated(f, H, acc, modes, use_dp, refs, clusters) -> tuple:
    """Modes that are two at one frequency (a repeated root).

    The poly-reference estimate gives a repeated root as two poles at one place with two
    participation vectors, at most orders (its cluster's ``multiplicity`` 2); the two are one
    pole to the LSFD (which cannot tell them apart), whose residue matrix then has rank two:
    one mode has ``R = φ φ_refᵀ/(2jω_d)``, two add two such terms. When the estimate said so,
    ``σ₂/σ₁ ≥`` :data:`RANK_TWO` and the second CMIF curve peaks within the mode's
    half-power band (:func:`.checks.second_cmif_peak`: two references see two modes there),
    the mode becomes two with the same pole, ``σ_k u_k v_kᴴ`` each scaled
    as a mode of its own (an orthogonal basis of the pair's shapes: for a repeated root of a
    symmetric structure any such basis is one of its sets of mode shapes).

    Parameters
    ----------
    f : ndarray, shape (n_f,)
        Lines of the band, Hz.
    H : ndarray, complex, shape (n_out, n_in, n_f)
        The FRFs there (for the second CMIF curve).
    acc : FRFSet
        The set (its channels scale the modes).
    modes : sequence of Mode
    use_dp : bool
        Whether the driving point may scale them (:func:`~modaltool.model.modal.scale_mode`).
    refs : References
    clusters : sequence of Cluster
        The stabilisation clusters (their ``multiplicity``).

    Returns
    -------
    (list of Mode, str)
        The modes, and the warning to give (or "").
    """
    out, split = [], []
    for m in modes:
        R = np.asarray(m.residues, complex)
        U, sv, Vh = np.linalg.svd(R)
        half = max(m.damping_ratio, 0.002) * m.frequency_hz
        if (sv.size < 2 or sv[0] == 0 or sv[1] < RANK_TWO * sv[0]
                or not second_cmif_peak(f, H, m.frequency_hz - half, m.frequency_hz + half)):
            out.append(m)
            continue
        if not any(c.multiplicity > 1 and abs(c.pole - m.pole) <= 2 * half * 2 * math.pi
                   for c in clusters):
            out.append(m)
            continue
        split.append((m.frequency_hz, float(sv[1] / sv[0])))
        for k in range(2):
            Rk = sv[k] * np.outer(U[:, k], Vh[k])
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DataQualityWarning)
                shape, mass, _ = scale_mode(m.pole, Rk, acc.outputs, acc.inputs,
                                            driving_point=use_dp)
            extra = {**(m.extra or {}), "repeated_root": True,
                     "singular_value_ratio": float(f"{sv[1] / sv[0]:.4g}"),
                     **reference_figures(m.pole, Rk, acc.outputs, acc.inputs, refs,
                                         masses=use_dp)}
            out.append(m.with_(residues=Rk, shape=shape, modal_mass_kg=mass, mpc=mpc(shape),
                               extra=extra))
    if not split:
        return modes, ""
    lst = "; ".join(f"{fr:.5g} Hz (σ₂/σ₁ {r:.2g})" for fr, r in split)
    return out, ("two modes at one frequency (a repeated root) at " + lst + ": the residue "
                 "matrix has rank two and the second CMIF curve peaks there, so each is "
                 "reported as two modes with the same pole (their shapes span the pair's)")
