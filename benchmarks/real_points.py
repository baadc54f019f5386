"""The automatic fit on each of the lab frame's 74 hammer-point files alone: 74 real FRF sets.

The ULiège MECA0062 frame (``plane_uliege_meca0062`` in ``real_data.py``) was measured one
hammer point at a time: each SignalCalc file ``orig/sec_lab/DPsv000NN.mat`` holds the FRFs of
one hammer point to the 3 accelerometers. Fitted alone, each file is a small real set with the
test's noise, leakage and light damping, and the same 13 reference modes (the author's PolyMAX
poles of all 74 points, not every one of which a single point excites). A rule tuned on one
file shows here whether it holds on the 73 others: how many reference modes each file gives
(within 0.5 %, one-to-one), the poles beside them, and the candidates.

    PYTHONPATH=. python benchmarks/real_points.py --data ../realdata [--without NAME]
    PYTHONPATH=. python benchmarks/real_points.py --data ../realdata --channels SET
    PYTHONPATH=. python benchmarks/real_points.py --data ../realdata --inputs SET

``DIR`` is ``--data`` or ``$MODALTOOL_REALDATA`` (the folder ``real_data.py`` reads; the files
are not in the repository: their licence is not stated). ``--without close_partners`` runs
the same fits with that step of the selection left out, to see what it changes.
``--channels SET`` fits instead each output channel of ``real_data.py``'s set ``SET`` alone
(the rail wheel's 12 simultaneous channels, the wing's 18 measurements): a mode that recurs
in independent channels is not one channel's noise or leakage; poles beside the list are
counted within 2 % of the reference range. ``--inputs SET`` fits each input (hammer point)
of the set alone likewise (the pyuff beam's 3, ModeLAB's 9).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

#: the steps of the selection that ``--without`` can leave out (name -> module attribute)
STEPS = {"close_partners": "modaltool.fitting.selection:close_partners"}


def _without(name: str) -> None:
    """Replace a selection step by one that changes nothing (for a comparison)."""
    import importlib

    mod, attr = STEPS[name].split(":")
    setattr(importlib.import_module(mod), attr, lambda f, Y, q, lam, d, **k: (lam, []))


def score(got, ref, tol=0.005):
    """The reference modes matched one-to-one (in order, each to the nearest free pole within
    ``tol``), and the rest of ``got``."""
    used: set = set()
    matched = []
    for r in ref:
        free = [i for i, g in enumerate(got) if i not in used and abs(g - r) / r <= tol]
        if free:
            used.add(min(free, key=lambda i: abs(got[i] - r)))
            matched.append(r)
    return matched, [got[i] for i in range(len(got)) if i not in used]


def _channels(rd, root, name, axis):
    """Each output (``axis`` 0) or input (1) channel of set ``name`` as an FRF set of its own:
    (label, set)."""
    from dataclasses import replace

    frf = rd.load(root, name)
    chans = frf.outputs if axis == 0 else frf.inputs
    for k, ch in enumerate(chans):
        sl = (slice(k, k + 1),) if axis == 0 else (slice(None), slice(k, k + 1))
        coh = None if frf.coherence is None else frf.coherence[sl]
        one = chans[k:k + 1]
        yield f"{name} {ch.name}", replace(
            frf, H=frf.H[sl], coherence=coh,
            **({"outputs": one} if axis == 0 else {"inputs": one}))


def _frame_files(folder):
    from modaltool.io import read_frf

    for p in sorted(folder.glob("DPsv*.mat")):
        yield p.name, read_frf(p)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=os.environ.get("MODALTOOL_REALDATA", "../realdata"))
    ap.add_argument("--without", choices=sorted(STEPS), action="append", default=[])
    ap.add_argument("--channels", metavar="SET", help="each output channel of this set alone")
    ap.add_argument("--inputs", metavar="SET", help="each input of this set alone")
    a = ap.parse_args(argv)
    import real_data as rd

    from modaltool.errors import FitError
    from modaltool.fitting.core import fit_modes

    for name in a.without:
        _without(name)
    one = a.channels or a.inputs
    if one:
        if a.channels and a.inputs:
            ap.error("give --channels or --inputs, not both")
        if one not in rd.SETS or not rd.present(a.data, one):
            print(f"{one}: not a set of real_data.py present under {a.data}")
            return 2
        spec = rd.SETS[one]
        items = list(_channels(rd, a.data, one, 0 if a.channels else 1))
        ref, tol = spec["ref_hz"], spec["match"]
        what = f"{len(items)} {'output channels' if a.channels else 'inputs'} of {one}, each alone"
    else:
        folder = Path(a.data) / "plane_uliege_meca0062" / "orig" / "sec_lab"
        items = list(_frame_files(folder))
        if not items:
            print(f"{folder}: no DPsv*.mat files (build the data folder with "
                  "benchmarks/prepare_real_data.py)")
            return 2
        ref, tol = rd.SETS["plane_uliege_meca0062"]["ref_hz"], 0.005
        what = f"{len(items)} hammer-point files of the ULiège frame, 3 accelerometers each"
    lo, hi = 0.98 * min(ref), 1.02 * max(ref)
    print(f"{what}; {len(ref)} reference modes, matched within {100 * tol:g} %"
          + (f"; without {', '.join(a.without)}" if a.without else ""))
    print("| FRFs | found | beside the list, Hz | candidates, Hz | fit s |")
    print("|---|---:|---|---|---:|")
    total = n_beside = n_cand = n_err = 0
    per_mode = dict.fromkeys(ref, 0)
    t_all = 0.0
    for label, frf in items:
        t0 = time.process_time()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                model = fit_modes(frf)
        except FitError as e:
            n_err += 1
            print(f"| {label} | 0 | error: {e} | – | – |")
            continue
        dt = time.process_time() - t0
        t_all += dt
        got = [m.frequency_hz for m in model.modes]
        matched, beside = score(got, ref, tol)
        beside = [x for x in beside if lo <= x <= hi]
        found = len(matched)
        for r in matched:
            per_mode[r] += 1
        cand = [c["frequency_hz"] for c in model.meta.get("candidates", [])]
        total += found
        n_beside += len(beside)
        n_cand += len(cand)
        print(f"| {label} | {found} | {', '.join(f'{x:.2f}' for x in beside) or '–'} | "
              f"{', '.join(f'{x:.2f}' for x in cand) or '–'} | {dt:.2f} |")
    print(f"\ntotal: {total} of {len(ref) * len(items)} reference modes, {n_beside} poles beside "
          f"the list, {n_cand} candidates, {n_err} fits refused; fit CPU {t_all:.0f} s")
    print("FRF sets that find each reference mode: "
          + ", ".join(f"{r:g} Hz {n}" for r, n in per_mode.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
