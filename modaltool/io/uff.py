"""Universal File Format (DESIGN.md §4.4): UFF 58/58b functions and UFF 55 mode shapes, via pyuff.

Reading
    - UFF 58 and 58b (binary) records of function type 4 (FRF) and 6 (coherence) make an
      :class:`~modaltool.frf.FRFSet`: one output per response node/direction, one input per
      reference node/direction, each coherence paired with the FRF of the same DOFs (ones when
      the file has none). A DC line is dropped (``frequency`` of an FRF set starts above 0).
    - Records of function type 1 (time) make a :class:`~modaltool.capture.Capture` when one of
      them is the hammer force (ordinate data type 13, or force units), or when ``force=`` names
      it (``"NODE:DIR"`` such as ``"3:+Z"``/``"3:3"``, or the channel name).
    - Units come from the axis-units labels (``m/s^2``, ``g``, ``(1/N)*(m/s²)``, ``g/N``; a
      non-UTF-8 byte such as Latin-1 ``²`` is read as Windows-1252), else from the data types
      (acceleration 12, velocity 11, displacement 8, force 13) in the file's units (UFF 164;
      SI when there is none).
    - Direction codes 1/2/3 (and their negatives) are ±X/±Y/±Z; code 0 (scalar) is read as +X
      and noted in ``processing``; rotations (4-6) are refused. Node ``n > 0`` is point ``"n"``.
    - UFF 55 (normal modes, complex eigenvalues) read back into modes with :func:`read_modes`.

Writing
    - :func:`write_frf`: one UFF 58 record per FRF (function type 4, complex double, ordinate
      acceleration/velocity/displacement over excitation force, ``m/s^2``/``m/s``/``m`` over
      ``N``) and per coherence (type 6), after a UFF 151 header and a UFF 164 (SI) units record.
    - :func:`write_capture`: one UFF 58 time record (type 1) per channel and hit, in SI.
    - :func:`write_modes`: UFF 151, 164 and one UFF 55 record per mode (normal mode: frequency,
      modal mass 1 for unit-modal-mass shapes, viscous damping ratio; complex shapes).
    - Point names that are positive integers are the node numbers; other names are numbered
      1, 2, ... in order of first appearance (inputs first), skipping used numbers. Directions
      must be ±X/±Y/±Z (an oblique channel is an error).
    - So that modaltool reads its own files back exactly, the ID lines carry what the fixed
      formats cannot: ID line 1 the channel names (``FRF tcp:+X / tcp:+X``), ID line 2
      ``modaltool <version>`` and the estimator, averages and sample rate, ID line 3 ``NONE``
      (no date: the same input gives the same bytes), ID line 4 the exact abscissa start and
      step (the record's E13.5 fields hold 6 digits), ID line 5 the recorded units, the
      exponential-window time constant and the excited band. Data are written with 12
      significant digits (ASCII) or as IEEE doubles (58b, ``binary=True``).

pyuff is imported inside the functions.
"""
from __future__ import annotations

import math
import re
from pathlib import Path
from urllib.parse import quote, unquote

import numpy as np

from ..capture import Capture, Channel, direction_label
from ..errors import InputError
from ..units import QUANTITIES, parse_unit
from ._util import check_fs_option, one_line, reading

__all__ = ["SUFFIXES", "sniff", "file_kind", "content_kind", "read_frf", "write_frf", "read_capture",
           "write_capture", "read_modes", "write_modes", "describe", "describe_lines",
           "FUNCTION_TYPES"]

SUFFIXES = (".uff", ".unv")

#: UFF 58 function type -> name
FUNCTION_TYPES = {0: "general", 1: "time", 2: "auto spectrum", 3: "cross spectrum", 4: "FRF",
                  5: "transmissibility", 6: "coherence", 7: "auto correlation",
                  8: "cross correlation", 9: "PSD", 10: "ESD", 11: "probability density",
                  12: "spectrum", 13: "cumulative frequency distribution", 14: "peaks valley",
                  15: "stress/cycles", 16: "strain/cycles", 17: "orbit",
                  18: "mode indicator function", 19: "force pattern", 20: "partial power",
                  21: "partial coherence", 22: "eigenvalue", 23: "eigenvector",
                  24: "shock response spectrum", 25: "FIR filter", 26: "multiple coherence",
                  27: "order function"}
