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


def run():  # pragma: no cover - console entry helper
    """Entry point used by ``python -m modaltool``."""
    main(prog_name="modaltool")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(run())
