"""The provenance of a fit: what :func:`~modaltool.fitting.core.fit_modes` was run with and
what it found along the way — the report's ``fit:`` block (``model.meta["fit"]``).

:class:`FitProvenance` is that block as a frozen dataclass, built with keyword arguments;
``model.meta["fit"]`` stays its plain dict (:meth:`FitProvenance.to_dict`: the keys in the
report's order, optional ones only when they say something), which the later steps extend
(``jackknife_hits``, ``pole_estimator``, ...) and a report read back holds;
:func:`fit_provenance` reads it back as a :class:`FitProvenance`, those later keys in
``extra``.

Example
-------
>>> from modaltool.fitting.provenance import FitProvenance
>>> p = FitProvenance(method="lscf", band_hz=(5.0, 200.0), band_from="given", orders=(2, 40),
...                   max_order=40, criteria={"frequency": 0.01}, fit_error=0.05,
...                   frf_model="H(jw)", n_clusters=4, line_spacing_hz=0.25,
...                   references={"side": "none"})
>>> p.to_dict()["band_hz"]
[5.0, 200.0]
>>> FitProvenance.from_dict(p.to_dict()) == p
True
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from modaltool.fitting.checks import line_spacing
from modaltool.fitting.lsfd import as_frf_model
from modaltool.fitting.picks import AUTOMATIC
from modaltool.fitting.processing import MAX_DAMPING, window_tau

__all__ = ["FitProvenance", "fit_provenance"]

#: the keys written only when they say something (absent otherwise), in the report's order
_OPTIONAL = ("matrix_orders", "merged_split_poles_hz", "recovered_locally_hz", "noise_poles_hz",
             "picks")


@dataclass(frozen=True, kw_only=True)
class FitProvenance:
    """The settings of a fit and what it found (the report's ``fit:`` block).

    Attributes
    ----------
    method : str
        Pole estimator (``"lscf"``, ``"rfp"``, or a registered one).
    band_hz : (float, float)
        The band fitted, Hz.
    band_from : str
        Where the band came from (:class:`~.band.BandChoice`).
    band_cuts : tuple of dict
        Each cut that bound the band and what it left out.
    orders : (int, int)
        Lowest and highest model order of the pole estimate.
    max_order : int
        Highest model (denominator) order.
    n_modes : int or None
        The ``n_modes`` asked for.
    near : tuple of float or None
        The ``near`` frequencies asked for, Hz.
    fitted_as : str
        The FRF form fitted (``"accelerance"``).
    residuals : tuple of str
        The residual terms of the LSFD model.
    pole_refinement : str
        How the poles were refined.
    criteria : dict
        The stabilisation criteria (frequency, damping, MAC).
    max_damping : float
        The highest damping ratio a pole may have.
    exponential_tau_s : float or None
        The exponential window's time constant τ, s.
    fit_error : float
        Relative fit error (RMS residual over RMS data) of the modes reported, 4 digits.
    frf_model : str
        The FRF model fitted (the window's pole shift, the record truncation).
    n_clusters : int
        Stable clusters of the diagram (pooled over the sub-bands).
    coherence_in_band : dict or None
        The coherence summary over the band (None without measured coherence).
    line_spacing_hz : float
        Frequency line spacing, Hz (6 digits).
    references : dict
        The references of the pole estimate (:meth:`.references.References.to_dict`).
    matrix_orders : (int, int) or None
        With several references, the matrix orders of the poly-reference estimate.
    merged_split_poles_hz, recovered_locally_hz, noise_poles_hz : tuple of float
        Peaks whose split poles were merged, clusters taken back in their own band (and close
        partners, :mod:`.partners`), poles dropped as noise, Hz (6 digits).
    picks : dict or None
        A person's picks: their file, who picked, how many poles.
    extra : mapping
        Keys later steps add (``jackknife_hits``, ``pole_estimator``, ...), in their order.
    """

    method: str
    band_hz: tuple[float, float]
    band_from: str
    band_cuts: tuple = ()
    orders: tuple[int, int]
    max_order: int
    n_modes: int | None = None
    near: tuple[float, ...] | None = None
    fitted_as: str = "accelerance"
    residuals: tuple[str, ...] = ("lower", "upper")
    pole_refinement: str = "variable projection"
    criteria: Mapping[str, Any]
    max_damping: float = MAX_DAMPING
    exponential_tau_s: float | None = None
    fit_error: float
    frf_model: str
    n_clusters: int
    coherence_in_band: Mapping[str, Any] | None = None
    line_spacing_hz: float
    references: Mapping[str, Any]
    matrix_orders: tuple[int, int] | None = None
    merged_split_poles_hz: tuple[float, ...] = ()
    recovered_locally_hz: tuple[float, ...] = ()
    noise_poles_hz: tuple[float, ...] = ()
    picks: Mapping[str, Any] | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The report's ``fit:`` block: plain lists and dicts, keys in the report's order, the
        optional keys only when set, then :attr:`extra`."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            if f.name == "extra":
                continue
            v = getattr(self, f.name)
            if f.name in _OPTIONAL and not v:
                continue
            if isinstance(v, tuple):
                v = list(v)
            elif isinstance(v, Mapping):
                v = dict(v)
            out[f.name] = v
        out.update(self.extra)
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> FitProvenance:
        """The provenance of a ``fit:`` block (``model.meta["fit"]``, or a report's); keys
        that are not fields go to :attr:`extra`.

        Raises
        ------
        TypeError
            If a field without a default is missing (a block not made by ``fit_modes``).
        """
        names = {f.name for f in dataclasses.fields(cls)} - {"extra"}
        kw: dict[str, Any] = {}
        extra: dict[str, Any] = {}
        for k, v in d.items():
            if k not in names:
                extra[k] = v
            elif isinstance(v, list):
                kw[k] = tuple(v)
            else:
                kw[k] = v
        return cls(**kw, extra=extra)

    def with_extra(self, more: Mapping[str, Any]) -> FitProvenance:
        """A copy with the keys of ``more`` added to :attr:`extra` (after those already there)."""
        return dataclasses.replace(self, extra={**self.extra, **more})


def fit_provenance(model) -> FitProvenance:
    """The provenance of a model's fit (``model.meta["fit"]``) as a :class:`FitProvenance`.

    Raises
    ------
    KeyError
        If the model has no ``meta["fit"]``.
    TypeError
        If its ``fit`` block was not made by :func:`~modaltool.fitting.core.fit_modes`.
    """
    return FitProvenance.from_dict((model.meta or {})["fit"])


def picks_meta(picks, person: bool) -> dict | None:
    """:attr:`FitProvenance.picks` of a person's picks (the file, who picked, how many
    poles); None for the automatic choice, whose report is the automatic one."""
    if not person:
        return None
    return {"file": Path(picks.file).name if picks.file else None,
            "picked_by": picks.picked_by + (" (edited: the fingerprint does not match)"
                                            if picks.picked_by == AUTOMATIC else ""),
            "n_poles": len(picks.poles)}


def _hz6(values) -> tuple:
    return tuple(float(f"{x:.6g}") for x in values or ())


def provenance_of(frf, *, method, band, choice, orders, max_order, n_modes, near, diagram,
                  clusters, spec, fit_error, f, notes, refs, est_orders,
                  picks=None) -> FitProvenance:
    """The :class:`FitProvenance` of :func:`~modaltool.fitting.core.fit_modes`: the settings
    and what the fit found (``notes`` of the selection, the references, the diagram)."""
    tau = window_tau(frf.processing)
    return FitProvenance(
        method=method, band_hz=(float(band[0]), float(band[1])), band_from=choice.band_from,
        band_cuts=tuple(choice.cuts), orders=(int(orders[0]), int(orders[-1])),
        max_order=int(max_order), n_modes=n_modes,
        near=None if near is None else tuple(near),
        criteria=dict(diagram.criteria), max_damping=MAX_DAMPING, exponential_tau_s=tau,
        fit_error=float(f"{fit_error:.4g}"),
        frf_model=("H(jw + 1/tau) with poles moved by -1/tau" if tau else "H(jw)")
        + (", record truncation at the frame end" if as_frf_model(spec).tail_s
           is not None else ""),
        n_clusters=len(clusters), coherence_in_band=_band_coherence(frf, band),
        line_spacing_hz=float(f"{line_spacing(f):.6g}"), references=refs.to_dict(),
        matrix_orders=((int(est_orders[0]), int(est_orders[-1])) if refs.n_ref > 1 else None),
        merged_split_poles_hz=_hz6(notes["merged_hz"]),
        recovered_locally_hz=_hz6(notes.get("recovered_hz")),
        noise_poles_hz=_hz6(notes.get("noise_poles_hz")), picks=picks)


def _band_coherence(frf, band) -> dict | None:
    """The coherence summary over the fitted band (:mod:`modaltool.measure.coherence`: the
    worst smoothed coherence per channel and the worst channel, the one figure every command
    prints); None for a set with no measured coherence."""
    from modaltool.measure.coherence import frf_coherence_summary

    return frf_coherence_summary(frf, band)