#: UFF dataset number -> what it holds
DATASETS = {15: "nodes", 18: "coordinate systems", 55: "data at nodes (mode shapes)",
            58: "function at nodal DOF", 82: "trace lines", 151: "header", 164: "units",
            2411: "nodes", 2412: "elements", 2420: "coordinate systems"}
_GEOMETRY = {15, 18, 82, 2411, 2412, 2420, 2467}
#: specific data type -> quantity
_SPEC_QUANTITY = {8: "displacement", 11: "velocity", 12: "acceleration", 13: "force"}
_QUANTITY_SPEC = {"displacement": 8, "velocity": 11, "acceleration": 12, "force": 13}
_FRF_OF = {"acceleration": "accelerance", "velocity": "mobility", "displacement": "receptance"}
_OUTPUT_OF = {v: k for k, v in _FRF_OF.items()}
_AXES = ("X", "Y", "Z")
_SAFE = ":+-./_[](),^*"
_MAX_ID = 80


# --------------------------------------------------------------------------- low level
def sniff(path) -> bool:
    """True when the file starts (after blank lines) with a ``    -1`` line and a dataset number."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(4096)
    except OSError:
        return False
    lines = [ln for ln in head.splitlines() if ln.strip()][:2]
    return (len(lines) == 2 and lines[0].strip() == b"-1"
            and re.fullmatch(rb"\s*[0-9]{1,6}b?(\s.*)?", lines[1]) is not None)


def _pyuff():
    try:
        import pyuff
    except ImportError:  # pragma: no cover - pyuff is a dependency
        raise InputError("reading and writing UFF needs the package pyuff",
                         hint="pip install pyuff") from None
    return pyuff


def _decode(raw: bytes) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("cp1252", errors="replace")


def _fix_text(d: dict, block: bytes) -> None:
    """Re-read the text fields pyuff decoded with replacement characters (non-UTF-8 bytes)."""
    if not any(isinstance(v, str) and "\ufffd" in v for v in d.values()):
        return
    lines = [_decode(b) for b in block.splitlines()[:13]]
    for k in range(1, 6):
        if len(lines) > k + 1:
            d[f"id{k}"] = lines[k + 1][:80].strip()
    for i, prefix in zip(range(9, 13), ("abscissa", "ordinate", "orddenom", "z_axis")):
        if len(lines) > i:
            ln = lines[i].ljust(80)
            d[f"{prefix}_axis_lab"] = ln[25:46].strip()
            d[f"{prefix}_axis_units_lab"] = ln[46:67].strip()


def _load(path, header_only: bool = False) -> list:
    """All datasets of a UFF file as pyuff dicts (``_index`` 1-based, ``type``)."""
    pyuff = _pyuff()
    p = Path(path)
    if not p.exists():
        raise InputError("file does not exist", hint="check the path")
    if not sniff(p):
        raise InputError("not a UFF file (it does not start with a '    -1' line and a dataset "
                         "number)", hint="give a Universal File (.uff, .unv)")
    u = pyuff.UFF(str(p))
    n = int(u.get_n_sets())
    if n == 0:
        raise InputError("no complete UFF dataset (no pair of '    -1' lines)",
                         hint="the file may be truncated; export it again")
    types = [int(t) for t in u.get_set_types()]
    raw = p.read_bytes()
    out = []
    for i in range(n):
        try:
            d = u.read_sets(i, header_only=header_only) if types[i] in (58, 55, 151, 164) or \
                not header_only else {"type": types[i]}
        except Exception as exc:  # pyuff raises bare Exception
            raise InputError(f"dataset #{i + 1} (UFF {types[i]}) cannot be read: "
                             f"{one_line(exc)}", hint="the record is damaged or not of the UFF "
                             "layout; export the file again") from None
        d = dict(d)
        d["_index"] = i + 1
        d["type"] = types[i]
        if types[i] == 58:
            si, ei = u._block_ind[i]
            _fix_text(d, raw[si:ei + 1])
        out.append(d)
    return out


def _q(text) -> str:
    return quote(str(text), safe=_SAFE)


def _tokens(line) -> dict:
    """``key=value`` tokens of an ID line (values percent-decoded)."""
    out = {}
    for tok in str(line or "").split():
        if "=" in tok:
            k, _, v = tok.partition("=")
            out[k] = unquote(v)
    return out


def _ours(d: dict) -> bool:
    return str(d.get("id2", "")).startswith("modaltool ")


def _id_line(parts) -> str:
    """Join ``parts`` while the line stays within 80 characters (later parts dropped first)."""
    line = ""
    for p in parts:
        cand = f"{line} {p}".strip()
        if len(cand) <= _MAX_ID:
            line = cand
    return line or "NONE"


def _float(text):
    try:
        v = float(text)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


# --------------------------------------------------------------------------- DOFs
def _dir_code(ch: Channel) -> int:
    label = direction_label(ch.direction)
    if label[0] not in "+-" or label[1:] not in _AXES:
        raise InputError(f"channel {ch.name!r} has the oblique direction {label}, which UFF "
                         "58/55 cannot hold", hint="UFF DOFs are ±X/±Y/±Z only: project the "
                         "channel onto the axes, or write HDF5")
    return (_AXES.index(label[1:]) + 1) * (1 if label[0] == "+" else -1)


def _canonical_int(point: str) -> bool:
    return re.fullmatch(r"[1-9][0-9]{0,8}", point) is not None


def _node_numbers(points) -> dict:
    """Point name -> node number (integer names as they are, others 1, 2, ... by appearance)."""
    points = list(dict.fromkeys(points))
    used = {int(p) for p in points if _canonical_int(p)}
    mapping, nxt = {}, 1
    for p in points:
        if _canonical_int(p):
            mapping[p] = int(p)
            continue
        while nxt in used:
            nxt += 1
        mapping[p] = nxt
        used.add(nxt)
    return mapping


def _dir_vector(code: int, what: str):
    c = int(code)
    if c == 0:
        return (1.0, 0.0, 0.0)
    if abs(c) > 3:
        raise InputError(f"{what} is a rotation (direction code {c})",
                         hint="modaltool reads translational DOFs (codes ±1, ±2, ±3) only")
    v = [0.0, 0.0, 0.0]
    v[abs(c) - 1] = 1.0 if c > 0 else -1.0
    return tuple(v)


def _dof_text(node: int, code: int) -> str:
    c = int(code)
    if c == 0:
        return f"{node}:scalar"
    if abs(c) <= 3:
        return f"{node}:{'+' if c > 0 else '-'}{_AXES[abs(c) - 1]}"
    return f"{node}:{'+' if c > 0 else '-'}R{_AXES[abs(c) - 4]}"


def _point_of(d: dict, role: str) -> str:
    node = int(d.get(f"{role}_node", 0))
    if node > 0:
        return str(node)
    ent = str(d.get(f"{role}_ent_name", "") or "").strip()
    if ent and ent.upper() != "NONE":
        return ent.replace(":", "_")
    return "response" if role == "rsp" else "reference"


def _named_dofs(d: dict) -> list:
    """Channel names stated in ID line 1 of a modaltool record (``FRF a / b``, ``Time a``)."""
    if not _ours(d):
        return []
    parts = str(d.get("id1", "")).split()
    if len(parts) == 4 and parts[2] == "/":
        return [unquote(parts[1]), unquote(parts[3])]
    if len(parts) == 2:
        return [unquote(parts[1])]
    return []


def _channel(d: dict, role: str, quantity: str, unit: str, name: str | None, notes: list):
    code = int(d.get(f"{role}_dir", 0))
    node = int(d.get(f"{role}_node", 0))
    what = f"dataset #{d['_index']} {'response' if role == 'rsp' else 'reference'} " \
           f"{_dof_text(node, code)}"
    vec = _dir_vector(code, what)
    if name:
        point, _, dtext = name.rpartition(":")
        try:
            ch = Channel(name, point, dtext, quantity, unit)
            if _dir_code(ch) == code:
                return ch
        except InputError:
            pass
    point = _point_of(d, role)
    if code == 0:
        notes.append(f"{point}:+X")
    return Channel("", point, vec, quantity, unit)


# --------------------------------------------------------------------------- units
def _label(d: dict, prefix: str):
    s = str(d.get(f"{prefix}_axis_units_lab", "") or "").strip()
    return None if s.upper() in ("", "NONE") else s


def _unit_factors(sets) -> tuple:
    """(length, force) factors of the file's UFF 164 (SI value = file value / factor)."""
    for d in sets:
        if d["type"] == 164:
            length, force = _float(d.get("length")), _float(d.get("force"))
            if length and force:
                return length, force
    return 1.0, 1.0


