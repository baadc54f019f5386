"""``modaltool fit``: FRFs or captures to a modal report (click only)."""
from __future__ import annotations

import os

import click

from modaltool.atomic import make_out_dir
from modaltool.cli.options import (
    capture_options,
    choice,
    distinct_outputs,
    excitation_options,
    files_and_outputs,
    frf_options,
    handle_errors,
    jobs_option,
    json_option,
    parse_band,
    parse_exp_window,
    parse_near,
    parse_references,
    run_files,
)
from modaltool.cli.text import table
from modaltool.registry import FIT_METHODS


@click.command()
@files_and_outputs("Modal report to write (.yaml); one input file only.",
                   "Folder for the reports, one <stem>.report.yaml per input.")
@click.option("--method", type=choice(FIT_METHODS), default="lscf", show_default=True,
              help="Pole estimator: pLSCF (PolyMAX) or global rational-fraction polynomial.")
@click.option("--band", metavar="FMIN:FMAX",
              help="Band to fit, Hz (default: the excited band where coherence is good; for an "
                   "FRF file its whole range).")
@click.option("--n-modes", type=int, help="Keep the N most significant modes.")
@click.option("--near", metavar="F1,F2,...", help="Keep the stable pole nearest each frequency, Hz.")
@click.option("--max-order", type=int,
              help="Highest model order (default: from the peak count, doubled up to 160 when "
                   "the stabilisation diagram is still converging at its top).")
@click.option("--references", metavar="auto|inputs|outputs|none|NAME,...",
              help="References of the poly-reference pLSCF: auto (the inputs, or by "
                   "reciprocity the fixed sensors of a roving-hammer set), a side, none (one "
                   "common denominator), or channel names.")
@click.option("--stabilisation", "stab_csv", type=click.Path(dir_okay=False),
              help="Write the stabilisation diagram as CSV (one input file only).")
@click.option("--picks", "picks", type=click.Path(), metavar="PICKS.yaml",
              help="Fit exactly these poles (the file `modaltool pick`'s page downloads, or "
                   "--picks-out wrote) instead of the automatic choice (one input file only).")
@click.option("--picks-out", "picks_out", type=click.Path(dir_okay=False), metavar="PICKS.yaml",
              help="Write the poles the fit chose as a picks file (one input file only); "
                   "--picks of it gives this report again.")
@click.option("--plot", "plot_dir", type=click.Path(file_okay=False), metavar="DIR",
              help="Write the standard figures (hits, FRF, stabilisation, overlay) as "
                   "<stem>.<figure>.png into this folder.")
@click.option("--tag", "tags", multiple=True, metavar="KEY=VALUE",
              help="Store KEY=VALUE in the report's tags (repeatable), e.g. payload_kg=4.5; "
                   "`compare --by KEY` orders reports by it.")
@click.option("--ringdown", is_flag=True,
              help="FILE is a ring-down record (responses, maybe a command, no force): fit "
                   "the free decays after its moves.")
@click.option("--output-only", "output_only", is_flag=True,
              help="FILE is a record of responses in operation (unmeasured, broadband "
                   "forces): fit the half-spectra of its output correlations (operational "
                   "pLSCF); shapes unscaled, no modal masses.")
@click.option("--ssi", is_flag=True,
              help="--output-only: SSI-cov poles (covariance-driven stochastic subspace "
                   "identification) instead of the operational pLSCF's.")
@click.option("--rpm", metavar="RPM|MIN:MAX",
              help="--output-only: the machine speed, rpm (a range for a speed known only "
                   "within limits): its orders are found, taken out and listed as harmonics, "
                   "never as modes.")
@click.option("--order", "orders", multiple=True, metavar="K|NAME=K",
              help="--output-only with --rpm: an order, K cycles per revolution at "
                   "K·rpm/60 Hz (repeatable, or a list 1,2,24; default 1).")
@click.option("--command", "from_command", is_flag=True,
              help="FILE is a ring-down record with a command channel: fit the FRF from the "
                   "command to the responses.")
