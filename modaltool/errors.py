"""Exceptions and data-quality warnings of modaltool.

Every failure a user can cause is a :class:`ModaltoolError`. The command line turns one into a
single line ``Error: <file>: <what is wrong> (<what to do>)`` and an exit status: 2 for
:class:`InputError` (the input cannot be read or is invalid), 1 for :class:`FitError` (the input
is valid but gives no result) and for :class:`InternalError` (a bug met while one file of many was
processed: that file fails, the others go on).
"""
from __future__ import annotations

__all__ = [
    "ModaltoolError",
    "InputError",
    "FitError",
    "InternalError",
    "DataQualityWarning",
    "LowCoherenceWarning",
    "HitRejectedWarning",
]


class ModaltoolError(Exception):
    """Base class of every error modaltool raises on purpose.

    Parameters
    ----------
    what : str
        What is wrong, in a few words.
    file : str or path-like, optional
        The file (and where in it: row, column, dataset, field) the problem is in.
    hint : str, optional
        What the user can do about it.
    """

    exit_status = 2

    def __init__(self, what: str, *, file=None, hint: str | None = None):
        self.what = str(what)
        self.file = None if file is None else str(file)
        self.hint = hint
        super().__init__(self.message)

    @property
    def message(self) -> str:
        """The one-line message: ``<file>: <what> (<hint>)``."""
        text = self.what
        if self.file:
            text = f"{self.file}: {text}"
        if self.hint:
            text = f"{text} ({self.hint})"
        return text

    def with_file(self, file) -> "ModaltoolError":
        """Return the same error naming ``file`` when it names none yet."""
        if self.file is None:
            self.file = str(file)
            self.args = (self.message,)
        return self


class InputError(ModaltoolError, ValueError):
    """The input cannot be read or is invalid (exit status 2)."""

    exit_status = 2


class FitError(ModaltoolError, RuntimeError):
    """Valid input that gives no result, e.g. no stable mode in the band (exit status 1)."""

    exit_status = 1


class InternalError(ModaltoolError, RuntimeError):
    """An unexpected exception (a bug in modaltool, or a worker process that died) while one
    file was processed, turned into that file's failed result (exit status 1).

    ``traceback`` holds the original traceback as text (``--debug`` prints it).
    """

    exit_status = 1
    traceback: str  # set by wrap()

    @classmethod
    def wrap(cls, exc: BaseException, file=None) -> "InternalError":
        """The InternalError of ``exc`` (its type, first line and traceback)."""
        import traceback

        first = (str(exc).strip().splitlines() or [""])[0][:200]
        err = cls(f"internal error: {type(exc).__name__}" + (f": {first}" if first else ""),
                  file=file, hint="a bug in modaltool, please report it; --debug shows the "
                                  "traceback")
        err.traceback = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        return err


class DataQualityWarning(UserWarning):
    """The data can be used, but a result built on it deserves less trust."""


class LowCoherenceWarning(DataQualityWarning):
    """Coherence is low over part of the analysed band."""


class HitRejectedWarning(DataQualityWarning):
    """A hit failed quality checks and was left out of the averages."""