_SPEC_LENGTH = {"displacement": 1, "velocity": 1, "acceleration": 1, "force": 0}


def _quantity_factor(d: dict, prefix: str, factors, what: str):
    """(quantity, factor to SI, unit as recorded) of an ordinate or denominator."""
    label = _label(d, prefix)
    if label is not None:
        try:
            q, f = parse_unit(label)
        except InputError:
            q = None
        if q is not None and q != "voltage":
            return q, f, label
        spec = int(d.get(f"{prefix}_spec_data_type", 0))
        raise InputError(f"{what} is in {label!r} ({_spec_name(spec)}), not a force or a "
                         "motion modaltool can use", hint="modaltool reads forces in N, kN, "
                         "lbf and responses in m/s^2, g, m/s, mm/s, m, mm, um")
    spec = int(d.get(f"{prefix}_spec_data_type", 0))
    q = _SPEC_QUANTITY.get(spec)
    if q is None:
        raise InputError(f"{what} has no units label and data type {spec} "
                         f"({_spec_name(spec)})", hint="export the file with axis units "
                         "labels, or with data types acceleration (12) / force (13)")
    length, force = factors
    f = (1.0 / force) if q == "force" else (1.0 / length)
    return q, f, QUANTITIES[q]


def _ratio_label(label: str):
    """(numerator, denominator) units of an FRF label such as ``(1/N)*(m/s²)`` or ``g/N``."""
    u = re.sub(r"\s+", "", label)
    m = re.fullmatch(r"\(1/([^()]+)\)\*\(?([^()]+?)\)?", u)
    if m:
        return m.group(2), m.group(1)
    m = re.fullmatch(r"\(([^()]+)\)/\(?([^()/]+?)\)?", u)
    if m:
        return m.group(1), m.group(2)
    if "/" in u:
        num, _, den = u.rpartition("/")
        return num.strip("()"), den.strip("()")
    return None