@frf_options
@excitation_options
@capture_options
@jobs_option
@json_option
@handle_errors
def fit(files, out, out_dir, method, band, n_modes, near, max_order, references, stab_csv,
        picks, picks_out, plot_dir, tags,
        ringdown, output_only, ssi, rpm, orders, from_command, estimator, exp_window,
        force_window, keep_all, threshold,
        pretrigger_s, frame_s, holdoff_s, excitation, segment_s, overlap_pct, window, period_s,
        skip_periods, steps, jobs, scheduler, as_json, **layout):
    """Modes of captures or FRF files: frequency, damping, modal mass, shape — automatically.

    FILE is a capture (the FRF step runs with its defaults) or an FRF file. The table of modes
    is printed; the report is written only with -o (one file) or --out-dir (one report per
    file). Several files: one failing does not stop the others; the exit status is the worst.
    """
    from modaltool.jobs.fit import fit_job

    if out and out_dir:
        raise click.UsageError("give -o or --out-dir, not both")
    if (out or stab_csv or picks or picks_out) and len(files) > 1:
        raise click.UsageError("-o, --stabilisation, --picks and --picks-out take one input "
                               "file; use --out-dir")
    distinct_outputs(files, out, out_dir, ".report.yaml", "the report of",
                      extra=[(stab_csv, "the stabilisation diagram"),
                             (picks_out, "the picks")])
    if out_dir:
        make_out_dir(out_dir)
    from modaltool.jobs.compare import parse_tags

    band_t, near_l, tags_d = parse_band(band), parse_near(near), parse_tags(tags)
    _record_options(ringdown, from_command, output_only, excitation, picks, picks_out,
                    stab_csv, plot_dir, ssi, references, rpm, orders)
    if ringdown or from_command or output_only:
        from modaltool.jobs.ringdown import ringdown_job

        run_files(ringdown_job, files, jobs=jobs, scheduler=scheduler, as_json=as_json,
                  status=_fit_status,
                  summary_header=["file", "modes", "worst coherence", "fit error", "status"],
                  summary_row=_fit_row,
                  kind="ringdown" if ringdown else "output-only" if output_only else "command",
                  out=out,
                  out_dir=out_dir, inputs=list(files), settings=_settings(), tags=tags_d,
                  band=band_t, n_modes=n_modes, near=near_l, max_order=max_order,
                  method="ssi" if ssi else method, estimator=estimator,
                  references=parse_references(references),
                  **({"rpm": rpm, "orders": list(orders), "stab_csv": stab_csv,
                      "plot_dir": plot_dir} if output_only else {}))
        return
    if ssi:
        raise click.UsageError("--ssi takes --output-only records")
    frf_opts = {"exp_window": parse_exp_window(exp_window), "force_window": force_window,
                "keep_all": keep_all, "threshold": threshold, "pretrigger_s": pretrigger_s,
                "frame_s": frame_s, "holdoff_s": holdoff_s}
    frf_opts = {k: v for k, v in frf_opts.items() if v is not None}
    if excitation != "impact" or segment_s is not None or period_s is not None or steps:
        frf_opts.update(excitation=excitation, segment_s=segment_s, overlap_pct=overlap_pct,
                        window=window, period_s=period_s, skip_periods=skip_periods, steps=steps)
    elif (overlap_pct, window, skip_periods) != (50.0, "hann", 1):
        frf_opts.update(overlap_pct=overlap_pct, window=window, skip_periods=skip_periods)
    run_files(fit_job, files, jobs=jobs, scheduler=scheduler, as_json=as_json, status=_fit_status,
              summary_header=["file", "modes", "worst coherence", "fit error", "status"],
              summary_row=_fit_row, out=out, out_dir=out_dir, inputs=list(files),
              stab_csv=stab_csv, plot_dir=plot_dir, picks=picks, picks_out=picks_out,
              settings=_settings(), tags=tags_d,
              method=method, band=band_t, n_modes=n_modes, near=near_l, max_order=max_order,
              estimator=estimator, frf_opts=frf_opts, layout=layout,
              references=parse_references(references))


def _record_options(ringdown, from_command, output_only, excitation, picks, picks_out,
                    stab_csv, plot_dir, ssi, references, rpm, orders) -> None:
    """Refuse, in one line, options that the kind of record (``--ringdown``, ``--command``,
    ``--output-only``) does not take, and a bad ``--rpm``/``--order`` before any file."""
    if (rpm is not None or orders) and not output_only:
        raise click.UsageError("--rpm and --order take --output-only records (the orders of "
                               "a machine running while the structure is recorded)")
    if output_only:
        from modaltool.fitting.harmonics import known_orders

        known_orders(rpm, list(orders))
    if not (ringdown or from_command or output_only):
        return
    if excitation != "impact":
        raise click.UsageError("--excitation takes captures with a force, not --ringdown, "
                               "--command or --output-only records")
    if ringdown + from_command + output_only > 1:
        raise click.UsageError("give one of --ringdown, --command and --output-only (not "
                               "both together)")
    if picks or picks_out:
        raise click.UsageError("--picks and --picks-out take hammer captures or FRF files")
    if (stab_csv or plot_dir) and not output_only:
        raise click.UsageError("--stabilisation and --plot take hammer captures, FRF files "
                               "or --output-only records")
    if ssi and not output_only:
        raise click.UsageError("--ssi takes --output-only records")
    if references is not None and not output_only:
        raise click.UsageError("--references takes FRF files, captures or --output-only "
                               "records")


