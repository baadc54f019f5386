"""Progress of the long steps on stderr: reading a long record, the FRF, the fit's model orders,
the jackknife.

A loop names its step by iterating through :func:`each`; that costs nothing and prints nothing
unless progress was switched on with :func:`enabled` (the command line does, when stderr is a
terminal), and then only once a step has run for :data:`DELAY_S` seconds, so quick steps stay
silent. Steps inside a step (the FRFs the jackknife refits) are counted by the outer bar alone.
The bar is one line rewritten in place (``\\r``) and erased when its step ends; :func:`clear`
erases it before other text (a warning, an error) is written to the same stream.

Examples
--------
>>> with enabled():                                   # doctest: +SKIP
...     for n in each(orders, "model orders"):
...         fit_order(n)
"""
from __future__ import annotations

import contextlib
import sys
import time
from typing import IO

__all__ = ["enabled", "each", "clear", "DELAY_S", "WIDTH"]

#: a step is shown once it has run this long, s
DELAY_S = 2.0
#: characters of the bar itself
WIDTH = 28
#: least time between two redraws, s
REDRAW_S = 0.1


class _State:
    stream: IO[str] | None = None  # where bars go, or None (off)
    depth = 0  # steps running, nested
    shown = 0  # length of the line on screen (0: none)


_S = _State()


@contextlib.contextmanager
def enabled(on: bool = True, stream=None):
    """Show progress bars inside the block, on ``stream`` (default stderr) when it is a
    terminal; ``enabled(False)`` silences them inside (e.g. under a per-file bar).

    Parameters
    ----------
    on : bool
        Switch on (only on a terminal) or off.
    stream : file-like, optional
        Default ``sys.stderr`` (as it is when the block starts).
    """
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    new = stream if on and callable(isatty) and _safe_isatty(isatty) else None
    old = _S.stream
    clear()
    _S.stream = new
    try:
        yield
    finally:
        clear()
        _S.stream = old


def _safe_isatty(isatty) -> bool:
    try:
        return bool(isatty())
    except (OSError, ValueError):  # a closed or detached stream
        return False


def clear() -> None:
    """Erase the bar on screen, if one is, so that the next text starts a clean line."""
    if _S.shown and _S.stream is not None:
        _write("\r" + " " * _S.shown + "\r")
    _S.shown = 0


def _write(text: str) -> None:
    stream = _S.stream
    assert stream is not None  # drawn only while a stream is set (the callers check)
    try:
        stream.write(text)
        stream.flush()
    except (OSError, ValueError):  # the terminal went away: stop drawing
        _S.stream = None


def _line(label: str, done: int, total, elapsed: float) -> str:
    secs = f"{elapsed:.0f} s"
    if not total:
        return f"{label}: {done} {secs}"
    frac = min(1.0, done / total)
    fill = int(round(WIDTH * frac))
    left = ""
    if 0 < done < total:
        left = f", {elapsed * (total - done) / done:.0f} s left"
    return f"{label}: [{'#' * fill}{'.' * (WIDTH - fill)}] {done}/{total} {secs}{left}"


def each(items, label: str, total: int | None = None):
    """Iterate over ``items``, showing ``label`` and how many are done (when progress is on).

    Parameters
    ----------
    items : iterable
    label : str
        The step, e.g. ``"FRF"``, ``"model orders"``.
    total : int, optional
        Number of items (default ``len(items)`` when it has one).

    Yields
    ------
    The items of ``items``.
    """
    if _S.stream is None or _S.depth:  # off, or inside another step: its bar counts
        yield from items
        return
    if total is None:
        total = len(items) if hasattr(items, "__len__") else None
    _S.depth += 1
    start = last = time.monotonic()
    done = 0
    try:
        for item in items:
            yield item
            done += 1
            now = time.monotonic()
            if _S.stream is not None and now - start >= DELAY_S and \
                    (now - last >= REDRAW_S or done == total):
                last = now
                text = _line(label, done, total, now - start)
                pad = max(0, _S.shown - len(text))
                _write("\r" + text + " " * pad)
                _S.shown = len(text) + pad
    finally:
        _S.depth -= 1
        clear()

