"""``fit_modes``: FRFs → modal model, automatically (the one entry point of the fitting stage).

Steps (each recorded in ``model.meta["fit"]``):

1. band — the one given, else (:mod:`.band`) the whole range cut at fs/2.56 where the data show
   trouble above it, to the band the hammer's force spectrum excited
   (``FRFSet.meta["excited_band_hz"]``) and to where the median coherence is good; each cut that
   leaves out a clear CMIF peak says so;
2. poles over a range of orders — pLSCF (default) or global RFP — on the accelerance of every
   FRF of the band;
3. stabilisation diagram (frequency 1 %, damping 5 %, MAC 0.98) and clusters of stable poles that
   persist over the orders (:mod:`.stabilisation`);
4. validation of the cluster centres on the data by LSFD re-synthesis: low-MPC and
   non-significant poles dropped (:mod:`.select`); ``near`` and ``n_modes`` override;
5. pole refinement by variable-projection least squares on all FRFs, then a second validation;
6. LSFD residues with lower and upper residuals; exponential-window correction of the poles;
   unit-modal-mass scaling, modal mass at the driving point, MPC, fit error per mode and channel.

When the FRFs come from :func:`~modaltool.measure.frf.estimate_frf` (their ``processing`` names the
frame, the trigger time and the exponential window), the LSFD model and the refinement are those
of the processed data: a windowed FRF is ``H(jω + 1/τ)`` (poles moved left by 1/τ *and* the
accelerance factor ``(jω + 1/τ)²``), and a response still ringing at the end of the frame adds
the truncation term of :func:`~modaltool.fitting.lsfd.lsfd_basis`; so short, windowed records
give the true damping and modal mass, not only the true poles.
"""
from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from modaltool.errors import DataQualityWarning, FitError, InputError, opt
from modaltool.fitting.assemble import (
    judge,
    modes_of,
    quality_findings,
    shape_index,
    total_fit_error,
    unexplained_words,
)
from modaltool.fitting.band import choose_band, fit_band
from modaltool.fitting.driving_point import driving_point_ok
from modaltool.fitting.lsfd import frf_model, lsfd
from modaltool.fitting.mimo import split_repeated
from modaltool.fitting.orders import (
    default_max_order,
    diagram_and_clusters,
    model_orders,
    pole_rows,
    scalar_order,
)
from modaltool.fitting.picks import Selection, check_settings, frf_digest, same_band
from modaltool.fitting.processing import record_timing, window_tau
from modaltool.fitting.provenance import picks_meta, provenance_of
from modaltool.fitting.selection import poles_to_fit
from modaltool.measure.plausible import modal_mass_notes
from modaltool.model.modal import ModalModel
from modaltool.registry import FIT_METHODS

if TYPE_CHECKING:
    from modaltool.fitting.picks import Picks
    from modaltool.model.frfset import FRFSet

__all__ = ["fit_modes", "choose_band", "window_tau", "record_timing"]

METHODS = FIT_METHODS.names()
#: a fit whose relative error (RMS residual over RMS data, the modes reported) is above this is
#: said to explain the FRFs poorly
FIT_ERROR_WARN = 0.4


