"""The ``modaltool`` command line: click commands only — parse, one library call, write.

Errors are one line on stderr, ``Error: <file>: <what> (<what to do>)``, exit status 2 for bad
input, 1 for valid input with no result; ``--debug`` shows the traceback. Data-quality warnings go
to stderr, results to stdout, ``--json`` prints a machine-readable summary instead of the table.
"""
from __future__ import annotations

import functools
import json
import os
import sys
import warnings

import click

from . import __version__
from .errors import DataQualityWarning, ModaltoolError

CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


def _show_warning(message, category, filename, lineno, file=None, line=None):
    if issubclass(category, DataQualityWarning):
        click.echo(f"Warning: {message}", err=True)
    else:  # a programming warning: keep Python's form
        click.echo(warnings.formatwarning(message, category, filename, lineno, line), err=True,
                   nl=False)


def handle_errors(func):
    """Run a command; turn a ModaltoolError into one line and its exit status."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        ctx = click.get_current_context()
        debug = bool(ctx.find_root().params.get("debug"))
        with warnings.catch_warnings():
            warnings.simplefilter("always", DataQualityWarning)
            old = warnings.showwarning
            warnings.showwarning = _show_warning
            try:
                return func(*args, **kwargs)
            except ModaltoolError as exc:
                if debug:
                    raise
                click.echo(f"Error: {exc.message}", err=True)
                ctx.exit(exc.exit_status)
            except KeyboardInterrupt:
                click.echo("Error: interrupted", err=True)
                ctx.exit(130)
            finally:
                warnings.showwarning = old

    return wrapper


def json_option(func):
    """The ``--json`` flag shared by every command."""
    return click.option("--json", "as_json", is_flag=True,
                        help="Print a machine-readable JSON summary on stdout instead of the table.")(func)


def echo_json(obj) -> None:
    """Print ``obj`` as JSON on stdout."""
    click.echo(json.dumps(obj, indent=1, sort_keys=False, allow_nan=False))


def _command_tree(group) -> dict:
    """Command name -> option names (or a nested tree for a group), for config checking."""
    from .config import Options

    tree = {}
    for name, cmd in group.commands.items():
        if isinstance(cmd, click.Group):
            tree[name] = _command_tree(cmd)
            continue
        opts = Options()
        opts.shown = set()
        for p in cmd.params:
            if isinstance(p, click.Option) and p.name not in ("help",):
                for o in p.opts:  # not --no-X: its value would read inverted
                    if o.startswith("--"):
                        opts[o[2:].replace("-", "_")] = p.name
                        opts.shown.add(o[2:])
                opts.setdefault(p.name, p.name)
        tree[name] = opts
    return tree


def _load_lab_config(ctx, param, value):
    """``--config`` callback: the lab's defaults become click's default_map."""
    if not value:
        return value
    from .config import check_config, load_config

    try:
        ctx.default_map = check_config(load_config(value), _command_tree(ctx.command), value)
    except ModaltoolError as exc:
        if ctx.params.get("debug"):
            raise
        click.echo(f"Error: {exc.message}", err=True)
        ctx.exit(exc.exit_status)
    return value


def _terminate(signum, frame):  # pragma: no cover - exercised by the kill test in a subprocess
    raise SystemExit(128 + signum)


@click.group(context_settings=CONTEXT)
@click.version_option(__version__, prog_name="modaltool")
@click.option("--debug", is_flag=True, is_eager=True, help="Show the full traceback on errors.")
@click.option("--config", type=click.Path(dir_okay=False), envvar="MODALTOOL_CONFIG",
              callback=_load_lab_config,
              help="Lab configuration (YAML): default options per command; also "
                   "MODALTOOL_CONFIG. Command-line options override it.")
def main(debug, config):
    """Experimental modal analysis and vibration-control design for bump-tested structures.

    \b
    Typical use:
      modaltool info bump.h5              what is in a capture, hit by hit
      modaltool frf bump.h5 -o frf.h5     FRFs and coherence
      modaltool fit bump.h5 -o report.yaml  modes: frequency, damping, modal mass, shape
      modaltool shaper --zvd report.yaml  an input shaper for the dominant mode
    """
    import signal

    # SIGTERM unwinds like Ctrl-C, so a write in progress removes its temporary file
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _terminate)


# ---------------------------------------------------------------------------------------------
# shared options


def layout_options(func):
    """Options that say where the data are in files of other layouts (DESIGN.md §4.1, §4.2)."""
    opts = [
        click.option("--force", "force", metavar="PATH",
                     help="HDF5 dataset (or CSV column) holding the hammer force."),
        click.option("--response", "response", metavar="PATH", multiple=True,
                     help="HDF5 dataset of one response channel (repeatable)."),
        click.option("--fs", type=float, metavar="HZ", help="Sample rate, Hz, when the file has none."),
        click.option("--fs-attr", metavar="NAME", help="HDF5 attribute holding the sample rate, Hz."),
        click.option("--force-column", metavar="NAME", help="CSV column of the force (default 'force')."),
    ]
    for o in reversed(opts):
        func = o(func)
    return func


def trigger_options(func):
    """Hit segmentation options."""
    opts = [
        click.option("--threshold", type=float, metavar="N",
                     help="Trigger level on the force, N (default: 10 % of the largest hit)."),
        click.option("--pretrigger", "pretrigger_s", type=float, metavar="S",
                     help="Time kept before each trigger, s (default 2 % of the frame, ≤ 0.05 s)."),
        click.option("--frame", "frame_s", type=float, metavar="S",
                     help="Frame length per hit, s (default: the time between hits)."),
        click.option("--holdoff", "holdoff_s", type=float, default=0.5, show_default=True,
                     metavar="S", help="Trigger re-arm time, s."),
    ]
    for o in reversed(opts):
        func = o(func)
    return func


def frf_options(func):
    """FRF estimation options."""
    opts = [
        click.option("--estimator", type=click.Choice(["H1", "H2", "Hv"]), default="H1",
                     show_default=True, help="H1 = Gfx/Gff, H2 = Gxx/Gxf, Hv = geometric mean."),
        click.option("--exp-window", default="auto", show_default=True, metavar="auto|off|TAU_S",
                     help="Exponential window: only when the response has not decayed (auto), "
                          "never (off), or with this time constant in s."),
        click.option("--force-window/--no-force-window", default=True, show_default=True,
                     help="Apply the force window (a box around the pulse, cosine tapers)."),
        click.option("--keep-all", is_flag=True, help="Keep hits that fail the quality checks."),
    ]
    for o in reversed(opts):
        func = o(func)
    return func


def _exp_window(value: str):
    if value in ("auto", "off"):
        return value
    try:
        return float(value)
    except ValueError:
        raise click.BadParameter("must be auto, off or a time constant in s",
                                 param_hint="--exp-window") from None


def _table(rows, header) -> str:
    """Plain text table, columns left-aligned."""
    rows = [[str(c) for c in r] for r in rows]
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h)
              for i, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip()]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# info, frf, simulate


@main.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@layout_options
@trigger_options
@json_option
@handle_errors
def info(files, as_json, **opts):
    """What is in a capture or FRF file, and what the hit QA found.

    Prints the sample rate, duration, channels and units, and for each hit its peak force,
    pulse width and quality flags (double hit, overload, force outlier).
    """
    from .pipeline import describe

    worst = 0
    for path in files:
        try:
            d = describe(path, **opts)
        except ModaltoolError as exc:
            if len(files) == 1:
                raise
            click.echo(f"Error: {exc.with_file(path).message}", err=True)
            worst = max(worst, exc.exit_status)
            continue
        if as_json:
            echo_json(d)
            continue
        if d["kind"] == "uff":  # a Universal File: its datasets (io/uff.py)
            from .io.uff import describe_lines

            click.echo("\n".join(describe_lines(d)))
            continue
        if d["kind"] == "frf":
            click.echo(f"{d['file']}: FRF set, {d['estimator']} {d['quantity']} [{d['unit']}] "
                       f"over {d['n_averages']} averages")
            click.echo(f"  {d['n_lines']} lines, {d['band_hz'][0]:.4g}-{d['band_hz'][1]:.4g} Hz "
                       f"(df {d['df_hz']:.4g} Hz); min coherence {d['min_coherence']:.3f}")
            click.echo(f"  outputs: {', '.join(d['outputs'])}; inputs: {', '.join(d['inputs'])}")
            continue
        f = d["force"]
        click.echo(f"{d['file']}: capture, {d['sample_rate_hz']:g} Hz, {d['duration_s']:.6g} s "
                   f"({d['n_samples']} samples)")
        click.echo(f"  force    {f['name']} [{f['unit']}]")
        click.echo("  response " + ", ".join(f"{c['name']} [{c['unit']}]" for c in d["channels"]))
        rows = [[h["hit"], f"{h['start_s']:.3f}", f"{h['peak_force_n']:.4g}",
                 f"{h['pulse_width_s'] * 1e3:.2f}", "; ".join(h["flags"]) or "ok"]
                for h in d["hits"]]
        click.echo(f"  hits (frame {d['frame_s']:.4g} s):")
        click.echo("\n".join("    " + line for line in
                             _table(rows, ["hit", "start s", "peak N", "width ms", "QA"]).split("\n")))
        for h in d["hits_dropped"]:
            click.echo(f"    dropped: hit at {h['start_s']:.3f} s: {h['reason']}")
        click.echo(f"  {d['usable_hits']} of {len(d['hits'])} hits usable")
    if worst:
        click.get_current_context().exit(worst)


def jobs_option(func):
    """``--jobs N``: worker processes for many files."""
    return click.option("--jobs", type=click.IntRange(min=1), default=1, show_default=True,
                        help="Worker processes when several files are given.")(func)


def run_files(func, files, *, jobs: int, as_json: bool, status, summary_header, summary_row,
              **kwargs) -> None:
    """Run ``func(file, **kwargs)`` over many files (modaltool.batch.run_many) and report.

    Per file: its warnings (``Warning: <file>: ...``), then an error line or ``status(value)``
    (one line), or with ``--json`` one JSON object per line. With several files, a summary
    table closes the run. One bad file never stops the rest; the exit status is the worst.
    """
    from .batch import run_many

    worst, rows = 0, []
    for o in run_many(func, files, jobs=jobs, progress=not as_json, **kwargs):
        for w in o.warnings:
            click.echo(f"Warning: {o.item}: {w}", err=True)
        if o.error is not None:
            click.echo(f"Error: {o.error.message}", err=True)
            worst = max(worst, o.exit_status)
            rows.append(summary_row(o.item, None, o.error))
            if as_json:
                click.echo(json.dumps({"file": str(o.item), "status": "error",
                                       "exit_status": o.exit_status, "error": o.error.message},
                                      allow_nan=False))
            continue
        rows.append(summary_row(o.item, o.value, None))
        if as_json:
            row = {k: v for k, v in o.value.items() if k != "table"}  # the text table
            click.echo(json.dumps(dict(row, status="ok"), allow_nan=False))
        else:
            click.echo(status(o.value))
    if len(files) > 1 and not as_json:
        click.echo("")
        click.echo(_table(rows, summary_header))
    if worst:
        click.get_current_context().exit(worst)


def _distinct_outputs(files, out, out_dir, suffix, what, extra=()) -> None:
    """Refuse a run where two outputs are one file (two inputs with the same stem in
    --out-dir, or -o and --stabilisation alike) before anything is computed or written."""
    from .atomic import check_distinct_outputs
    from .pipeline import output_for

    check_distinct_outputs([(output_for(f, out, out_dir, suffix), f"{what} {f}") for f in files]
                           + list(extra))


def _frf_status(d) -> str:
    lines = [f"{d['file']}: wrote {d['output']}: {len(d['outputs'])} outputs x {len(d['inputs'])} "
             f"input, {d['n_lines']} lines {d['band_hz'][0]:.4g}-{d['band_hz'][1]:.4g} Hz, "
             f"{d['estimator']} {d['quantity']} over {d['n_averages']} hits"]
    band = d.get("excited_band_hz")
    if band:
        lines.append(f"  excited band {band[0]:.4g}-{band[1]:.4g} Hz, min coherence there "
                     f"{d['min_coherence_in_band']:.3f}")
    if d.get("exponential_tau_s"):
        lines.append(f"  exponential window tau {d['exponential_tau_s']:.4g} s "
                     "(the fit removes its damping)")
    return "\n".join(lines)


def _frf_row(path, d, err):
    if err is not None:
        return [path, "-", "-", "-", f"error (exit {err.exit_status})"]
    coh = d.get("min_coherence_in_band")
    return [path, d["n_averages"], len(d["hits_rejected"] or []),
            "-" if coh is None else f"{coh:.3f}", "ok"]


@main.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("-o", "--output", "out", type=click.Path(dir_okay=False),
              help="FRF file to write (.h5, .uff); one input file.")
@click.option("--out-dir", type=click.Path(file_okay=False),
              help="Folder for the FRF files, one <stem>.frf.h5 per input.")
@click.option("--form", type=click.Choice(["accelerance", "mobility", "receptance"]),
              default="accelerance", show_default=True, help="FRF form to store.")
@click.option("--merge", is_flag=True,
              help="Roving hammer: one capture per hammer point, the same sensors; write one FRF "
                   "file with every hammer point as an input (then `modaltool fit` it).")
@frf_options
@trigger_options
@layout_options
@jobs_option
@json_option
@handle_errors
def frf(files, out, out_dir, form, merge, estimator, exp_window, force_window, keep_all, jobs,
        as_json, **opts):
    """FRFs and coherence of captures, averaged over their usable hits.

    One file: -o OUT. Several: --out-dir DIR (one <stem>.frf.h5 each), a status line per file
    and a summary table; one bad file does not stop the others, the exit status is the worst.
    Several captures of a roving-hammer test: --merge -o OUT gives one FRF set with each
    hammer point as an input.
    """
    from .pipeline import frf_job, merged_frf_job

    if merge:
        if not out or out_dir:
            raise click.UsageError("--merge writes one FRF file: give -o FILE")
        d = merged_frf_job(list(files), out=out, estimator=estimator,
                           exp_window=_exp_window(exp_window), force_window=force_window,
                           keep_all=keep_all, form=form, **opts)
        if as_json:
            echo_json(d)
        else:
            click.echo(f"wrote {out}: {len(d['outputs'])} output(s) x {len(d['inputs'])} hammer "
                       f"points ({', '.join(d['inputs'])}), {d['n_lines']} lines, "
                       f"{d['estimator']} over at least {d['n_averages']} hits")
        return
    if bool(out) == bool(out_dir):
        raise click.UsageError("give -o FILE (one input) or --out-dir DIR")
    if out and len(files) > 1:
        raise click.UsageError("-o takes one input file; use --out-dir for several")
    if out_dir and not os.path.isdir(out_dir):
        raise click.UsageError(f"--out-dir {out_dir}: folder does not exist")
    _distinct_outputs(files, out, out_dir, ".frf.h5", "the FRFs of")
    run_files(frf_job, files, jobs=jobs, as_json=as_json, status=_frf_status,
              summary_header=["file", "hits used", "rejected", "min coherence", "status"],
              summary_row=_frf_row, out=out, out_dir=out_dir, inputs=list(files),
              estimator=estimator, exp_window=_exp_window(exp_window), force_window=force_window,
              keep_all=keep_all, form=form, **opts)


@main.command()
@click.argument("model", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "out", required=True, type=click.Path(dir_okay=False),
              help="Capture file to write (.h5 or .csv).")
@click.option("--hits", "n_hits", type=int, default=5, show_default=True, help="Number of hits.")
@click.option("--fs", type=float, default=1024.0, show_default=True, help="Sample rate, Hz.")
@click.option("--frame", "frame_s", type=float, metavar="S",
              help="Time between hits, s (default: long enough for the slowest mode to decay).")
@click.option("--pulse", "pulse_ms", type=float, default=4.0, show_default=True,
              help="Half-sine hammer pulse width, ms.")
@click.option("--peak-force", type=float, default=300.0, show_default=True, help="Peak force, N.")
@click.option("--noise-force", type=float, default=0.0, show_default=True,
              help="RMS noise on the force, N.")
@click.option("--noise-response", type=float, default=0.0, show_default=True,
              help="RMS noise on each response, m/s².")
@click.option("--double-hit", type=int, metavar="HIT", help="Give this hit a second pulse.")
@click.option("--overload", metavar="CHANNEL", help="Let this response channel clip in one hit.")
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed.")
@json_option
@handle_errors
def simulate(model, out, n_hits, fs, frame_s, pulse_ms, peak_force, noise_force, noise_response,
             double_hit, overload, seed, as_json):
    """A synthetic bump test of the modal model in MODEL (a modal report), written to OUT.

    `simulate` and `fit` are inverses: `modaltool fit OUT` recovers MODEL.
    """
    from .pipeline import simulate_file

    cap = simulate_file(model, out, n_hits=n_hits, fs=fs, frame_s=frame_s,
                        pulse_s=pulse_ms * 1e-3, peak_force=peak_force, noise_force=noise_force,
                        noise_response=noise_response, double_hit=double_hit,
                        overload=overload, seed=seed)
    summary = {"model": str(model), "output": str(out), "sample_rate_hz": cap.fs,
               "n_hits": n_hits, "duration_s": cap.duration,
               "channels": [c.name for c in cap.response_channels]}
    if as_json:
        echo_json(summary)
    else:
        click.echo(f"wrote {out}: {n_hits} hits, {cap.duration:.6g} s at {cap.fs:g} Hz, "
                   f"force {cap.force_channel.name}, response {', '.join(summary['channels'])}")


# ---------------------------------------------------------------------------------------------
# fit


def _parse_band(value):
    if value is None:
        return None
    try:
        lo, hi = (float(x) for x in value.replace(",", ":").split(":"))
    except ValueError:
        raise click.BadParameter("must be FMIN:FMAX in Hz, e.g. 5:200", param_hint="--band") from None
    return (lo, hi)


def _parse_near(value):
    if value is None:
        return None
    try:
        return [float(x) for x in value.split(",") if x.strip()]
    except ValueError:
        raise click.BadParameter("must be frequencies in Hz, e.g. 15,41.5", param_hint="--near") from None


@main.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("-o", "--output", "out", type=click.Path(dir_okay=False),
              help="Modal report to write (.yaml); one input file only.")
@click.option("--out-dir", type=click.Path(file_okay=False),
              help="Folder for the reports, one <stem>.report.yaml per input.")
@click.option("--method", type=click.Choice(["lscf", "rfp"]), default="lscf", show_default=True,
              help="Pole estimator: pLSCF (PolyMAX) or global rational-fraction polynomial.")
@click.option("--band", metavar="FMIN:FMAX",
              help="Band to fit, Hz (default: the excited band where coherence is good; for an "
                   "FRF file its whole range).")
@click.option("--n-modes", type=int, help="Keep the N most significant modes.")
@click.option("--near", metavar="F1,F2,...", help="Keep the stable pole nearest each frequency, Hz.")
@click.option("--max-order", type=int, help="Highest model order (default: from the peak count).")
@click.option("--stabilisation", "stab_csv", type=click.Path(dir_okay=False),
              help="Write the stabilisation diagram as CSV (one input file only).")
@click.option("--plot", "plot_dir", type=click.Path(file_okay=False, exists=True), metavar="DIR",
              help="Write the standard figures (hits, FRF, stabilisation, overlay) as "
                   "<stem>.<figure>.png into this folder.")
@frf_options
@trigger_options
@layout_options
@jobs_option
@json_option
@handle_errors
def fit(files, out, out_dir, method, band, n_modes, near, max_order, stab_csv, plot_dir, estimator,
        exp_window, force_window, keep_all, threshold, pretrigger_s, frame_s, holdoff_s, jobs,
        as_json, **layout):
    """Modes of captures or FRF files: frequency, damping, modal mass, shape — automatically.

    FILE is a capture (the FRF step runs with its defaults) or an FRF file. The table of modes
    is printed; the report is written only with -o (one file) or --out-dir (one report per
    file). Several files: one failing does not stop the others; the exit status is the worst.
    """
    from .fitting.files import fit_job

    if out and out_dir:
        raise click.UsageError("give -o or --out-dir, not both")
    if (out or stab_csv) and len(files) > 1:
        raise click.UsageError("-o and --stabilisation take one input file; use --out-dir")
    if out_dir and not os.path.isdir(out_dir):
        raise click.UsageError(f"--out-dir {out_dir}: folder does not exist")
    _distinct_outputs(files, out, out_dir, ".report.yaml", "the report of",
                      extra=[(stab_csv, "the stabilisation diagram")])
    band_t, near_l = _parse_band(band), _parse_near(near)
    frf_opts = {"exp_window": _exp_window(exp_window), "force_window": force_window,
                "keep_all": keep_all, "threshold": threshold, "pretrigger_s": pretrigger_s,
                "frame_s": frame_s, "holdoff_s": holdoff_s}
    frf_opts = {k: v for k, v in frf_opts.items() if v is not None}
    run_files(fit_job, files, jobs=jobs, as_json=as_json, status=_fit_status,
              summary_header=["file", "modes", "worst coherence", "fit error", "status"],
              summary_row=_fit_row, out=out, out_dir=out_dir, inputs=list(files),
              stab_csv=stab_csv, plot_dir=plot_dir, settings=_settings(),
              method=method, band=band_t, n_modes=n_modes, near=near_l, max_order=max_order,
              estimator=estimator, frf_opts=frf_opts, layout=layout)


def _settings() -> dict:
    """The options of the running command as used (for the report), and where each came from."""
    ctx = click.get_current_context()
    skip = {"files", "as_json", "jobs", "out", "out_dir", "stab_csv", "plot_dir"}
    opts, from_config = {}, []
    for name, value in ctx.params.items():
        if name in skip:
            continue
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
    lines += ["  " + line for line in _table(d["table"]["rows"], d["table"]["header"]).split("\n")]
    if d["figures"]:
        lines.append(f"  figures: {', '.join(d['figures'])}")
    return "\n".join(lines)


def _fit_row(path, d, err):
    if err is not None:
        return [path, "-", "-", "-", f"error (exit {err.exit_status})"]
    wc = d.get("worst_coherence")
    return [path, d["n_modes"], "-" if wc is None else f"{wc:.3f}", f"{d['fit_error']:.3g}", "ok"]


def lobes_options(func):
    """Cutting and spindle options shared by ``lobes`` and ``plot lobes``."""
    opts = [
        click.option("--kf", type=float, metavar="N_PER_M2",
                     help="Cutting coefficient (oriented model), N/m²."),
        click.option("--flutes", type=int, default=1, show_default=True, help="Number of teeth."),
        click.option("--model", type=click.Choice(["oriented", "milling"]), default="oriented",
                     show_default=True, help="Oriented (1-D) or Altintas–Budak milling model."),
        click.option("--kt", type=float, metavar="N_PER_M2",
                     help="Tangential cutting coefficient (milling), N/m²."),
        click.option("--kr", type=float, default=0.3, show_default=True,
                     help="Radial/tangential ratio (milling)."),
        click.option("--radial-immersion", type=float, default=1.0, show_default=True,
                     help="a_e/D (1 = slotting), milling."),
        click.option("--up/--down", "up", default=False, help="Up or down milling (default down)."),
        click.option("--y", "y_source", type=click.Path(dir_okay=False), metavar="FILE",
                     help="Report or FRF file for the y direction (milling; default: same as x)."),
        click.option("--rpm", metavar="MIN:MAX", help="Spindle-speed range, rpm."),
    ]
    for o in reversed(opts):
        func = o(func)
    return func


# ---- design commands: shaper, tmd, notch, lobes, estimate (design helper) ----------------------

def _range_opt(value, what):
    """'A:B' -> (A, B) floats, for --band and --rpm."""
    if value is None:
        return None
    from .errors import InputError

    try:
        a, b = (float(x) for x in str(value).split(":"))
    except ValueError:
        raise InputError(f"{what} must be MIN:MAX, got {value!r}", hint="e.g. 12:18") from None
    return a, b


def _write_design_yaml(out, obj, inputs):
    from .atomic import atomic_output
    from .report import yaml_text

    text = yaml_text(obj)
    with atomic_output(out, inputs=inputs) as tmp:
        tmp.write_text(text, encoding="utf-8")


def _emit_design(result, table, out, inputs, as_json):
    d = result if isinstance(result, dict) else result.to_dict()
    if out:
        _write_design_yaml(out, d, inputs)
    if as_json:
        echo_json(d)
    else:
        click.echo(table)
        if out:
            click.echo(f"wrote {out}")


@main.command()
@click.argument("reports", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--zv", "stype", flag_value="zv", help="Zero vibration (2 impulses).")
@click.option("--zvd", "stype", flag_value="zvd", help="ZV-derivative (3 impulses; default for one report).")
@click.option("--zvdd", "stype", flag_value="zvdd", help="ZVDD (4 impulses).")
@click.option("--mzv", "stype", flag_value="mzv", help="Modified ZV (Klipper's MZV).")
@click.option("--ei", "stype", flag_value="ei", help="Extra-insensitive (Singhose), V = --vtol.")
@click.option("--2hei", "stype", flag_value="2hei", help="Two-hump EI.")
@click.option("--3hei", "stype", flag_value="3hei", help="Three-hump EI.")
@click.option("--si", "stype", flag_value="si",
              help="Specified insensitivity over --band/--spread (default for several reports).")
@click.option("--negative", is_flag=True, help="UM-ZV: unity-magnitude ZV with negative impulses (warns).")
@click.option("--mode", "modes", type=int, multiple=True,
              help="Mode number in the report (1 = lowest); repeat for a convolved multi-mode shaper. "
                   "Default: the dominant mode.")
@click.option("--vtol", type=float, default=0.05, show_default=True,
              help="Tolerable residual vibration (EI family, SI, insensitivity).")
@click.option("--band", metavar="FMIN:FMAX", help="SI band, Hz.")
@click.option("--spread", metavar="PCT", help="SI half-width ±PCT % around the mode(s) (default ±10 % "
              "for one report).")
@click.option("--servo-period", type=float, metavar="S",
              help="Controller tick, s: impulses on its grid, amplitudes re-solved.")
@click.option("--apply", "apply_path", type=click.Path(dir_okay=False), metavar="TRAJ.csv",
              help="Shape this trajectory (time column + axes); needs -o SHAPED.csv.")
@click.option("-o", "--output", "out", type=click.Path(dir_okay=False),
              help="Write the design as YAML (or, with --apply, the shaped trajectory CSV).")
@json_option
@handle_errors
def shaper(reports, stype, negative, modes, vtol, band, spread, servo_period, apply_path, out,
           as_json):
    """Input shaper for the dominant mode(s) of one or several modal reports.

    With several reports (payloads, postures) one shaper is made robust over the span of their
    modes (SI by default) and the residual vibration each report's mode sees is tabulated.
    """
    from .design import design_shaper
    from .design.tables import shaper_table
    from .errors import InputError
    from .report import read_report

    if negative:
        if stype is not None:
            raise InputError("--negative selects UM-ZV; do not combine it with another type")
        stype = "um-zv"
    models = [read_report(p) for p in reports]
    sp = None
    if spread is not None:
        try:
            sp = float(str(spread).strip().lstrip("±+").rstrip("%")) / 100.0
        except ValueError:
            raise InputError(f"--spread must be a percentage such as 15, got {spread!r}") from None
    design = design_shaper(models if len(models) > 1 else models[0], stype, modes=modes or None,
                           vtol=vtol, band_hz=_range_opt(band, "--band"), spread=sp,
                           servo_period_s=servo_period, allow_negative=negative,
                           names=list(reports))
    if apply_path:
        from .design.trajectory import shape_trajectory_file

        if not out:
            raise InputError("--apply needs -o SHAPED.csv", file=apply_path)
        from .atomic import check_output_path

        check_output_path(out, list(reports) + [apply_path])
        info = shape_trajectory_file(design.shaper, apply_path, out)
        d = design.to_dict()
        d["applied"] = info
        if as_json:
            echo_json(d)
        else:
            click.echo(shaper_table(design))
            click.echo(f"shaped {apply_path} -> {out} ({info['samples_in']} -> "
                       f"{info['samples_out']} samples)")
        return
    _emit_design(design, None if as_json else shaper_table(design), out, reports, as_json)


@main.command()
@click.argument("report", type=click.Path(dir_okay=False))
@click.option("--mass", type=float, metavar="KG", help="Absorber mass, kg.")
@click.option("--mass-ratio", type=float, metavar="MU", help="Absorber mass / modal mass.")
@click.option("--mode", type=int, help="Mode number in the report (1 = lowest; default the dominant).")
@click.option("--modal-mass", type=float, metavar="KG", help="Modal mass of the mode, kg (overrides the report).")
@click.option("--method", type=click.Choice(["damped", "den-hartog", "hinf", "h2", "sadek"]),
              default="damped", show_default=True,
              help="damped: numerical H∞ optimum for the damped primary; hinf: exact H∞ "
                   "(undamped primary); h2: Warburton; sadek: Sadek 1997.")
@click.option("-o", "--output", "out", type=click.Path(dir_okay=False), help="Write the design as YAML.")
@json_option
@handle_errors
def tmd(report, mass, mass_ratio, mode, modal_mass, method, out, as_json):
    """Tuned mass damper for one mode, with the Den Hartog values for reference.

    ζ_a is referenced to the absorber's own frequency (c = 2 ζ_a m ω_a).
    """
    from .design import design_tmd
    from .design.tables import tmd_table
    from .report import read_report

    d = design_tmd(read_report(report), mass_kg=mass, mass_ratio=mass_ratio, method=method,
                   mode=mode, modal_mass_kg=modal_mass, name=report)
    _emit_design(d, None if as_json else tmd_table(d), out, [report], as_json)


@main.command()
@click.argument("report", type=click.Path(dir_okay=False))
@click.option("--fs", type=float, required=True, metavar="HZ", help="Controller sample rate, Hz.")
@click.option("--depth-db", type=float, default=20.0, show_default=True, help="Notch depth, dB.")
@click.option("--width-hz", type=float, metavar="W", help="Notch width, Hz (ζ_p = W/(2 f)); default ζ_p 0.1.")
@click.option("--mode", "modes", type=int, multiple=True, help="Mode number (1 = lowest); repeatable.")
@click.option("--crossover-hz", type=float, help="Report the phase the notches add here, Hz.")
@click.option("-o", "--output", "out", type=click.Path(dir_okay=False), help="Write the design as YAML.")
@json_option
@handle_errors
def notch(report, fs, depth_db, width_hz, modes, crossover_hz, out, as_json):
    """Notch biquads (continuous and bilinear, prewarped) for the modes of a report."""
    from .design import design_notch
    from .design.tables import notch_table
    from .report import read_report

    d = design_notch(read_report(report), fs=fs, depth_db=depth_db, width_hz=width_hz,
                     modes=modes or None, crossover_hz=crossover_hz, name=report)
    _emit_design(d, None if as_json else notch_table(d), out, [report], as_json)


def _lobes_source(path):
    from pathlib import Path

    if Path(path).suffix.lower() in (".yaml", ".yml"):
        from .report import read_report

        return read_report(path)
    from .io import read_frf

    return read_frf(path)


@main.command()
@click.argument("source", type=click.Path(dir_okay=False), metavar="REPORT|FRF.h5")
@lobes_options
@click.option("--csv", "csv_out", type=click.Path(dir_okay=False), help="Write the lobes as CSV.")
@click.option("-o", "--output", "out", type=click.Path(dir_okay=False), help="Write the result as YAML.")
@json_option
@handle_errors
def lobes(source, kf, flutes, model, kt, kr, radial_immersion, up, y_source, rpm, csv_out, out,
          as_json):
    """Chatter stability lobes from a modal report or a measured FRF file."""
    from .design import lobes_csv, stability_lobes
    from .design.tables import lobes_table

    inputs = [source] + ([y_source] if y_source else [])
    from .atomic import check_distinct_outputs, check_output_path

    check_distinct_outputs([(csv_out, "--csv"), (out, "-o")])
    for o in (csv_out, out):  # both refused before either is written
        if o:
            check_output_path(o, inputs)
    r = stability_lobes(_lobes_source(source), kf=kf, flutes=flutes, model=model, kt=kt, kr=kr,
                        radial_immersion=radial_immersion, milling="up" if up else "down",
                        rpm=_range_opt(rpm, "--rpm"),
                        y_target=_lobes_source(y_source) if y_source else None, name=source)
    if csv_out:
        from .atomic import atomic_output

        with atomic_output(csv_out, inputs=inputs) as tmp:
            tmp.write_text(lobes_csv(r), encoding="utf-8")
    _emit_design(r, None if as_json else lobes_table(r), out, inputs, as_json)


@main.group(context_settings=CONTEXT)
def estimate():
    """First-principles planning estimates: two-mass drive, cantilever beam."""


@estimate.command("two-mass")
@click.option("--m1", type=float, help="Motor-side mass, kg.")
@click.option("--m2", type=float, help="Load-side mass, kg.")
@click.option("--j1", type=float, help="Motor-side inertia, kg·m² (instead of --m1).")
@click.option("--j2", type=float, help="Load-side inertia, kg·m² (instead of --m2).")
@click.option("--k", "k", type=float, required=True, help="Stiffness, N/m (N·m/rad with --j1/--j2).")
@json_option
@handle_errors
def estimate_two_mass_cmd(m1, m2, j1, j2, k, as_json):
    """Antiresonance √(k/m2) and resonance √(k(m1+m2)/(m1 m2)) of a two-mass drive."""
    from .design import estimate_two_mass
    from .design.tables import estimate_table
    from .errors import InputError

    rotary = j1 is not None or j2 is not None
    if rotary and (m1 is not None or m2 is not None):
        raise InputError("give masses (--m1 --m2) or inertias (--j1 --j2), not both")
    a, b = (j1, j2) if rotary else (m1, m2)
    if a is None or b is None:
        raise InputError("give both sides: --m1 and --m2 (or --j1 and --j2)")
    d = estimate_two_mass(a, b, k, rotary=rotary)
    _emit_design(d, None if as_json else estimate_table(d), None, (), as_json)


@estimate.command("cantilever")
@click.option("--length", type=float, required=True, help="Free length, m.")
@click.option("--width", type=float, help="Section width, m.")
@click.option("--height", type=float, help="Section height (bending direction), m.")
@click.option("--diameter", type=float, help="Round section diameter, m.")
@click.option("--wall", type=float, help="Tube wall thickness, m.")
@click.option("--material", type=click.Choice(["aluminium", "steel"]), default="aluminium",
              show_default=True, help="aluminium: E 70 GPa, ρ 2700; steel: E 210 GPa, ρ 7850.")
@click.option("--E", "E", type=float, help="Young's modulus, Pa (overrides the material).")
@click.option("--rho", type=float, help="Density, kg/m³ (overrides the material).")
@click.option("--modes", "n_modes", type=int, default=3, show_default=True, help="Number of modes.")
@json_option
@handle_errors
def estimate_cantilever_cmd(length, width, height, diameter, wall, material, E, rho, n_modes,
                            as_json):
    """Bending frequencies of a clamped-free Euler-Bernoulli beam."""
    from .design import estimate_cantilever
    from .design.tables import estimate_table

    d = estimate_cantilever(length, width_m=width, height_m=height, diameter_m=diameter,
                            wall_m=wall, material=material, youngs_modulus_pa=E,
                            density_kg_m3=rho, n_modes=n_modes)
    _emit_design(d, None if as_json else estimate_table(d), None, (), as_json)


# ---- plot, record (plot helper) ---------------------------------------------------------------


def figure_options(func):
    """``-o FIG``, ``--dpi``, ``--size`` of every ``plot`` command."""
    opts = [
        click.option("-o", "--output", "out", required=True, type=click.Path(dir_okay=False),
                     help="Figure to write; the format by its suffix: .png, .svg or .pdf."),
        click.option("--dpi", type=float, default=150.0, show_default=True,
                     help="Resolution of a PNG, dots per inch."),
        click.option("--size", metavar="WxH", help="Figure size in inches, e.g. 10x6 "
                     "(default: from the number of panels)."),
    ]
    for o in reversed(opts):
        func = o(func)
    return func


def _save_plot(fig, out, dpi, size, inputs, as_json, what):
    from .plots import save_figure

    save_figure(fig, out, dpi=dpi, size=size, inputs=inputs)
    if as_json:
        echo_json({"output": str(out), "figure": what, "inputs": [str(p) for p in inputs],
                   "axes": len(fig.axes), "size_in": [float(x) for x in fig.get_size_inches()],
                   "dpi": dpi})
    else:
        click.echo(f"wrote {out}")


def _plot_frf_opts(exp_window, force_window, keep_all, **trig):
    opts = {"exp_window": _exp_window(exp_window), "force_window": force_window,
            "keep_all": keep_all}
    opts.update({k: v for k, v in trig.items() if v is not None})
    return opts


@main.group(context_settings=CONTEXT)
def plot():
    """Figures: hits, FRFs, fit overlay, stabilisation diagram, shaper, TMD, stability lobes.

    \b
    The format follows the suffix of -o (.png, .svg, .pdf); --dpi and --size WxH (inches).
      modaltool plot hits bump.h5 -o hits.png
      modaltool plot frf bump.h5 --estimator H1 --estimator H2 -o frf.png
      modaltool plot fit report.yaml --data bump.h5 -o overlay.png
      modaltool plot stabilisation report.yaml --data bump.h5 -o stab.svg
      modaltool plot shaper report.yaml --zv --zvd --ei -o shaper.png
    """


@plot.command("hits")
@click.argument("capture", type=click.Path(dir_okay=False))
@figure_options
@click.option("--channel", "channels", multiple=True, metavar="NAME",
              help="Response channel to draw (repeatable; default all).")
@click.option("--exp-window", default="auto", show_default=True, metavar="auto|off|TAU_S",
              help="Exponential window drawn: as the FRF step chooses it, none, or this τ in s.")
@click.option("--keep-all", is_flag=True, help="Draw flagged hits as kept.")
@trigger_options
@layout_options
@json_option
@handle_errors
def plot_hits_cmd(capture, out, dpi, size, channels, exp_window, keep_all, as_json, **opts):
    """Force and responses hit by hit: trigger, windows, rejected hits with their reason."""
    from .atomic import check_output_path
    from .plots.files import hits_figure

    check_output_path(out, [capture])
    fig = hits_figure(capture, tau_s=_exp_window(exp_window), keep_all=keep_all,
                      channels=list(channels) or None, **opts)
    _save_plot(fig, out, dpi, size, [capture], as_json, "hits")


@plot.command("frf")
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@figure_options
@click.option("--estimator", "estimators", type=click.Choice(["H1", "H2", "Hv"]), multiple=True,
              help="Estimator for captures; repeat to overlay several (default H1).")
@click.option("--label", "labels", multiple=True,
              help="Legend label per curve set, in order (default: estimator and file).")
@click.option("--form", type=click.Choice(["accelerance", "mobility", "receptance"]),
              default="accelerance", show_default=True, help="FRF form drawn.")
@click.option("--channel", "channels", multiple=True, metavar="NAME",
              help="Output channel to draw (repeatable; default all).")
@click.option("--xscale", type=click.Choice(["auto", "log", "linear"]), default="auto",
              show_default=True, help="Frequency axis (auto: log for a band wider than 30:1).")
@click.option("--band", metavar="FMIN:FMAX", help="Frequency range drawn, Hz.")
@click.option("--exp-window", default="auto", show_default=True, metavar="auto|off|TAU_S",
              help="Exponential window for captures.")
@click.option("--force-window/--no-force-window", default=True, show_default=True,
              help="Force window for captures.")
@click.option("--keep-all", is_flag=True, help="Keep hits that fail the quality checks.")
@trigger_options
@layout_options
@json_option
@handle_errors
def plot_frf_cmd(files, out, dpi, size, estimators, labels, form, channels, xscale, band,
                 exp_window, force_window, keep_all, threshold, pretrigger_s, frame_s, holdoff_s,
                 as_json, **layout):
    """FRF magnitude (dB), phase and coherence per channel; several files or estimators overlaid."""
    from .atomic import check_output_path
    from .plots.files import frf_figure

    check_output_path(out, files)
    frf_opts = _plot_frf_opts(exp_window, force_window, keep_all, threshold=threshold,
                              pretrigger_s=pretrigger_s, frame_s=frame_s, holdoff_s=holdoff_s)
    fig = frf_figure(files, labels=list(labels) or None, estimators=list(estimators) or ["H1"],
                     form=form, channels=list(channels) or None, xscale=xscale,
                     band=_parse_band(band), frf_opts=frf_opts, layout=layout)
    _save_plot(fig, out, dpi, size, list(files), as_json, "frf")


def _fit_plot(report, data, out, dpi, size, channels, xscale, estimator, stabilisation,
              overlay, as_json, layout, what):
    from .atomic import check_output_path
    from .plots.files import fit_figures

    inputs = [report] + ([data] if data else [])
    check_output_path(out, inputs)
    figs = fit_figures(report, data, stabilisation=stabilisation, overlay=overlay,
                       channels=list(channels) or None, xscale=xscale, estimator=estimator,
                       layout=layout)
    _save_plot(figs[-1], out, dpi, size, inputs, as_json, what)


@plot.command("fit")
@click.argument("report", type=click.Path(dir_okay=False))
@click.option("--data", type=click.Path(dir_okay=False), required=True,
              help="The capture or FRF file the report was fitted from.")
@figure_options
@click.option("--stabilisation", is_flag=True,
              help="Draw the stabilisation diagram instead of the overlay.")
@click.option("--channel", "channels", multiple=True, metavar="NAME",
              help="Output channel to draw (repeatable; default all).")
@click.option("--xscale", type=click.Choice(["auto", "log", "linear"]), default="auto",
              show_default=True, help="Frequency axis.")
@click.option("--estimator", type=click.Choice(["H1", "H2", "Hv"]),
              help="FRF estimator for a capture (default: the report's).")
@layout_options
@json_option
@handle_errors
def plot_fit_cmd(report, data, out, dpi, size, stabilisation, channels, xscale, estimator,
                 as_json, **layout):
    """Measured vs synthesized FRFs with the modes marked (f, ζ), or the stabilisation diagram.

    The FRFs of --data are made again with the settings the report records.
    """
    _fit_plot(report, data, out, dpi, size, channels, xscale, estimator, stabilisation,
              not stabilisation, as_json, layout, "stabilisation" if stabilisation else "fit")


@plot.command("stabilisation")
@click.argument("report", type=click.Path(dir_okay=False))
@click.option("--data", type=click.Path(dir_okay=False),
              help="The capture or FRF file: its CMIF is drawn behind the poles.")
@figure_options
@click.option("--xscale", type=click.Choice(["auto", "log", "linear"]), default="auto",
              show_default=True, help="Frequency axis.")
@click.option("--estimator", type=click.Choice(["H1", "H2", "Hv"]),
              help="FRF estimator for a capture (default: the report's).")
@layout_options
@json_option
@handle_errors
def plot_stabilisation_cmd(report, data, out, dpi, size, xscale, estimator, as_json, **layout):
    """Stabilisation diagram of a report: poles per order, selected clusters, CMIF behind."""
    _fit_plot(report, data, out, dpi, size, (), xscale, estimator, True, False, as_json, layout,
              "stabilisation")


_SHAPER_FLAGS = (("zv", "ZV"), ("zvd", "ZVD"), ("zvdd", "ZVDD"), ("mzv", "MZV"), ("ei", "EI"),
                 ("2hei", "2-hump EI"), ("3hei", "3-hump EI"), ("si", "SI"))


def _shaper_flag_options(func):
    for name, label in reversed(_SHAPER_FLAGS):
        func = click.option(f"--{name}", f"t_{name}", is_flag=True,
                            help=f"Overlay a {label} shaper.")(func)
    return func


@plot.command("shaper")
@click.argument("sources", nargs=-1, required=True, type=click.Path(dir_okay=False),
                metavar="SHAPER.yaml|REPORT...")
@figure_options
@_shaper_flag_options
@click.option("--vtol", type=float, default=0.05, show_default=True,
              help="Tolerable residual vibration (EI family, SI).")
@click.option("--mode", "modes", type=int, multiple=True,
              help="Mode number in the report(s) (1 = lowest; default the dominant).")
@click.option("--band", metavar="FMIN:FMAX", help="SI band, Hz.")
@click.option("--spread", type=float, metavar="PCT", help="SI half-width ±PCT % around the mode(s).")
@click.option("--ratio-max", type=float, default=2.0, show_default=True,
              help="Right end of the f/f_d axis.")
@json_option
@handle_errors
def plot_shaper_cmd(sources, out, dpi, size, vtol, modes, band, spread, ratio_max, as_json,
                    **flags):
    """Impulse trains and residual vibration V(f/f_d) with the V_tol line, shapers overlaid.

    SOURCES are shaper designs (`modaltool shaper ... -o SHAPER.yaml`) and/or modal reports;
    each type flag designs one shaper from the report(s). Several reports: one shaper robust
    over all of them, each report's mode marked on the curves.
    """
    from .atomic import check_output_path
    from .plots import plot_shaper
    from .plots.files import shaper_designs

    check_output_path(out, sources)
    types = [name for name, _ in _SHAPER_FLAGS if flags.get(f"t_{name}")]
    designs = shaper_designs(sources, types, vtol=vtol, modes=list(modes) or None,
                             band=_parse_band(band),
                             spread=None if spread is None else spread / 100.0)
    fig = plot_shaper(designs, ratio_max=ratio_max)
    _save_plot(fig, out, dpi, size, list(sources), as_json, "shaper")


@plot.command("tmd")
@click.argument("report", type=click.Path(dir_okay=False))
@figure_options
@click.option("--mass", "masses", type=float, multiple=True, metavar="KG",
              help="Absorber mass, kg (repeat to compare).")
@click.option("--mass-ratio", "ratios", type=float, multiple=True, metavar="MU",
              help="Absorber mass / modal mass (repeat to compare).")
@click.option("--method", "methods", multiple=True,
              type=click.Choice(["damped", "den-hartog", "hinf", "h2", "sadek"]),
              help="Tuning (repeat to compare; default damped). Den Hartog is always drawn.")
@click.option("--mode", type=int, help="Mode number (1 = lowest; default the dominant).")
@click.option("--modal-mass", type=float, metavar="KG", help="Modal mass of the mode, kg.")
@json_option
@handle_errors
def plot_tmd_cmd(report, out, dpi, size, masses, ratios, methods, mode, modal_mass, as_json):
    """Primary response without and with a tuned mass damper, Den Hartog and the optimum."""
    from .atomic import check_output_path
    from .design import design_tmd
    from .errors import InputError
    from .plots import plot_tmd
    from .report import read_report

    check_output_path(out, [report])
    if not masses and not ratios:
        raise InputError("give the absorber --mass KG or --mass-ratio MU")
    model = read_report(report)
    designs = []
    for method in (methods or ("damped",)):
        for m in masses:
            designs.append(design_tmd(model, mass_kg=m, method=method, mode=mode,
                                      modal_mass_kg=modal_mass, name=report))
        for r in ratios:
            designs.append(design_tmd(model, mass_ratio=r, method=method, mode=mode,
                                      modal_mass_kg=modal_mass, name=report))
    _save_plot(plot_tmd(designs), out, dpi, size, [report], as_json, "tmd")


@plot.command("lobes")
@click.argument("source", type=click.Path(dir_okay=False), metavar="REPORT|FRF.h5")
@figure_options
@lobes_options
@click.option("--max-depth", "max_depth_mm", type=float, metavar="MM", help="Top of the depth axis, mm.")
@json_option
@handle_errors
def plot_lobes_cmd(source, out, dpi, size, kf, flutes, model, kt, kr, radial_immersion, up,
                   y_source, rpm, max_depth_mm, as_json):
    """Stability lobes: depth of cut over spindle speed, stable region shaded, best pockets."""
    from .atomic import check_output_path
    from .design import stability_lobes
    from .plots import plot_lobes

    inputs = [source] + ([y_source] if y_source else [])
    check_output_path(out, inputs)
    r = stability_lobes(_lobes_source(source), kf=kf, flutes=flutes, model=model, kt=kt, kr=kr,
                        radial_immersion=radial_immersion, milling="up" if up else "down",
                        rpm=_range_opt(rpm, "--rpm"),
                        y_target=_lobes_source(y_source) if y_source else None, name=source)
    _save_plot(plot_lobes(r, max_depth_mm=max_depth_mm), out, dpi, size, inputs, as_json, "lobes")


def _fit_plots(path, model, plot_dir, *, estimator, frf_opts, layout, inputs, quiet):
    """``fit --plot DIR``: the standard figures of one fitted file."""
    from .plots.files import standard_figures

    written = standard_figures(path, model, plot_dir, estimator=estimator, frf_opts=frf_opts,
                               layout=layout, inputs=inputs)
    if not quiet:
        click.echo(f"{path}: figures " + ", ".join(str(p) for p in written))
    return written


@main.command()
@click.argument("report", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "out", required=True, type=click.Path(dir_okay=False),
              help="HTML file to write (self-contained: figures embedded, no network).")
@click.option("--data", type=click.Path(dir_okay=False),
              help="The capture or FRF file the report was fitted from (hits, FRF and overlay "
                   "figures; its sha256 is checked against the report's).")
@click.option("--shaper", "shapers", multiple=True,
              type=click.Choice(["zv", "zvd", "zvdd", "mzv", "ei", "2hei", "3hei", "si"]),
              help="Add an input shaper design for the dominant mode (repeatable).")
@click.option("--vtol", type=float, default=0.05, show_default=True,
              help="Tolerable residual vibration of the shapers.")
@click.option("--tmd-mass", type=float, metavar="KG", help="Add a tuned mass damper of this mass.")
@click.option("--tmd-mass-ratio", type=float, metavar="MU", help="... or of this mass ratio.")
@click.option("--title", help="Title of the record (default: the source file).")
@layout_options
@json_option
@handle_errors
def record(report, out, data, shapers, vtol, tmd_mass, tmd_mass_ratio, title, as_json, **layout):
    """One self-contained HTML test record of a modal report, for the lab's files.

    Source file and its sha256, test settings, hit QA, the modes with their uncertainty, the
    figures, and the design results asked for on the command line.
    """
    from .record import write_record

    info = write_record(report, out, data=data, shapers=shapers, vtol=vtol, tmd_mass_kg=tmd_mass,
                        tmd_mass_ratio=tmd_mass_ratio, title=title, layout=layout)
    if as_json:
        echo_json(info)
    else:
        click.echo(f"wrote {out}: {info['n_modes']} modes, {len(info['figures'])} figures"
                   + (f", designs: {', '.join(info['designs'])}" if info["designs"] else ""))


# ---- convert (interop helper) -----------------------------------------------------------------


@main.command("convert")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "out", required=True, type=click.Path(dir_okay=False),
              help="File to write; the format by its suffix: .h5, .csv, .uff/.unv, .yaml.")
@click.option("--binary", is_flag=True,
              help="UFF 58 output as binary 58b records (exact doubles) instead of ASCII.")
@layout_options
@json_option
@handle_errors
def convert_cmd(file, out, binary, as_json, **layout):
    """Convert FILE to the format of OUT's suffix.

    \b
    capture CSV <-> HDF5 <-> UFF 58 time data (and TDMS ->)
    FRF set HDF5 <-> UFF 58 (FRF + coherence)
    report (.yaml) -> UFF 55 mode shapes, and UFF 55 -> report
    For UFF 58 time data without a force record, --force NODE:DIR names the hammer.
    """
    from .convert import convert

    d = convert(file, out, binary=binary, **layout)
    if as_json:
        echo_json(d)
    else:
        click.echo(f"wrote {d['output']}: {d['summary']}")


def run():  # pragma: no cover - console entry helper
    """Entry point used by ``python -m modaltool``."""
    main(prog_name="modaltool")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(run())