def _settings() -> dict:
    """The options of the running command as used (for the report), and where each came from."""
    ctx = click.get_current_context()
    # outputs, and the picks: a person's are named in the report's fit.picks, and the
    # automatic ones give the automatic report
    skip = {"files", "as_json", "jobs", "scheduler", "out", "out_dir", "stab_csv", "plot_dir",
            "picks", "picks_out"}
    opts, from_config = {}, []
    for name, value in ctx.params.items():
        if name in skip or (name in ("ringdown", "from_command", "output_only", "ssi", "rpm",
                                     "orders") and not value):
            continue  # the input kind is said by input_kind; a hammer report stays as it was
        opts[name] = list(value) if isinstance(value, tuple) else value
        if ctx.get_parameter_source(name) == click.core.ParameterSource.DEFAULT_MAP:
            from_config.append(name)
    root = ctx.find_root()
    cfg = root.params.get("config") or os.environ.get("MODALTOOL_CONFIG") if from_config else None
    return {"command": ctx.info_name, "options": opts, "from_config": sorted(from_config),
            "config": os.path.basename(cfg) if cfg else None}


def _fit_status(d) -> str:
    lines = [f"{d['file']}: {d['n_modes']} modes, {d['method']}, band {d['band_hz'][0]:.4g}-"
             f"{d['band_hz'][1]:.4g} Hz, fit error {d['fit_error']:.3g}"
             + (f" -> {d['output']}" if d["output"] else "")]
    if d.get("coherence"):  # the one coherence figure (measure/coherence.py), over the fit band
        from modaltool.measure.coherence import coherence_text

        lines.append("  " + coherence_text(d["coherence"]))
    lines += ["  " + line for line in table(d["table"]["rows"], d["table"]["header"]).split("\n")]
    cands = d.get("candidates") or []
    if cands:
        lines.append(f"  candidates, not modes ({len(cands)}; --near F reports one):")
        rows = [[f"{c['frequency_hz']:.4f}", f"{100 * c['damping_ratio']:.3f}",
                 "-" if c["mpc"] is None else f"{c['mpc']:.3f}", "; ".join(c["reasons"])]
                for c in cands]
        lines += ["  " + line for line in table(rows, ["f Hz", "damping %", "MPC", "why"]).split("\n")]
    harm = d.get("harmonics") or []
    if harm:
        lines.append("  harmonics, not modes: " + ", ".join(
            f"{h['frequency_hz']:.5g} Hz" + (f" ({h['source']})" if h.get("source") else "")
            + (" on a mode" if h.get("with_mode") else "") for h in harm))
    if d["figures"]:
        lines.append(f"  figures: {', '.join(d['figures'])}")
    return "\n".join(lines)


def _fit_row(path, d, err):
    if err is not None:
        return [path, "-", "-", "-", f"error (exit {err.exit_status})"]
    wc = d.get("worst_coherence")
    return [path, d["n_modes"], "-" if wc is None else f"{wc:.3f}", f"{d['fit_error']:.3g}", "ok"]


@click.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "out", required=True, type=click.Path(dir_okay=False),
              help="The page to write (.html: self-contained, opens offline).")
@click.option("--method", type=choice(FIT_METHODS), default="lscf", show_default=True,
              help="Pole estimator, as for fit.")
@click.option("--band", metavar="FMIN:FMAX", help="Band, Hz, as for fit.")
@click.option("--max-order", type=int, help="Highest model order, as for fit.")
@click.option("--references", metavar="auto|inputs|outputs|none|NAME,...",
              help="References of the poly-reference pLSCF, as for fit.")
@frf_options
@capture_options
@json_option
@handle_errors
def pick(file, out, method, band, max_order, references, estimator, exp_window, force_window,
         keep_all, threshold, pretrigger_s, frame_s, holdoff_s, as_json, **layout):
    """The stabilisation diagram as a page to pick the modes on; download picks.yaml there and
    run `modaltool fit FILE --picks picks.yaml`.

    The page shows the automatic pick selected; click poles to change it. Give the same
    options here as to the fit (band, method, FRF options): the picks belong to those FRFs.
    """
    from modaltool.jobs.pick import pick_file

    frf_opts = {"exp_window": parse_exp_window(exp_window), "force_window": force_window,
                "keep_all": keep_all, "threshold": threshold, "pretrigger_s": pretrigger_s,
                "frame_s": frame_s, "holdoff_s": holdoff_s}
    run_files(pick_file, [file], jobs=1, as_json=as_json, status=_pick_status,
              summary_header=["file", "status"], summary_row=lambda p, d, e: [p, "-"],
              out=out, inputs=[file], method=method, band=parse_band(band),
              max_order=max_order, estimator=estimator,
              frf_opts={k: v for k, v in frf_opts.items() if v is not None},
              layout=layout, references=parse_references(references))


def _pick_status(d) -> str:
    return (f"{d['file']}: {d['n_poles']} poles, {d['n_selected']} modes picked automatically "
            f"-> {d['output']}; open it in a browser, pick, download picks.yaml, then "
            f"`modaltool fit {d['file']} --picks picks.yaml`")
