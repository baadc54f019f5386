"""The ``modaltool`` command line: click commands only — parse, one library call, write.

Errors are one line on stderr, ``Error: <file>: <what> (<what to do>)``, exit status 2 for bad
input, 1 for valid input with no result; ``--debug`` shows the traceback. Data-quality warnings go
to stderr, results to stdout, ``--json`` prints a machine-readable summary instead of the table.
"""
from __future__ import annotations

import functools
import json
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


@click.group(context_settings=CONTEXT)
@click.version_option(__version__, prog_name="modaltool")
@click.option("--debug", is_flag=True, help="Show the full traceback on errors.")
def main(debug):
    """Experimental modal analysis and vibration-control design for bump-tested structures.

    \b
    Typical use:
      modaltool info bump.h5              what is in a capture, hit by hit
      modaltool frf bump.h5 -o frf.h5     FRFs and coherence
      modaltool fit bump.h5 -o report.yaml  modes: frequency, damping, modal mass, shape
      modaltool shaper --zvd report.yaml  an input shaper for the dominant mode
    """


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
        click.option("--no-force-window", "force_window", is_flag=True, flag_value=False,
                     default=True, help="Do not apply the force window."),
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


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "out", required=True, type=click.Path(dir_okay=False),
              help="FRF file to write (.h5).")
@click.option("--form", type=click.Choice(["accelerance", "mobility", "receptance"]),
              default="accelerance", show_default=True, help="FRF form to store.")
@frf_options
@trigger_options
@layout_options
@json_option
@handle_errors
def frf(file, out, form, estimator, exp_window, force_window, keep_all, as_json, **opts):
    """FRFs and coherence of a capture, averaged over its usable hits, written to OUT."""
    from .pipeline import frf_from_file, save_frf
    from .atomic import check_output_path

    check_output_path(out, [file])
    res = frf_from_file(file, estimator=estimator, exp_window=_exp_window(exp_window),
                        force_window=force_window, keep_all=keep_all, form=form, **opts)
    save_frf(res, out, [file])
    band = res.meta.get("excited_band_hz")
    summary = {"file": str(file), "output": str(out), "estimator": res.estimator,
               "quantity": res.quantity, "n_averages": res.n_averages,
               "hits_used": res.meta.get("hits_used"), "hits_rejected": res.meta.get("hits_rejected"),
               "n_lines": int(res.frequency.size),
               "band_hz": [float(res.frequency[0]), float(res.frequency[-1])],
               "excited_band_hz": band,
               "exponential_tau_s": next((p.get("exponential_tau_s") for p in res.processing
                                          if p.get("step") == "window"), None),
               "outputs": [c.name for c in res.outputs], "inputs": [c.name for c in res.inputs]}
    if band:
        sel = (res.frequency >= band[0]) & (res.frequency <= band[1])
        summary["min_coherence_in_band"] = float(res.coherence[..., sel].min())
    if as_json:
        echo_json(summary)
        return
    click.echo(f"wrote {out}: {res.n_out} outputs x {res.n_in} input, {res.frequency.size} lines "
               f"{res.frequency[0]:.4g}-{res.frequency[-1]:.4g} Hz, {res.estimator} {res.quantity} "
               f"over {res.n_averages} hits")
    if band:
        click.echo(f"  excited band {band[0]:.4g}-{band[1]:.4g} Hz, min coherence there "
                   f"{summary['min_coherence_in_band']:.3f}")
    if summary["exponential_tau_s"]:
        click.echo(f"  exponential window tau {summary['exponential_tau_s']:.4g} s "
                   "(the fit removes its damping)")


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
@frf_options
@trigger_options
@layout_options
@json_option
@handle_errors
def fit(files, out, out_dir, method, band, n_modes, near, max_order, stab_csv, estimator,
        exp_window, force_window, keep_all, threshold, pretrigger_s, frame_s, holdoff_s,
        as_json, **layout):
    """Modes of captures or FRF files: frequency, damping, modal mass, shape — automatically.

    FILE is a capture (the FRF step runs with its defaults) or an FRF file. The table of modes
    is printed; the report is written only with -o (one file) or --out-dir (one report per
    file). Several files: one failing does not stop the others; the exit status is the worst.
    """
    from pathlib import Path

    from .atomic import atomic_output, check_output_path
    from .fitting import fit_file
    from .fitting.files import mode_rows
    from .fitting.stabilisation import write_stabilisation_csv
    from .report import write_report

    if out and out_dir:
        raise click.UsageError("give -o or --out-dir, not both")
    if (out or stab_csv) and len(files) > 1:
        raise click.UsageError("-o and --stabilisation take one input file; use --out-dir")
    if out_dir and not Path(out_dir).is_dir():
        raise click.UsageError(f"--out-dir {out_dir}: folder does not exist")
    band_t, near_l = _parse_band(band), _parse_near(near)
    frf_opts = {"exp_window": _exp_window(exp_window), "force_window": force_window,
                "keep_all": keep_all, "threshold": threshold, "pretrigger_s": pretrigger_s,
                "frame_s": frame_s, "holdoff_s": holdoff_s}
    frf_opts = {k: v for k, v in frf_opts.items() if v is not None}
    worst, summaries = 0, []
    for path in files:
        try:
            target = out or (str(Path(out_dir) / (Path(path).stem + ".report.yaml"))
                             if out_dir else None)
            if target:
                check_output_path(target, files)
            if stab_csv:
                check_output_path(stab_csv, files)
            model = fit_file(path, method=method, band=band_t, n_modes=n_modes, near=near_l,
                             max_order=max_order, estimator=estimator, frf_opts=frf_opts,
                             layout=layout)
            if target:
                write_report(model, target, inputs=files)
            if stab_csv:
                with atomic_output(stab_csv, inputs=files) as tmp:
                    write_stabilisation_csv(model.meta["stabilisation"], tmp)
        except ModaltoolError as exc:
            if len(files) == 1:
                raise
            click.echo(f"Error: {exc.with_file(path).message}", err=True)
            worst = max(worst, exc.exit_status)
            continue
        header, rows, js = mode_rows(model)
        fm = model.meta["fit"]
        summary = {"file": str(path), "output": target, "method": model.method,
                   "band_hz": list(model.band), "fit_error": fm.get("fit_error"), "modes": js}
        if as_json:
            summaries.append(summary)
            continue
        click.echo(f"{path}: {len(model.modes)} modes, {model.method}, band "
                   f"{model.band[0]:.4g}-{model.band[1]:.4g} Hz, fit error {fm['fit_error']:.3g}"
                   + (f" -> {target}" if target else ""))
        click.echo("\n".join("  " + line for line in _table(rows, header).split("\n")))
    if as_json:
        echo_json(summaries[0] if len(files) == 1 and summaries else summaries)
    if worst:
        click.get_current_context().exit(worst)


def run():  # pragma: no cover - console entry helper
    """Entry point used by ``python -m modaltool``."""
    main(prog_name="modaltool")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(run())