def _frf_units(d: dict, factors, what: str):
    """(output quantity, factor to SI, output unit, input unit) of an FRF record."""
    num, den = _label(d, "ordinate"), _label(d, "orddenom")
    if num is not None and den is None:
        pair = _ratio_label(num)
        if pair is not None:
            try:
                qn, fn = parse_unit(pair[0])
                qd, fd = parse_unit(pair[1])
            except InputError:
                qn = qd = None
            if qn in _FRF_OF and qd == "force":
                return qn, fn / fd, pair[0], pair[1]
        try:
            qn = parse_unit(num)[0]
        except InputError:
            qn = None
        if qn not in _FRF_OF:
            raise InputError(f"{what} has the units {num!r}, not a motion per force",
                             hint="modaltool reads accelerance, mobility and receptance FRFs "
                                  "such as m/s^2/N or (1/N)*(m/s^2)")
    if num is None and int(d.get("ordinate_spec_data_type", 0)) not in _SPEC_QUANTITY:
        raise InputError(f"{what} has no units label and ordinate data type "
                         f"{d.get('ordinate_spec_data_type', 0)}", hint="export the FRFs with "
                         "axis units labels, e.g. m/s^2 over N")
    qn, fn, un = _quantity_factor(d, "ordinate", factors, what + " numerator")
    if den is None and int(d.get("orddenom_spec_data_type", 0)) not in _SPEC_QUANTITY:
        qd, fd, ud = "force", 1.0 / factors[1], "N"  # a motion label alone: per force unit
    else:
        qd, fd, ud = _quantity_factor(d, "orddenom", factors, what + " denominator")
    if qn not in _FRF_OF or qd != "force":
        raise InputError(f"{what} is {qn} per {qd}, not a motion per force",
                         hint="modaltool reads accelerance, mobility and receptance FRFs")
    return qn, fn / fd, un, ud


