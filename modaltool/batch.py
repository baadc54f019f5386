"""Many files at once: run one library call per file, in order, optionally in a process pool.

One bad file never stops the rest: each file's result is either its value or the
:class:`ModaltoolError` it raised. Data-quality warnings raised while a file is processed are
collected with it (so they can be printed against the file, also from worker processes).
"""
from __future__ import annotations

import sys
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Sequence

from .errors import DataQualityWarning, InputError, ModaltoolError

__all__ = ["Outcome", "run_many"]


@dataclass
class Outcome:
    """What one file gave: ``value`` or ``error``, and the warnings raised on the way."""

    item: Any
    value: Any = None
    error: ModaltoolError | None = None
    warnings: list = field(default_factory=list)

    @property
    def exit_status(self) -> int:
        """0, or the error's exit status (2 bad input, 1 no result)."""
        return 0 if self.error is None else self.error.exit_status


def _call(func: Callable, item, kwargs: dict) -> Outcome:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DataQualityWarning)
        try:
            value = func(item, **kwargs)
            err = None
        except ModaltoolError as exc:
            value, err = None, exc.with_file(item)
    msgs = [str(w.message) for w in caught if issubclass(w.category, DataQualityWarning)]
    others = [w for w in caught if not issubclass(w.category, DataQualityWarning)]
    for w in others:  # programming warnings keep their normal path
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return Outcome(item, value, err, msgs)


def _pool_call(args) -> Outcome:
    func, item, kwargs = args
    return _call(func, item, kwargs)


def run_many(func: Callable, items: Sequence, *, jobs: int = 1, progress: bool = False,
             label: str = "files", **kwargs) -> Iterator[Outcome]:
    """Call ``func(item, **kwargs)`` for every item; yield an :class:`Outcome` per item, in order.

    Parameters
    ----------
    func : callable
        A module-level function (it is sent to worker processes when ``jobs > 1``).
    items : sequence
        Usually file paths.
    jobs : int
        Worker processes (1: in this process).
    progress : bool
        Show a progress bar on stderr (only when stderr is a terminal).
    label : str
        Shown beside the progress bar.

    Yields
    ------
    Outcome
    """
    jobs = int(jobs)
    if jobs < 1:
        raise InputError(f"--jobs must be at least 1, got {jobs}")
    items = list(items)
    show = progress and len(items) > 1 and sys.stderr.isatty()
    if jobs == 1 or len(items) < 2:
        results = (_call(func, it, kwargs) for it in items)
        pool = None
    else:
        import concurrent.futures as cf
        import multiprocessing as mp

        pool = cf.ProcessPoolExecutor(max_workers=min(jobs, len(items)),
                                      mp_context=mp.get_context("spawn"))
        results = pool.map(_pool_call, [(func, it, kwargs) for it in items])
    try:
        if show:
            import click

            with click.progressbar(results, length=len(items), label=label, file=sys.stderr,
                                   show_pos=True) as bar:
                for r in bar:
                    yield r
        else:
            yield from results
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
