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

import numpy as np

from modaltool.model.modal import channel_weights, mac

__all__ = ["reference_figures", "MIN_PARTICIPATION"]

#: a reference whose column of residues is below this fraction of the largest sees the mode
#: too weakly for its shape to be compared with the others'
MIN_PARTICIPATION = 0.25


def reference_figures(pole: complex, residues: np.ndarray, outputs, inputs, refs) -> dict:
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
    wd = float(pole.imag)
    R1 = sv[0] * np.outer(U[:, 0], Vh[0])
    masses = {}
    for k, ch in enumerate(ref_chans):
        w = channel_weights(dofs, ch.point, ch.direction)
        m = None
        if w is not None:
            phi2 = 2j * wd * complex(w @ R1[:, k])
            if phi2.real > 0 and math.isfinite(phi2.real):
                m = float(f"{1.0 / phi2.real:.5g}")
        masses[ch.name] = m
    out["modal_mass_per_reference_kg"] = masses
    known = {n: m for n, m in masses.items() if m is not None}
    if known:  # the reference the mode's shape is scaled at (model.modal.scale_mode)
        out["modal_mass_at"] = min(known, key=known.get)
    return out