def _spec_name(spec: int) -> str:
    return {0: "unknown", 1: "general", 2: "stress", 3: "strain", 5: "temperature",
            6: "heat flux", 8: "displacement", 9: "reaction force", 11: "velocity",
            12: "acceleration", 13: "excitation force", 15: "pressure", 16: "mass",
            17: "time", 18: "frequency", 19: "rpm", 20: "order",
            21: "sound pressure"}.get(int(spec), f"type {spec}")


def _units_text(d: dict) -> str:
    num, den = _label(d, "ordinate"), _label(d, "orddenom")
    if num is None:
        spec = int(d.get("ordinate_spec_data_type", 0))
        num = QUANTITIES.get(_SPEC_QUANTITY.get(spec, ""), _spec_name(spec))
        if int(d.get("orddenom_spec_data_type", 0)):
            dspec = int(d["orddenom_spec_data_type"])
            den = QUANTITIES.get(_SPEC_QUANTITY.get(dspec, ""), _spec_name(dspec))
    return f"{num}/{den}" if den else num


# --------------------------------------------------------------------------- abscissa
def _abscissa(d: dict) -> np.ndarray:
    """The abscissa of a record; exact from ID line 4 when modaltool wrote it."""
    x = np.asarray(d["x"], dtype=float)
    if _ours(d) and int(d.get("abscissa_spacing", 0)) == 1 and x.size:
        t = _tokens(d.get("id4"))
        x0, dx = _float(t.get("x0")), _float(t.get("dx"))
        if x0 is not None and dx and abs(dx - d["abscissa_inc"]) <= 1e-5 * abs(dx) and \
                abs(x0 - d["abscissa_min"]) <= 1e-5 * max(abs(x0), abs(dx)):
            return x0 + np.arange(x.size) * dx
    return x


def _records(sets, ftype: int) -> list:
    return [d for d in sets if d["type"] == 58 and int(d.get("func_type", -1)) == ftype]


def _dof_key(d: dict, role: str) -> tuple:
    return (int(d.get(f"{role}_node", 0)), int(d.get(f"{role}_dir", 0)),
            _point_of(d, role) if int(d.get(f"{role}_node", 0)) <= 0 else "")


def _nothing_usable(sets, want: str) -> InputError:
    """The error for a file without the records ``want`` needs, saying what it holds."""
    types = sorted({d["type"] for d in sets})
    funcs = {}
    for d in sets:
        if d["type"] == 58:
            name = FUNCTION_TYPES.get(int(d.get("func_type", 0)), "unknown")
            funcs[name] = funcs.get(name, 0) + 1
    if not funcs and not any(t == 55 for t in types):
        geo = [t for t in types if t in _GEOMETRY]
        other = [f"{DATASETS.get(t, 'dataset')} {t}" for t in types if t not in _GEOMETRY]
        if geo:
            what = f"holds only geometry (datasets {', '.join(map(str, geo))}"
            what += f"; {', '.join(other)})" if other else ")"
        else:
            what = "holds no functions (datasets " + ", ".join(map(str, types)) + ")"
        return InputError(what + ", no FRF or time data",
                          hint="export the measured FRFs, coherence or time data as UFF 58")
    held = ", ".join(f"{n} {k} record{'s' if n != 1 else ''}" for k, n in funcs.items())
    if 55 in types:
        n55 = sum(d["type"] == 55 for d in sets)
        held = ", ".join(x for x in (held, f"{n55} mode shape{'s' if n55 != 1 else ''} "
                                     "(UFF 55)") if x)
    hint = {"frf": "modaltool fits FRFs (function type 4, with coherence 6) or time data "
                   "(type 1) with the hammer force",
            "capture": "a capture needs UFF 58 time records (function type 1): the hammer "
                       "force and the responses"}[want]
    if 55 in types and not funcs:
        hint = "mode shapes convert to a report: modaltool convert FILE -o report.yaml"
    return InputError(f"holds no {'FRF' if want == 'frf' else 'time data'}: {held}", hint=hint)


