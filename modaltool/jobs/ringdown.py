"""``modaltool fit --ringdown`` / ``--command`` for one file: read, fit, write the report."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from modaltool.errors import opt

if TYPE_CHECKING:
    from os import PathLike

    from modaltool.model.modal import ModalModel

__all__ = ["ringdown_file", "ringdown_job", "simulate_ringdown_file", "KINDS"]

#: what the fit takes from the record: its free decays, the FRF from its command, or (output-only)
#: the half-spectra of its responses under unmeasured forces
KINDS = ("ringdown", "command", "output-only")


#: a record of responses only, as the library and the command line ask for it
OUTPUT_ONLY = opt("kind", py=repr("output-only"), flag="--output-only")


def ringdown_file(path: str | PathLike, *, kind: str = "ringdown", band: Sequence[float] | None = None,
                  n_modes: int | None = None, near: Sequence[float] | None = None,
                  max_order: int | None = None, method: str = "lscf", estimator: str = "H1",
                  references: str | Sequence[str] | None = None,
                  rpm: float | Sequence[float] | None = None,
                  orders: Sequence[float] | None = None) -> ModalModel:
    """Modes of a ring-down record (:func:`~modaltool.io.ringdown.read_ringdown`).

    Parameters
    ----------
    path : path-like
    kind : {"ringdown", "command", "output-only"}
        :func:`~modaltool.fitting.ringdown.fit_ringdown` (the free decays; ``band``, ``n_modes``,
        ``max_order``), :func:`~modaltool.fitting.ringdown.fit_command` (the FRF from the command;
        every option of :func:`~modaltool.fitting.fit_modes`, and ``estimator``) or
        :func:`~modaltool.fitting.oma.fit_output_only` (``band``, ``n_modes``, ``near``,
        ``max_order``, ``references``: response channel names; ``method`` "lscf" or "ssi";
        ``rpm`` and ``orders``: the known machine orders).

    Returns
    -------
    ModalModel
        ``meta["source"] = {"path", "sha256"}``, ``meta["record"]`` (sample rate, duration,
        channels, command channel) and ``meta["input_kind"]``.

    Raises
    ------
    InputError, FitError
        Naming the file.
    """
    from modaltool.errors import InputError, ModaltoolError
    from modaltool.fitting.ringdown import fit_command, fit_ringdown
    from modaltool.io.ringdown import read_ringdown
    from modaltool.jobs.measure import file_sha256

    if kind not in KINDS:
        raise InputError(f"`kind` must be one of {', '.join(KINDS)}, got {kind!r}")
    try:
        if kind != "output-only" and (rpm is not None or orders):
            raise InputError(f"{opt('rpm')} and {opt('orders', flag='--order')} take "
                             f"{OUTPUT_ONLY} records")
        # an output-only fit passes over the record in blocks: a large HDF5 record stays on disk
        rec = read_ringdown(path, stream=None if kind == "output-only" else False)
        if kind == "output-only":
            model = _output_only(rec, references, band=band, n_modes=n_modes, near=near,
                                 max_order=max_order, method=method, rpm=rpm, orders=orders)
        elif kind == "ringdown":
            if near is not None:
                raise InputError(f"{opt('near')} is not taken by a ring-down fit",
                                 hint=f"use {opt('band')} or {opt('n_modes')}")
            model = fit_ringdown(rec, band=band, n_modes=n_modes, max_order=max_order)
        else:
            model = fit_command(rec, estimator=estimator, method=method, band=band,
                                n_modes=n_modes, near=near, max_order=max_order)
    except ModaltoolError as exc:
        exc.with_file(path)
        raise
    meta = {"source": {"path": Path(path).name, "sha256": file_sha256(path)},
            "input_kind": model.meta["input_kind"],
            "record": {"sample_rate_hz": rec.fs, "duration_s": rec.duration,
                       "channels": [c.name for c in rec.response_channels],
                       "command": None if rec.command_channel is None else
                       rec.command_channel.name, "format": rec.meta.get("format")}}
    meta.update({k: v for k, v in model.meta.items() if k not in meta})
    return model.with_(meta=meta)


def _output_only(rec, references, **opts):
    """:func:`~modaltool.fitting.oma.fit_output_only` of a record; ``--references`` takes
    response channel names only (there are no inputs)."""
    from modaltool.errors import InputError
    from modaltool.fitting.oma import fit_output_only

    if isinstance(references, str):
        raise InputError(f"{opt('references', f'{references}')}: an output-only record has responses only",
                         hint=f"name the reference response channels, e.g. {opt('references')} "
                              + ",".join(c.name for c in rec.response_channels[:2]))
    return fit_output_only(rec, references=references, **opts)


def ringdown_job(path, *, kind: str = "ringdown", out=None, out_dir=None, inputs=(),
                 settings=None, tags=None, band=None, n_modes=None, near=None, max_order=None,
                 method: str = "lscf", estimator: str = "H1", references=None, rpm=None,
                 orders=None, stab_csv=None, plot_dir=None) -> dict:
    """One file of ``modaltool fit --ringdown|--command|--output-only``: fit, write the report
    (``out`` or ``out_dir/<stem>.report.yaml``), return the summary ``fit`` prints (as
    :func:`~modaltool.jobs.fit.fit_job`). An output-only fit also takes ``stab_csv`` (the
    stabilisation diagram as CSV) and ``plot_dir`` (:func:`~modaltool.jobs.plot.
    output_only_figures`)."""
    from modaltool.atomic import check_output_path
    from modaltool.errors import InputError
    from modaltool.io.report import write_report
    from modaltool.jobs.fit import mode_rows, with_run_meta
    from modaltool.jobs.measure import output_for

    inputs = list(inputs) + [path]
    target = output_for(path, out, out_dir, ".report.yaml")
    if (stab_csv or plot_dir) and kind != "output-only":
        raise InputError(f"{opt('stab_csv', flag='--stabilisation')} and "
                         f"{opt('plot_dir', flag='--plot')} take hammer captures, FRF files or "
                         f"{OUTPUT_ONLY} records")
    for p in (target, stab_csv):
        if p is not None:
            check_output_path(p, inputs)
    model = ringdown_file(path, kind=kind, band=band, n_modes=n_modes, near=near,
                          max_order=max_order, method=method, estimator=estimator,
                          references=references, rpm=rpm, orders=orders)
    model = with_run_meta(model, settings, tags)
    if target is not None:
        write_report(model, target, inputs=inputs)
    if stab_csv:
        from modaltool.atomic import atomic_output
        from modaltool.fitting.stabilisation import write_stabilisation_csv

        with atomic_output(stab_csv, inputs=inputs) as tmp:
            write_stabilisation_csv(model.meta["stabilisation"], tmp)
    figures = []
    if plot_dir:
        from modaltool.jobs.plot import output_only_figures

        figures = [str(p) for p in output_only_figures(path, model, plot_dir, inputs=inputs)]
    from modaltool.measure.coherence import worst_coherence

    header, rows, js = mode_rows(model)
    fm = model.meta["fit"]
    return {"file": str(path), "output": None if target is None else str(target),
            "input_kind": model.meta["input_kind"],
            # the pole estimator: SSI-cov's poles go through the same validation and LSFD
            "method": "ssi" if fm.get("pole_estimator") == "SSI-cov" else model.method,
            "band_hz": list(model.band), "fit_error": fm.get("fit_error"),
            "worst_coherence": worst_coherence(fm.get("coherence_in_band")),
            "coherence": fm.get("coherence_in_band"),
            "n_modes": len(model.modes), "modes": js, "figures": figures,
            "harmonics": list(model.meta.get("harmonics") or []),
            "table": {"header": header, "rows": rows}}


def simulate_ringdown_file(model_path, out, **opts):
    """``modaltool simulate --ringdown``: read a modal model (a report), simulate its
    ring-down after commanded moves (:func:`~modaltool.measure.synth_ringdown.simulate_ringdown`,
    whose options ``opts`` are), write the record (``.h5`` or ``.csv``).

    Returns
    -------
    Record
    """
    from modaltool.io.ringdown import write_ringdown
    from modaltool.jobs.measure import simulated_file
    from modaltool.measure.synth_ringdown import simulate_ringdown

    return simulated_file("simulate_ringdown_file", simulate_ringdown, write_ringdown, model_path,
                          out, opts)