def fit_modes(frf: FRFSet, *, method: str = "lscf", band: Sequence[float] | None = None,
              n_modes: int | None = None, near: Sequence[float] | None = None,
              max_order: int | None = None, references: str | Sequence[str] | None = None,
              scaled: bool = True, pole_estimate: list | None = None,
              picks: Picks | None = None) -> ModalModel:
    """Modes of an FRF set, automatically.

    Parameters
    ----------
    frf : FRFSet
        FRFs ``H[out, in, f]`` (any form; fitted as accelerance).
    method : {"lscf", "rfp"}
        Pole estimator: poly-reference LSCF (PolyMAX) or global rational-fraction polynomial.
    band : (float, float), optional
        Band to fit, Hz. Default: the excited band (``frf.meta["excited_band_hz"]``) where the
        median coherence is at least 0.6; for an FRF set without it, the whole range.
    n_modes : int, optional
        Keep the ``n_modes`` most significant modes.
    near : sequence of float, optional
        Keep the stable pole nearest each of these frequencies (Hz), and only those.
    max_order : int, optional
        Highest model (denominator) order; by default from the number of peaks (40 … 160),
        extended (up to 160) while the top of the stabilisation diagram is still converging
        (:func:`.orders.band_diagram`). With several references, the matrix orders go to
        ⌈2·max_order/n_ref⌉.
    references : None, str or sequence of str, optional
        References of the poly-reference pLSCF (:func:`.references.choose_references`):
        by default the inputs, or by reciprocity the fixed sensors of a roving-hammer set
        (the smaller side, with at least two of each); ``"inputs"``, ``"outputs"``,
        ``"none"`` (one common denominator) or channel names.
    scaled : bool
        False for spectra that carry no force (the half-spectra of an output-only record,
        :func:`~modaltool.fitting.oma.fit_output_only`): shapes unscaled, modal masses null,
        no driving point looked for.
    pole_estimate : list of PolesAtOrder, optional
        Poles per order from another estimator on the set's frequency axis (SSI-cov of an
        output-only record): the stabilisation diagram and its clusters are made of them in
        place of the pLSCF's; the validation, refinement and LSFD are the same.
    picks : Picks, optional
        The poles to fit (:mod:`.picks`) in place of the automatic choice: the diagram is
        made as usual (with the file's ``max_order`` and ``references``, over its band) and
        each pick is found in it; LSFD, quality figures and the report follow. A person's
        picks are kept as modes (doubts warned) and ``meta["fit"]["picks"]`` names the file;
        the automatic choice (``fit --picks-out``) gives the automatic model.

    Returns
    -------
    ModalModel
        Modes sorted by frequency with receptance residues, unit-modal-mass shapes, modal mass
        (None, with a :class:`DataQualityWarning`, without a driving point), MPC, fit error;
        ``meta["stabilisation"]`` (the diagram, JSON-able), ``meta["fit"]`` (settings) and
        ``meta["selection"]`` (a :class:`~.picks.Selection`: the poles chosen as picks, the
        diagrams and the FRFs they came from; not written to the report).

    Raises
    ------
    InputError
        Bad options.
    FitError
        No usable mode in the band.
    """
    near, max_order, references = _check_fit_options(method, n_modes, near, max_order,
                                                     references, picks)
    choice, acc, sel, f, Y = _band_data(frf, band, picks)
    said = []  # data-quality findings: warned and kept in the report

    def say(text):  # (nothing to say: "")
        if text:
            said.append(text)
            warnings.warn(text, DataQualityWarning, stacklevel=3)

    if scaled and pole_estimate is None:
        acc, Y, text = _sign_convention(acc, f, Y)
        say(text)
    b = choice.band
    digest = frf_digest(f, Y)
    n_out, n_in = acc.n_out, acc.n_in
    max_order_opt = max_order
    if max_order is None:
        max_order = default_max_order(f, Y)
    max_order = int(max_order) // 2 * 2
    orders = model_orders(max_order, method)
    margin = 0.005 * b[1]
    inner = (b[0] + margin if b[0] > 0 else 0.0, b[1] - margin)
    spec = frf_model("accelerance", *record_timing(frf), tau_s=window_tau(frf.processing))
    refs, Yp, pcs, est_orders = pole_rows(method, acc, sel, Y, references, orders)
    est_top = est_orders[-1]
    diagram, clusters, sub_diagrams, est_orders = diagram_and_clusters(
        method, f, Yp, est_orders, inner, spec, max_order_opt is None, pcs, pole_estimate)
    if pole_estimate is None and est_orders[-1] > est_top:  # the diagram was extended
        max_order = scalar_order(est_orders[-1], refs.n_ref)
        orders = model_orders(max_order, method)
    shape_idx = shape_index(n_out, n_in, acc.outputs, acc.inputs)
    lam, report, notes, person, chosen, text = poles_to_fit(
        f, Y, spec, clusters, (diagram, *sub_diagrams), b, inner, digest, acc, sel, picks,
        n_modes=n_modes, near=near, shape_idx=shape_idx, refs=refs,
        fit_opts={"method": method, "band_hz": [float(b[0]), float(b[1])],
                  "max_order": max_order_opt, "references": references})
    say(text)
    if lam.size == 0:
        raise FitError(f"no stable mode found in the band {b[0]:.4g}-{b[1]:.4g} Hz",
                       hint=f"check the band and the data, or give {opt('near')}")
    res = lsfd(f, Y, lam, spec)
    tau = window_tau(frf.processing)

    use_dp, text = driving_point_ok(acc, lam, report, res) if scaled else (False, "")
    say(text)
    modes, limited = modes_of(acc, f, Y, spec, tau, lam, report, res, clusters, use_dp, refs)
    modes, candidates, text, as_modes = judge(frf, acc, f, Y, sel, spec, lam, report, res, modes,
                                     shape_idx, asked=bool(near) or n_modes is not None
                                     or person)
    if refs.n_ref > 1:  # two modes at one pole: only several references can tell
        modes, more = split_repeated(f, acc.H[..., sel], acc, modes, use_dp, refs, clusters)
        text = "; ".join(t for t in (text, more) if t)
    say(text)
    for text in quality_findings(f, limited, notes, len(modes), n_modes=n_modes, near=near):
        say(text)
    for text in modal_mass_notes(modes):  # outside 1 g to 1000 t: a unit is the likelier cause
        say(text)
    tot_err = total_fit_error(f, Y, spec, lam, report, res)
    if tot_err > FIT_ERROR_WARN:
        say(f"the fit error is {tot_err:.2f} (above {FIT_ERROR_WARN:g}): the modes found "
            "explain the FRFs poorly; check the stabilisation diagram and the overlay "
            "(fit --plot DIR)")
    if not near and n_modes is None:
        say(unexplained_words(f, acc.H[..., sel], res.fitted.reshape(n_out, n_in, -1), lam))
    provenance = provenance_of(frf, method=method, band=b, choice=choice, orders=orders,
                               max_order=max_order, n_modes=n_modes, near=near,
                               diagram=diagram, clusters=clusters, spec=spec,
                               fit_error=tot_err, f=f, notes=notes, refs=refs,
                               est_orders=est_orders, picks=picks_meta(picks, person))
    stab = diagram.to_dict(clusters, [m.frequency_hz for m in modes])
    stab["sub_bands"] = [{k: v for k, v in d.to_dict().items()
                          if k in ("band_hz", "orders", "order", "frequency_hz", "damping_ratio",
                                   "status")} for d in sub_diagrams]
    step = {"step": "fit", "method": method, "band_hz": list(provenance.band_hz),
            "max_order": int(max_order)}
    meta = {"stabilisation": stab, "fit": provenance.to_dict(),
            "selection": Selection(chosen, (diagram, *sub_diagrams), f, Y, acc.outputs,
                                   acc.inputs, as_modes)}
    if candidates:
        meta["candidates"] = candidates
    if said:
        meta["warnings"] = said
    return ModalModel(tuple(modes), acc.outputs, acc.inputs, band=b, method=method,
                      processing=tuple(frf.processing) + (step,),
                      lower_residual=res.lower.reshape(n_out, n_in).astype(complex),
                      upper_residual=res.upper.reshape(n_out, n_in).astype(complex),
                      meta=meta)