# --------------------------------------------------------------------------- FRF sets
def file_kind(path) -> str:
    """``"frf"`` when the file holds FRF records (function type 4), ``"capture"`` when it holds
    time records (type 1); otherwise an InputError saying what it holds."""
    with reading(path, "the UFF file"):
        sets = _load(path, header_only=True)
        if _records(sets, 4):
            return "frf"
        if _records(sets, 1):
            return "capture"
        raise _nothing_usable(sets, "frf")


def content_kind(path) -> str:
    """``"frf"``, ``"capture"`` or ``"modes"`` (UFF 55 only): what the file is read as."""
    with reading(path, "the UFF file"):
        sets = _load(path, header_only=True)
        if _records(sets, 4):
            return "frf"
        if _records(sets, 1):
            return "capture"
        if any(d["type"] == 55 for d in sets):
            return "modes"
        raise _nothing_usable(sets, "frf")


def read_frf(path):
    """Read the FRFs (function type 4) and coherence (type 6) of a UFF 58/58b file.

    Returns
    -------
    FRFSet
        ``H[out, in, f]`` in SI (e.g. (m/s²)/N), outputs the response DOFs and inputs the
        reference DOFs in the order they first appear; coherence paired by DOFs (ones where the
        file has none, noted in ``meta["coherence_missing"]``).

    Raises
    ------
    InputError
        No FRF records (the message says what the file holds), FRFs over different frequency
        lines, a missing or repeated output/input pair, unknown units, rotational DOFs.
    """
    from .. import frf as _frf

    with reading(path, "the UFF FRF file"):
        sets = _load(path)
        recs = _records(sets, 4)
        if not recs:
            raise _nothing_usable(sets, "frf")
        factors = _unit_factors(sets)
        out_keys, in_keys, cells = [], [], {}
        quantity = None
        notes: list = []
        chans = {}
        for d in recs:
            what = f"FRF dataset #{d['_index']} ({_dof_text(d['rsp_node'], d['rsp_dir'])} / " \
                   f"{_dof_text(d['ref_node'], d['ref_dir'])})"
            q, factor, un, ud = _frf_units(d, factors, what)
            if quantity is None:
                quantity = q
            elif q != quantity:
                raise InputError(f"{what} is {_FRF_OF[q]} but the first FRF is "
                                 f"{_FRF_OF[quantity]}", hint="export all FRFs in one form")
            ko, ki = _dof_key(d, "rsp"), _dof_key(d, "ref")
            if (ko, ki) in cells:
                raise InputError(f"{what} repeats the FRF of dataset #{cells[ko, ki][0]['_index']}",
                                 hint="keep one FRF per output and input")
            names = _named_dofs(d)
            extra = _tokens(d.get("id5")) if _ours(d) else {}
            if ko not in chans:
                out_keys.append(ko)
                chans[ko] = _channel(d, "rsp", q, extra.get("rsp_unit", un),
                                     names[0] if names else None, notes)
            if ki not in chans:
                in_keys.append(ki)
                chans[ki] = _channel(d, "ref", "force", extra.get("ref_unit", ud),
                                     names[1] if len(names) > 1 else None, notes)
            cells[ko, ki] = (d, factor)
        f = _abscissa(recs[0])
        n_out, n_in = len(out_keys), len(in_keys)
        H = np.zeros((n_out, n_in, f.size), complex)
        coh = np.ones((n_out, n_in, f.size))
        for i, ko in enumerate(out_keys):
            for j, ki in enumerate(in_keys):
                if (ko, ki) not in cells:
                    raise InputError(f"no FRF from input {chans[ki].name} to output "
                                     f"{chans[ko].name}", hint="export every output for every "
                                     "reference (or split the file)")
                d, factor = cells[ko, ki]
                x = _abscissa(d)
                if x.size != f.size or not np.allclose(x, f, rtol=1e-9, atol=0):
                    raise InputError(f"FRF dataset #{d['_index']} has other frequency lines "
                                     f"than dataset #{recs[0]['_index']}",
                                     hint="export all FRFs over the same lines")
                H[i, j] = np.asarray(d["data"]) * factor
        missing = [(i, j) for i in range(n_out) for j in range(n_in)]
        for d in _records(sets, 6):
            key = (_dof_key(d, "rsp"), _dof_key(d, "ref"))
            if key[0] in out_keys and key[1] in in_keys:
                i, j = out_keys.index(key[0]), in_keys.index(key[1])
                c = np.real(np.asarray(d["data"])).astype(float)
                if c.size != f.size:
                    raise InputError(f"coherence dataset #{d['_index']} has {c.size} lines, "
                                     f"its FRF {f.size}", hint="export the coherence with its FRF")
                coh[i, j] = np.clip(c, 0.0, 1.0)
                if (i, j) in missing:
                    missing.remove((i, j))
        head = recs[0]
        t2 = _tokens(head.get("id2")) if _ours(head) else {}
        t5 = _tokens(head.get("id5")) if _ours(head) else {}
        processing = []
        tau = _float(t5.get("tau"))
        if tau:
            processing.append({"step": "window", "exponential_tau_s": tau})
        meta = {"format": "uff"}
        band = [_float(v) for v in t5.get("band", "").split(":")] if "band" in t5 else None
        if band and len(band) == 2 and None not in band:
            meta["excited_band_hz"] = band
        if missing and (_records(sets, 6) or n_out * n_in > 0):
            meta["coherence_missing"] = [[chans[out_keys[i]].name, chans[in_keys[j]].name]
                                         for i, j in missing]
        read_step = {"step": "read", "format": "uff58"}
        if notes:
            read_step["scalar_dofs_read_as_plus_x"] = sorted(set(notes))
        if f.size and f[0] == 0.0:
            f, H, coh = f[1:], H[..., 1:], coh[..., 1:]
            read_step["dropped_dc_line"] = True
        processing.append(read_step)
        fs = _float(t2.get("fs"))
        n_avg = int(_float(t2.get("n_averages")) or 1)
        return _frf.FRFSet(f, H, coh, tuple(chans[k] for k in out_keys),
                           tuple(chans[k] for k in in_keys), quantity=_FRF_OF[quantity],
                           estimator=t2.get("estimator", "unknown"), n_averages=n_avg,
                           processing=tuple(processing), sample_rate=fs, meta=meta)


