"""``fit_output_only``: modes of a structure in operation, from its responses alone.

The operational pLSCF (Peeters & Van der Auweraer 2005): the positive half-spectra of the
output correlations (:func:`~modaltool.measure.oma.half_spectra`) have the form of receptance
FRFs with the reference channels in the place of the inputs, so they go through
:func:`~modaltool.fitting.fit_modes` — the poly-reference pLSCF with the references as its
references, the stabilisation diagram, the clustering, the validation, the LSFD — as an FRF set
would, with three differences:

- the half-spectra are given in the accelerance form the fit models, ``(jω + 1/τ)² S⁺(ω)``, and
  the lag window's ``1/τ`` is recorded as an exponential window, so the damping it adds to every
  pole is removed exactly (docs/oma.md);
- no force was measured: the shapes are unscaled, modal masses null (``scaled=False``), and a
  note in the report says so;
- the references: every channel up to :data:`~modaltool.fitting.references.MAX_REFERENCES`
  (the strongest), or the ones named.
"""
from __future__ import annotations

import warnings

import numpy as np

from modaltool.errors import DataQualityWarning, InputError

__all__ = ["fit_output_only", "output_only_spectra", "DEFAULT_LINES"]

#: lines of the half-spectra by default (lags to twice this)
DEFAULT_LINES = 2048

UNSCALED_NOTE = ("output-only: no force was measured, so the shapes are unscaled and there are "
                 "no modal masses (a hammer or shaker test at one point scales them)")


def _reference_index(record, references) -> list:
    names = [c.name for c in record.response_channels]
    if references is None or references == "auto":
        from modaltool.fitting.references import MAX_REFERENCES

        if len(names) <= MAX_REFERENCES:
            return list(range(len(names)))
        rms = np.sqrt(np.mean(np.asarray(record.response) ** 2, axis=1))
        return sorted(np.argsort(-rms)[:MAX_REFERENCES].tolist())
    given = [references] if isinstance(references, str) else list(references)
    bad = [n for n in given if n not in names]
    if bad:
        raise InputError(f"--references: no response channel named {bad[0]!r} (channels: "
                         f"{', '.join(names[:8])})", hint="name response channels of the record")
    if len(set(given)) != len(given):
        raise InputError("--references names a channel twice")
    return [names.index(n) for n in given]


def output_only_spectra(record, *, references=None, n_lines: int | None = None):
    """The half-spectra of a record as the FRF set the fit takes.

    Parameters
    ----------
    record : Record
        Responses (``modaltool.model.record.Record``; a command, if any, is not used).
    references : None, str or sequence of str
        Reference channels by name; default every channel (the strongest
        :data:`~modaltool.fitting.references.MAX_REFERENCES` of more).
    n_lines : int, optional
        Lines of the half-spectra to fs/2 (default :data:`DEFAULT_LINES`, fewer for a short
        record: the correlations need a record of at least 16 times their length).

    Returns
    -------
    FRFSet
        ``H[ch, ref, f] = (jω + 1/τ)² S⁺``, quantity accelerance, the lag window in
        ``processing`` as an exponential window, ``meta["output_only"]`` (lines, lags, τ,
        segments, references).
    """
    from modaltool.measure.oma import half_spectra
    from modaltool.model.frfset import FRFSet

    refs = _reference_index(record, references)
    n = int(np.asarray(record.response).shape[1])
    if n_lines is None:
        n_lines = DEFAULT_LINES
        while n_lines > 64 and 32 * n_lines > n:  # 2·n_lines lags, 16 segment-lengths' worth
            n_lines //= 2
    hs = half_spectra(record.response, record.fs, refs=refs, n_lines=int(n_lines))
    w = 2j * np.pi * hs.frequency
    H = (w + 1.0 / hs.tau_s)[None, None, :] ** 2 * hs.S
    chans = tuple(record.response_channels)
    meta = {"output_only": {"n_lines": int(hs.frequency.size), "max_lag": int(hs.max_lag),
                            "lag_window_tau_s": float(f"{hs.tau_s:.6g}"),
                            "n_segments": int(hs.n_segments),
                            "references": [chans[i].name for i in refs]}}
    processing = ({"step": "output-only half-spectra", "n_lines": int(hs.frequency.size),
                   "max_lag": int(hs.max_lag), "references": [chans[i].name for i in refs]},
                  {"step": "window", "exponential_tau_s": float(hs.tau_s),
                   "applied_to": "output correlations"})
    return FRFSet(frequency=hs.frequency, H=H, coherence=np.ones(H.shape), outputs=chans,
                  inputs=tuple(chans[i] for i in refs), quantity="accelerance",
                  estimator="half-spectrum", n_averages=1, processing=processing,
                  sample_rate=record.fs, meta=meta)


def fit_output_only(record, *, references=None, band=None, n_modes: int | None = None,
                    near=None, max_order: int | None = None, n_lines: int | None = None):
    """Modes of a structure from its responses alone (operational pLSCF).

    Parameters
    ----------
    record : Record
        Responses of the structure in operation (broadband, unmeasured forces).
    references : None, str or sequence of str
        Reference channels (:func:`output_only_spectra`).
    band, n_modes, near, max_order
        As :func:`~modaltool.fitting.fit_modes`.
    n_lines : int, optional
        Lines of the half-spectra.

    Returns
    -------
    ModalModel
        Modes with unscaled shapes and null modal masses; ``meta["input_kind"] =
        "output-only"``, ``meta["output_only"]``, the note in ``meta["warnings"]``.

    Raises
    ------
    InputError
        Bad references, a record too short for the lines asked.
    FitError
        No mode in the band.

    Examples
    --------
    >>> import numpy as np
    >>> from modaltool.model.capture import Channel
    >>> from modaltool.model.record import Record
    >>> from scipy.signal import lfilter
    >>> rng = np.random.default_rng(2)
    >>> fs, dt = 100.0, 0.01
    >>> def mode(f0, z, e):
    ...     wn = 2 * np.pi * f0; wd = wn * np.sqrt(1 - z * z)
    ...     a1, a2 = 2 * np.exp(-z * wn * dt) * np.cos(wd * dt), -np.exp(-2 * z * wn * dt)
    ...     return lfilter([1.0], [1.0, -a1, -a2], e)
    >>> q1 = mode(8.0, 0.02, rng.standard_normal(300_000))
    >>> q2 = mode(21.0, 0.02, rng.standard_normal(300_000))
    >>> y = np.vstack([q1 + 0.5 * q2, 0.6 * q1 - q2])
    >>> rec = Record(fs, y, (Channel.from_name("a:+X", "acceleration"),
    ...                      Channel.from_name("b:+X", "acceleration")))
    >>> import warnings; warnings.simplefilter("ignore")
    >>> m = fit_output_only(rec, band=(2.0, 40.0))
    >>> [round(x.frequency_hz, 1) for x in m.modes]
    [8.0, 21.0]
    """
    from modaltool.fitting.core import fit_modes

    frf = output_only_spectra(record, references=references, n_lines=n_lines)
    warnings.warn(UNSCALED_NOTE, DataQualityWarning, stacklevel=2)
    model = fit_modes(frf, band=band, n_modes=n_modes, near=near, max_order=max_order,
                      scaled=False)
    meta = dict(model.meta)
    meta["input_kind"] = "output-only"
    meta["output_only"] = frf.meta["output_only"]
    meta["warnings"] = [UNSCALED_NOTE] + list(meta.get("warnings", []))
    return model.with_(meta=meta)