def _sign_convention(acc, f, Y):
    """The accelerance set and its rows in the band as the fit takes them: conjugated when
    their phase rises through the clear peaks (:func:`.convention.conjugated`: FRFs in the
    ``e^(−jωt)`` convention, whose poles would all have negative damping), with the warning
    that says so (or "")."""
    from dataclasses import replace

    from modaltool.fitting.convention import conjugated

    conj, at = conjugated(f, Y)
    if not conj:
        return acc, Y, ""
    s = "s" if len(at) > 1 else ""
    lst = ", ".join(f"{x:.5g}" for x in at)
    return replace(acc, H=np.conj(acc.H)), np.conj(Y), (
        f"the phase rises through the resonance{s} at {lst} Hz, where it falls through every "
        "mode in the e^(+jωt) convention: the FRFs are written in the e^(−jωt) convention, or "
        "exported as complex conjugates; they are fitted as their conjugates (check the "
        "exporter's sign convention if this is not expected)")


def _check_fit_options(method, n_modes, near, max_order, references=None, picks=None):
    """Refuse bad options of :func:`fit_modes` (InputError); ``near`` as floats, and the
    ``max_order`` and ``references`` to fit with (those of ``picks`` when given)."""
    if method not in FIT_METHODS:
        raise InputError(f"`method` must be one of {', '.join(FIT_METHODS.names())}, got {method!r}")
    if n_modes is not None and (int(n_modes) != n_modes or n_modes < 1):
        raise InputError(f"`n_modes` must be a positive integer, got {n_modes!r}")
    if max_order is not None and (int(max_order) != max_order or max_order < 4):
        raise InputError(f"`max_order` must be an integer ≥ 4, got {max_order!r}")
    if near is not None:
        near = [float(x) for x in near]
        if not near or not all(math.isfinite(x) and x > 0 for x in near):
            raise InputError(f"`near` must be positive frequencies (Hz), got {near!r}")
    if picks is not None:
        if near or n_modes is not None:
            raise InputError(f"{opt('picks')} names the modes: leave out {opt('near')} and "
                             f"{opt('n_modes')}")
        max_order, references = check_settings(picks, method=method, max_order=max_order,
                                                references=references)
    return near, max_order, references


def _band_data(frf, band, picks=None):
    """The band's choice (:class:`~.band.BandChoice`), the accelerance set, its lines in the
    band, their frequencies and the FRFs there as rows ``(n_out·n_in, n_f)``; refuses FRFs
    without phase (FitError). With ``picks``: their band (the automatic choice when it is
    the same, so that the automatic picks give the automatic report); a ``band`` given must
    be theirs."""
    choice = fit_band(frf, band)
    if picks is not None:
        pb = tuple(picks.fit["band_hz"])
        if not same_band(choice.band, pb):
            if band is not None:
                given = opt("band", f"{band[0]:g}:{band[1]:g}", py=repr(tuple(band)))
                raise InputError(f"{given} is not the band the picks "
                                 f"were made on ({pb[0]:.6g}-{pb[1]:.6g} Hz)",
                                 file=picks.file, hint=f"leave out {opt('band')}")
            choice = fit_band(frf, pb)
    b = choice.band
    acc = frf.to("accelerance") if frf.quantity != "accelerance" else frf
    sel = (acc.frequency >= b[0]) & (acc.frequency <= b[1]) & (acc.frequency > 0)
    f = acc.frequency[sel]
    Y = acc.H[..., sel].reshape(acc.n_out * acc.n_in, f.size)
    top = np.max(np.abs(Y), initial=0.0)
    if top > 0 and np.max(np.abs(Y.imag), initial=0.0) <= 1e-12 * top:
        raise FitError("the FRFs have no phase (every value is real): a modal fit needs "
                       "complex FRFs", hint="export them as real and imaginary parts, not "
                       "magnitudes")
    return choice, acc, sel, f, Y