def _header_sets(title: str) -> list:
    from .. import __version__

    return [{"type": 151, "model_name": title, "description": "NONE",
             "db_app": f"modaltool {__version__}", "program": f"modaltool {__version__}",
             "date_db_created": "NONE", "time_db_created": "NONE", "date_db_saved": "NONE",
             "time_db_saved": "NONE", "date_file_written": "NONE", "time_file_written": "NONE",
             "version_db1": "0", "version_db2": "0", "file_type": "0"},
            {"type": 164, "units_code": 1, "units_description": "SI", "temp_mode": 2,
             "length": 1.0, "force": 1.0, "temp": 1.0, "temp_offset": 273.15}]


def _write(path, dsets) -> None:
    pyuff = _pyuff()
    p = Path(path)
    try:
        p.write_bytes(b"")
        u = pyuff.UFF(str(p))
        u.write_sets(dsets, mode="overwrite")
    except OSError as exc:
        raise InputError(f"cannot write the UFF file: {one_line(exc)}", file=p,
                         hint="check the folder exists and is writable") from None
    except Exception as exc:  # pyuff raises bare Exception
        raise InputError(f"cannot write the UFF file: {one_line(exc)}", file=p) from None


def _record(func_type, rsp, ref, x0, dx, data, *, id1, id2, id5, ordinate, denom=None,
            abscissa=(18, "Frequency", "Hz"), binary=False, func_id=0, ver_num=0, nodes=None):
    """One pyuff UFF 58 dict (even abscissa)."""
    spec, lab, unit = ordinate
    d = {"type": 58, "binary": int(bool(binary)), "func_type": func_type, "func_id": func_id,
         "ver_num": ver_num, "load_case_id": 0,
         "id1": id1, "id2": id2, "id3": "NONE", "id4": f"x0={x0!r} dx={dx!r}", "id5": id5,
         "rsp_ent_name": rsp[0], "rsp_node": rsp[1], "rsp_dir": rsp[2],
         "ref_ent_name": ref[0], "ref_node": ref[1], "ref_dir": ref[2],
         "abscissa_spacing": 1, "abscissa_spec_data_type": abscissa[0],
         "abscissa_axis_lab": abscissa[1], "abscissa_axis_units_lab": abscissa[2],
         "ordinate_spec_data_type": spec, "ordinate_len_unit_exp": _SPEC_LENGTH.get(
             _SPEC_QUANTITY.get(spec, ""), 0), "ordinate_force_unit_exp": int(spec == 13),
         "ordinate_axis_lab": lab, "ordinate_axis_units_lab": unit,
         "data": np.ascontiguousarray(data), "x": x0 + np.arange(len(data)) * dx}
    if denom is not None:
        d.update(orddenom_spec_data_type=denom[0], orddenom_force_unit_exp=int(denom[0] == 13),
                 orddenom_axis_lab=denom[1], orddenom_axis_units_lab=denom[2])
    return d


