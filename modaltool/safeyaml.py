"""YAML for files a user gives (modal reports, lab configurations), read within limits.

A few hundred bytes of YAML can expand to billions of values through aliases, nest deep enough
to exhaust the stack, or hide a second value under a repeated key. :func:`load` reads a document
only after a scan of its events (with libyaml when present, so it is fast) has checked:

- the text is at most ``max_bytes`` long;
- at most :data:`MAX_ALIASES` aliases (``*name``): modaltool never writes one;
- nesting at most :data:`MAX_DEPTH` levels (a report needs under 10);
- at most ``max_items[key]`` entries in the sequence under a top-level ``key`` (e.g. modes);

and while constructing it refuses a key given twice in one mapping. Each refusal is one
:class:`~modaltool.errors.InputError` naming the file and the line. Plain ``5e-3`` is read as a
float (YAML 1.1 wants ``5.0e-3``; a hand-written file would otherwise hold the string '5e-3').
"""
from __future__ import annotations

from functools import lru_cache

from modaltool.errors import InputError

__all__ = ["load", "MAX_ALIASES", "MAX_DEPTH"]

#: aliases a document may use
MAX_ALIASES = 16
#: deepest nesting of mappings and sequences
MAX_DEPTH = 32


@lru_cache(maxsize=1)
def loader():
    """yaml.SafeLoader that refuses duplicate keys and reads ``5e-3`` as a float."""
    import re

    import yaml

    class _Loader(yaml.SafeLoader):
        def construct_mapping(self, node, deep=False):
            if isinstance(node, yaml.MappingNode):
                seen = set()
                for key_node, _ in node.value:
                    if key_node.tag == "tag:yaml.org,2002:merge":
                        continue
                    key = self.construct_object(key_node, deep=True)
                    try:
                        dup = key in seen
                        seen.add(key)
                    except TypeError:  # an unhashable key: the base class explains it
                        break
                    if dup:
                        raise yaml.constructor.ConstructorError(
                            None, None, f"duplicate key {key!r}", key_node.start_mark)
            return super().construct_mapping(node, deep=deep)

    _Loader.add_implicit_resolver("tag:yaml.org,2002:float",
                                  re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
                                  list("-+0123456789"))
    return _Loader


def _line(mark) -> str:
    return f" at line {mark.line + 1}" if mark is not None else ""


def _scan(text: str, file, what: str, max_items: dict) -> None:
    """Walk the events of ``text`` (no values built) and check the limits."""
    import yaml

    fast = getattr(yaml, "CSafeLoader", None) or yaml.SafeLoader
    depth = aliases = 0
    key = None           # the top-level key whose value comes next
    counting: list | None = None  # [key, count, limit] while inside a limited top-level sequence
    expect_key = False
    for ev in yaml.parse(text, Loader=fast):
        if isinstance(ev, yaml.AliasEvent):
            aliases += 1
            if aliases > MAX_ALIASES:
                raise InputError(f"{what} uses more than {MAX_ALIASES} YAML aliases"
                                 f"{_line(ev.start_mark)}", file=file,
                                 hint="write the values out; modaltool never writes aliases")
        starts = isinstance(ev, (yaml.MappingStartEvent, yaml.SequenceStartEvent))
        node = starts or isinstance(ev, (yaml.ScalarEvent, yaml.AliasEvent))
        if counting is not None and node and depth == 2:
            counting[1] += 1
            if counting[1] > counting[2]:
                raise InputError(f"{what} holds more than {counting[2]} {counting[0]}"
                                 f"{_line(ev.start_mark)}", file=file,
                                 hint=f"split it; a report holds at most {counting[2]}")
        if depth == 1 and node:  # inside the top-level mapping: keys and values alternate
            if expect_key:
                key = ev.value if isinstance(ev, yaml.ScalarEvent) else None
            elif isinstance(ev, yaml.SequenceStartEvent) and key in max_items:
                counting = [key, 0, max_items[key]]
            expect_key = not expect_key
        if starts:
            depth += 1
            if depth == 1:
                expect_key = isinstance(ev, yaml.MappingStartEvent)
            if depth > MAX_DEPTH:
                raise InputError(f"{what} nests deeper than {MAX_DEPTH} levels"
                                 f"{_line(ev.start_mark)}", file=file,
                                 hint="this is not a file modaltool writes; check its source")
        elif isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            depth -= 1
            if depth == 1:
                counting = None


def load(text: str, file, what: str = "the file", *, max_bytes: int = 8 << 20,
         max_items: dict | None = None):
    """Parse YAML ``text`` from ``file`` within the module's limits.

    Parameters
    ----------
    text : str
        The document.
    file : path-like
        Named in errors.
    what : str
        What the file is, for messages ("the report").
    max_bytes : int
        Longest text accepted.
    max_items : dict, optional
        Top-level key -> most entries its sequence may hold.

    Returns
    -------
    object
        The document, as ``yaml.safe_load`` builds it.

    Raises
    ------
    InputError
        A limit is exceeded or a key repeats (one line naming the file and the line).
    yaml.YAMLError
        Invalid YAML syntax (the caller words it).
    """
    import yaml

    size = len(text.encode("utf-8", "surrogatepass"))
    if size > max_bytes:
        raise InputError(f"{what} is {size / 2**20:.1f} MB, more than the {max_bytes >> 20} MB "
                         "modaltool reads", file=file, hint="this is not a file modaltool writes")
    _scan(text, file, what, max_items or {})
    try:
        return yaml.load(text, Loader=loader())
    except yaml.constructor.ConstructorError as exc:
        if str(exc.problem).startswith("duplicate key"):
            raise InputError(f"{what} gives {exc.problem[len('duplicate '):]} twice"
                             f"{_line(exc.problem_mark)}", file=file,
                             hint="keep one of the two values") from None
        raise