def _ent(point: str) -> str:
    s = re.sub(r"\s+", "_", point)[:10]
    return s or "NONE"


def _uniform_step(f: np.ndarray, what: str) -> float:
    df = float(f[1] - f[0])
    if not np.allclose(np.diff(f), df, rtol=1e-9, atol=0):
        raise InputError(f"{what} are not evenly spaced", hint="UFF 58 is written with even "
                         "abscissa spacing only")
    return df


def write_frf(frfset, path, *, binary: bool = False) -> None:
    """Write an FRF set as UFF 58: an FRF record (type 4) and a coherence record (type 6) per
    output/input pair, after UFF 151 and 164 (SI).

    Parameters
    ----------
    frfset : FRFSet
        Evenly spaced lines; channels along ±X/±Y/±Z.
    path : path-like
    binary : bool
        Write 58b records (IEEE doubles) instead of ASCII (12 significant digits).
    """
    from .. import __version__
    from ..frf import FRFSet

    if not isinstance(frfset, FRFSet):
        raise InputError(f"write_frf needs an FRFSet, got {type(frfset).__name__}")
    f = np.asarray(frfset.frequency, float)
    df = _uniform_step(f, "the FRF lines")
    nodes = _node_numbers([c.point for c in frfset.inputs + frfset.outputs])
    outq = _OUTPUT_OF[frfset.quantity]
    num = (_QUANTITY_SPEC[outq], outq.capitalize(), QUANTITIES[outq])
    den = (13, "Force", "N")
    tau = next((s.get("exponential_tau_s") for s in frfset.processing
                if isinstance(s, dict) and s.get("step") == "window"), None)
    band = (frfset.meta or {}).get("excited_band_hz")
    id2 = _id_line([f"modaltool {__version__}", f"estimator={_q(frfset.estimator)}",
                    f"n_averages={frfset.n_averages}"]
                   + ([f"fs={frfset.sample_rate!r}"] if frfset.sample_rate else []))
    dsets = _header_sets("modaltool FRF set")
    k = 0
    for i, o in enumerate(frfset.outputs):
        for j, r in enumerate(frfset.inputs):
            rsp = (_ent(o.point), nodes[o.point], _dir_code(o))
            ref = (_ent(r.point), nodes[r.point], _dir_code(r))
            id5 = _id_line(([f"tau={float(tau)!r}"] if tau else [])
                           + ([f"band={float(band[0])!r}:{float(band[1])!r}"] if band else [])
                           + [f"rsp_unit={_q(o.unit)}", f"ref_unit={_q(r.unit)}"])
            names = f"{_q(o.name)} / {_q(r.name)}"
            k += 1
            dsets.append(_record(4, rsp, ref, float(f[0]), df, frfset.H[i, j].astype(complex),
                                 id1=_id_line([f"FRF {names}"]), id2=id2, id5=id5,
                                 ordinate=num, denom=den, binary=binary, func_id=k))
            k += 1
            dsets.append(_record(6, rsp, ref, float(f[0]), df,
                                 np.asarray(frfset.coherence[i, j], float),
                                 id1=_id_line([f"Coherence {names}"]), id2=id2, id5=id5,
                                 ordinate=(0, "Coherence", "NONE"), binary=binary, func_id=k))
    _write(path, dsets)


from ._uff_more import (describe, describe_lines, read_capture, read_modes,  # noqa: E402
                        write_capture, write_modes)
