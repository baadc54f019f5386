"""The automatic fit on real measured FRF sets, against the published (or the author's) modes.

The sets are not in the repository (their licences do not all allow it, and the project commits
no fetched data): each is read from ``DIR/<name>/frf.npz`` with arrays ``freq`` (Hz), ``H``
``[n_out, n_in, n_f]``, optionally ``coh`` — made from the public sources listed in
docs/fitting.md (the MIT-licensed pyuff beam ships in tests/data/real as its own text files).
Two sets read an analyser's files as saved instead: ``plane_uliege_point1`` one SignalCalc
``.mat`` through modaltool's reader, ``plane_uliege_time`` the time record each of the frame's
files keeps, turned into FRFs by modaltool (one hit per hammer point) and merged.
``DIR`` is ``--data`` or ``$MODALTOOL_REALDATA``; ``--check`` exits 1 when a set misses its bar.

The data folder is built from the sources' git mirrors by ``benchmarks/prepare_real_data.py``.
Two sets are the same FRFs written to an FRF file that records the capture's sample rate
(``sample_rate``): the pyuff beam at 2000 Hz and the rail wheel at 10000 Hz, whose top modes
lie above fs/2.56 (issue 22).

    PYTHONPATH=. python benchmarks/real_data.py --data ../realdata [--peer] [--peer-default]

prints a table per set and mode: modaltool with no options, the reference, with ``--peer``
sdypy-EMA's LSCF with its band set to the reference modes' range and the stable pole nearest
each reference picked from its own stabilisation chart (the peer at its best), and with
``--peer-default`` sdypy-EMA with its defaults on the whole measured band, its modes from its
own ``select_closest_poles`` at the reference (``peer_default`` says exactly what it gets).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

G = 9.80665
#: name -> how to label it, its reference modes (Hz) and the bar the fit must meet
SETS = {
    "plane_uliege_meca0062": {
        "what": "aircraft-like frame, 3 accelerometers x 74 hammer points (ULiege MECA0062)",
        "ref_hz": [18.843, 40.122, 87.852, 89.652, 97.071, 105.200, 118.013, 125.214, 125.584,
                   129.952, 135.276, 143.372, 166.266],
        "ref_from": "the author's PolyMAX poles (src/main.py)", "scale": G,
        "also_hz": [39.7],
        "also_from": "a peak the author's list lacks: in every channel of hammer point 1's file "
                     "and in the sum of all 222 FRFs (docs/fitting.md)",
        "bar_found": 13, "match": 0.005},
    "beam_pyuff": {
        "what": "free beam, 1 accelerometer, hammer at 3 points (pyuff example data)",
        "ref_hz": [51.5, 142.2, 278.7, 460.4, 687.2, 958.5],
        "ref_from": "peaks of the summed FRFs (no published values)", "scale": 1.0,
        "bar_found": 6, "match": 0.005},
    "beam_pyuff_mislabelled": {
        "what": "the same beam with the sensor named as if it sat at hammer point 1",
        "data": "beam_pyuff", "sensor_at": "p1",
        "ref_hz": [51.5, 142.2, 278.7, 460.4, 687.2, 958.5],
        "ref_from": "as beam_pyuff", "scale": 1.0, "bar_found": 6, "match": 0.005},
    "plate_spruce_1L": {
        "what": "free spruce plate 1L, one accelerometer, one hammer point (PoliMi soundboards)",
        "data": "plates_spruce_polimi", "plate": 0, "quantity": "mobility",
        "ref_key": "f0s_plate_1L", "ref_from": "the authors' peak-picked frequencies",
        "scale": 1.0, "bar_found": 31, "match": 0.01, "split_tol": 0.003, "extra_ok": True},
    "plate_spruce_2L": {
        "what": "free spruce plate 2L, as 1L",
        "data": "plates_spruce_polimi", "plate": 2, "quantity": "mobility",
        "ref_key": "f0s_plate_2L", "ref_from": "the authors' peak-picked frequencies",
        "scale": 1.0, "bar_found": 23, "match": 0.01, "split_tol": 0.003, "extra_ok": True},
    "beam_modelab": {
        "what": "beam, 1 accelerometer, hammer at 9 points (ModeLAB example)",
        "ref_hz": [111.99, 306.86, 596.37, 974.14], "ref_from": "ModeLAB Example/modeshapes.png",
        "scale": 1.0, "bar_found": 4, "match": 0.002, "band": (65.0, 1000.0)},
    "wheel_polimi": {
        "what": "free rail-vehicle wheel, 12 axial accelerometers x 1 hammer point (PoliMi course data)",
        "ref_hz": [667.3, 1625.3, 2848.0, 4256.3],
        "ref_from": "a student report's single-mode fits of the 4 axial modes (Report_1, Table 3)",
        "scale": 1.0, "bar_found": 4, "match": 0.005, "extra_ok": True},
    "beam_pyuff_fs2000": {
        "what": "the pyuff beam as an FRF file that records the capture's sample rate, 2000 Hz "
                "(lines to fs/2: its 958.5 Hz mode lies above fs/2.56 = 781 Hz; issue 22)",
        "data": "beam_pyuff", "sample_rate": 2000.0,
        "ref_hz": [51.5, 142.2, 278.7, 460.4, 687.2, 958.5],
        "ref_from": "as beam_pyuff", "scale": 1.0, "bar_found": 6, "match": 0.005},
    "wheel_polimi_fs10000": {
        "what": "the rail wheel as an FRF file that records a sample rate of 10000 Hz (lines "
                "to fs/2: its 4256 Hz mode lies above fs/2.56 = 3906 Hz; issue 22)",
        "data": "wheel_polimi", "sample_rate": 10000.0,
        "ref_hz": [667.3, 1625.3, 2848.0, 4256.3], "ref_from": "as wheel_polimi",
        "scale": 1.0, "bar_found": 4, "match": 0.005, "extra_ok": True},
    "plane_uliege_point1": {
        "what": "the frame's first analyser file as it was saved (SignalCalc .mat, hammer at P01, "
                "3 accelerometers), read by modaltool's reader",
        "data": "plane_uliege_meca0062", "file": "orig/sec_lab/DPsv00001.mat",
        "ref_hz": [18.843, 40.122, 87.852, 89.652, 97.071, 105.200, 118.013, 125.214, 125.584,
                   129.952, 135.276, 143.372, 166.266],
        "ref_from": "the author's PolyMAX poles of all 74 points (src/main.py); one hammer point "
                    "need not excite them all; the list lacks a mode near 39.6 Hz (a peak in "
                    "every channel of this file and in the sum of all 222 FRFs)",
        "scale": 1.0, "bar_found": 13, "match": 0.005, "extra_ok": True},
    "plane_uliege_time": {
        "what": "the frame from its time records (the last hit each file kept: force + 3 "
                "accelerations, 512 Hz, 8 s), FRFs by modaltool, one hit per hammer point",
        "data": "plane_uliege_meca0062", "time": True,
        "ref_hz": [18.843, 40.122, 87.852, 89.652, 97.071, 105.200, 118.013, 125.214, 125.584,
                   129.952, 135.276, 143.372, 166.266],
        "ref_from": "as plane_uliege_meca0062", "scale": 1.0,
        "also_hz": [39.7], "also_from": "as plane_uliege_meca0062",
        "bar_found": 13, "match": 0.005},
    "wing_wsu_openmodal": {
        "what": "cruise-missile wing (Wright State lab), 18 roving FRFs to one point (OpenModal "
                "CSV export), accelerance to the Nyquist line",
        "labels": True,
        "ref_hz": [13.552, 51.792, 125.146, 167.766, 228.097, 328.404],
        "ref_from": "the median over the 18 points of the students' SDOF fits (vtb7_4, "
                    "Sources/Testing/ModalAnalysisresults/*NaturalFreq notebooks)",
        "scale": 1.0, "bar_found": 6, "match": 0.005, "extra_ok": True},
    "hammer_vtoolbox_case1": {
        "what": "one H1 FRF, structure undocumented (vibration_toolbox data/case1.mat, MIT)",
        "data": "hammer_vtoolbox", "ref_hz": [212.0925],
        "ref_from": "the sdof_cf doctest in vibration_toolbox/ema.py (lines 500-1000)",
        "scale": 1.0, "bar_found": 1, "match": 0.005},
    "hammer_vtoolbox_case2": {
        "what": "one H1 FRF, structure undocumented (vibration_toolbox data/case2.mat, MIT)",
        "data": "hammer_vtoolbox", "H_key": "H_case2", "coh_key": "coh_case2",
        "ref_hz": [192.5938], "ref_from": "the mdof_cf doctest in vibration_toolbox/ema.py",
        "scale": 1.0, "bar_found": 1, "match": 0.005},
}


def load(root, name):
    """The FRFSet of set ``name`` under ``root``: sensors ``s1…`` (their positions are not
    documented), hammer points ``p1…`` (+Z unless the set says). A set with ``sample_rate``
    is the same FRFs written to an FRF file that records that rate and read back."""
    frf = _load(root, name)
    fs = SETS[name].get("sample_rate")
    return frf if fs is None else _via_frf_file(frf, fs)


def _via_frf_file(frf, fs):
    """``frf`` as modaltool reads it from an FRF file (HDF5) that records the sample rate
    ``fs`` (Hz) of its capture, as ``modaltool frf`` writes one."""
    import tempfile
    from dataclasses import replace

    from modaltool.io import read_frf, write_frf

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "set.frf.h5"
        write_frf(replace(frf, sample_rate=float(fs)), path)
        return read_frf(path)


def _load(root, name):
    from modaltool.model.capture import Channel
    from modaltool.measure.frf import FRFSet

    spec = SETS[name]
    folder = Path(root) / spec.get("data", name)
    if spec.get("file"):  # an analyser's file as saved, through modaltool's own reader
        from modaltool.io import read_frf

        return read_frf(folder / spec["file"])
    if spec.get("time"):
        return _from_time_records(folder)
    if not (folder / "frf.npz").exists():
        return _load_text(folder, spec)
    d = np.load(folder / "frf.npz")
    if "plate" in spec:  # one FRF per plate; the reference is the authors' peak list
        H = d["H_plates"][spec["plate"]][None, None, :]
        ref = np.asarray(d[spec["ref_key"]], float)
        spec["ref_hz"] = [float(x) for x in ref[(ref > d["freq"][0]) & (ref < d["freq"][-1])]]
        return FRFSet(d["freq"], H, None, (Channel.from_name("s1:+Z", "velocity"),),
                      (Channel.from_name("p1:+Z", "force"),), quantity="mobility")
    H = d[spec.get("H_key", "H")] * spec["scale"]
    n_out, n_in = H.shape[:2]
    dirs = d["in_dirs"] if "in_dirs" in d.files else ["Z"] * n_in
    outs = tuple(Channel.from_name(f"s{k + 1}:+Z", "acceleration") for k in range(n_out))
    if spec.get("sensor_at"):  # the label mistake: the sensor named as a hammer point
        outs = (Channel.from_name(f"{spec['sensor_at']}:+Z", "acceleration"),) + outs[1:]
    ins = tuple(Channel.from_name(f"p{j + 1}:+{dirs[j]}", "force") for j in range(n_in))
    if spec.get("labels"):  # the channel names the export gives
        outs = tuple(Channel.from_name(str(n), "acceleration") for n in d["out_labels"])
        ins = tuple(Channel.from_name(str(n), "force") for n in d["in_labels"])
    ck = spec.get("coh_key", "coh")
    coh = d[ck] if ck in d.files else None
    return FRFSet(d["freq"], H, coh, outs, ins)


def _load_text(folder, spec):
    """pyuff's example files as shipped in tests/data/real: ``meas_point_K.txt``, one complex
    accelerance per line from 0 Hz at 1 Hz (the DC line dropped), hammer at point K."""
    from modaltool.model.capture import Channel
    from modaltool.measure.frf import FRFSet

    files = sorted(folder.glob("meas_point_*.txt"))
    if not files:
        raise FileNotFoundError(f"{folder}: no frf.npz and no meas_point_*.txt")
    H = np.array([[complex(x) for x in p.read_text().split()] for p in files])[None, :, 1:]
    f = np.arange(1, H.shape[-1] + 1, dtype=float)
    out = spec.get("sensor_at") or "s1"
    ins = tuple(Channel.from_name(f"p{k + 1}:+Z", "force") for k in range(len(files)))
    return FRFSet(f, H * spec["scale"], None, (Channel.from_name(f"{out}:+Z", "acceleration"),),
                  ins)


def _from_time_records(folder):
    """The frame's FRFs estimated by modaltool from the time record each analyser file keeps
    (its last hit): read with the SignalCalc reader, the hammer point and direction of each
    file from ``frf.npz`` (``source_files``, ``in_dirs``), each with no options (the hit QA
    keeps all 74 band-limited pulses), merged."""
    from dataclasses import replace

    from modaltool.io import read_capture
    from modaltool.measure.frf import estimate_frf, merge_inputs
    from modaltool.model.capture import Channel

    d = np.load(folder / "frf.npz")
    sensors = {"chan2": "s1:+Z", "chan3": "s2:+Z", "chan4": "s3:+Z"}
    sets, names = [], []
    for j, (f, dr) in enumerate(zip(d["source_files"], d["in_dirs"], strict=True)):
        cap = read_capture(folder / "orig" / str(f), channel_map=sensors)
        cap = replace(cap, force_channel=Channel.from_name(f"p{j + 1}:+{dr}", "force", "N"))
        sets.append(estimate_frf(cap))
        names.append(str(f))
    return merge_inputs(sets, names=names)


def present(root, name) -> bool:
    """Whether set ``name`` can be read under ``root``."""
    spec = SETS[name]
    folder = Path(root) / spec.get("data", name)
    if spec.get("file"):
        return (folder / spec["file"]).exists()
    if spec.get("time"):
        return (folder / "frf.npz").exists() and (folder / "orig").is_dir()
    return (folder / "frf.npz").exists() or any(folder.glob("meas_point_*.txt"))


def score(model, spec) -> dict:
    """One-to-one pairing of the fitted modes with the reference (within ``match``)."""
    ref = list(spec["ref_hz"])
    got = [m.frequency_hz for m in model.modes]
    lo = spec.get("band", (min(ref) * 0.8, max(ref) * 1.1))
    pairs, used = {}, set()
    for r in ref:
        c = [(abs(g - r) / r, i) for i, g in enumerate(got) if i not in used]
        if c and min(c)[0] <= spec["match"]:
            used.add(min(c)[1])
            pairs[r] = min(c)[1]
    inside = [i for i, g in enumerate(got) if lo[0] <= g <= lo[1]]
    # a mode the reference list lacks, with the evidence in the set's "also_from"
    also = [i for i in inside if i not in used
            and any(abs(got[i] - a) <= 0.01 * a for a in spec.get("also_hz", ()))]
    extra = [i for i in inside if i not in used and i not in also]
    tol = spec.get("split_tol", spec["match"])
    split = sum(1 for i in extra if any(abs(got[i] - got[j]) / got[j] < tol for j in used))
    return {"found": len(pairs), "of": len(ref), "pairs": pairs, "split": split,
            "invented": len(extra) - split, "got": got, "also": [got[i] for i in also],
            "outside": [g for g in got if not lo[0] <= g <= lo[1]]}


def peer(frf, spec, order=80):
    """sdypy-EMA LSCF at its best: its band set to the reference modes' range, and for each
    reference the stable pole nearest it picked from its own chart (``bench_fit.pick_stable``:
    better picks than a person could make, who does not know the answer)."""
    from sdypy import EMA

    from bench_fit import pick_stable

    ref = spec["ref_hz"]
    f = frf.frequency
    H = np.conj(frf.H.reshape(-1, f.size))  # sdypy-EMA's e^(-jωt) convention
    lo, hi = spec.get("band", (0.8 * min(ref), 1.1 * max(ref)))
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = EMA.Model(frf=H, freq=f, lower=lo, upper=hi, pol_order_high=order,
                      frf_form="accelerance")
        m.get_poles(method="lscf", show_progress=False)
        picks = {}
        for r in ref:
            fr, zr = pick_stable(m, [r])
            if fr:
                picks[r] = (fr[0], zr[0])
    return picks, time.perf_counter() - t


def peer_default(frf, spec):
    """sdypy-EMA with its defaults on the whole measured band: ``Model(frf=H, freq=f,
    lower=f[0], upper=f[-1], frf_form=<the set's quantity>)`` (its own ``lower=50``,
    ``upper=10000`` Hz would cut the band; ``pol_order_high`` stays 100), ``get_poles()``
    (LSCF), then ``select_closest_poles(reference)`` with its defaults (``f_window=50``,
    stable within 0.1 % in frequency and 5 % in damping against the previous order). Its API
    gives modes only through a person on its chart (``select_poles``, a GUI) or from
    approximate frequencies, so the reference list is what it is given; a pick counts when it
    is within the set's ``match`` of its reference, one pole per reference. The FRFs go in as
    measured (e^(+jωt)): the convention its ``select_closest_poles`` works in (on their
    conjugates, which ``peer`` gives it, its stable poles have negative frequencies and it
    returns zeros)."""
    from sdypy import EMA

    ref = list(spec["ref_hz"])
    f = frf.frequency
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = EMA.Model(frf=frf.H.reshape(-1, f.size), freq=f, lower=float(f[0]),
                      upper=float(f[-1]), frf_form=frf.quantity)
        m.get_poles(show_progress=False)
        m.select_closest_poles(ref)
    got = [(abs(fr - r) / r, r, float(fr), float(zr)) for r, fr, zr in
           zip(ref, np.asarray(m.nat_freq, float), np.asarray(m.nat_xi, float), strict=True)
           if fr > 0 and abs(fr - r) / r <= spec["match"]]
    picks, used = {}, set()
    for _, r, fr, zr in sorted(got):  # a pole picked for two references counts for the nearer
        if round(fr, 9) not in used:
            used.add(round(fr, 9))
            picks[r] = (fr, zr)
    return picks, time.perf_counter() - t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=os.environ.get("MODALTOOL_REALDATA", "../realdata"))
    ap.add_argument("--peer", action="store_true",
                    help="also run sdypy-EMA at its best (band and picks at the reference)")
    ap.add_argument("--peer-default", action="store_true",
                    help="also run sdypy-EMA with its defaults on the whole band (picks by "
                         "its select_closest_poles at the reference)")
    ap.add_argument("--check", action="store_true",
                    help="exit 1 when a set misses its bar (found, split, invented)")
    ap.add_argument("sets", nargs="*", default=list(SETS))
    a = ap.parse_args(argv)
    from types import SimpleNamespace as Refused  # a model with no modes, for a refused fit

    from modaltool.errors import DataQualityWarning, FitError
    from modaltool.fitting import fit_modes

    failed = []
    for name in a.sets:
        spec = SETS[name]
        if not present(a.data, name):
            print(f"{name}: not found under {a.data}", file=sys.stderr)
            continue
        t_read = time.perf_counter()
        with warnings.catch_warnings(record=True) as said:
            warnings.simplefilter("always", DataQualityWarning)
            frf = load(a.data, name)  # the time records' FRF estimation warns too
            t = time.perf_counter()
            try:
                model = fit_modes(frf)
            except FitError as e:  # a set the fit refuses counts as nothing found
                model = Refused(modes=(), meta={"fit": {"fit_error": f"refused: {e}"}})
        dt = time.perf_counter() - t
        s = score(model, spec)
        print(f"\n### {name}: {spec['what']}; {frf.n_out}x{frf.n_in}x{frf.frequency.size} "
              f"lines, df {frf.frequency[1] - frf.frequency[0]:.4g} Hz")
        read = f" (+ {t - t_read:.1f} s to read)" if t - t_read > 0.5 else ""
        print(f"modaltool (no options): {dt:.1f} s{read}, {s['found']} of {s['of']} found, "
              f"{s['invented']} others, {s['split']} split, {len(s['outside'])} outside the "
              f"reference range ({', '.join(f'{g:.4g}' for g in s['outside']) or '-'} Hz); fit error "
              f"{model.meta['fit']['fit_error']}; {len(said)} warning(s)")
        single = None
        if (model.meta or {}).get("fit", {}).get("references", {}).get("side", "none") != "none":
            t1 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DataQualityWarning)
                single = fit_modes(frf, references="none")
            s1 = score(single, spec)
            print(f"modaltool with one common denominator (--references none): "
                  f"{time.perf_counter() - t1:.1f} s, {s1['found']} of {s1['of']} found, "
                  f"{s1['invented']} others, {s1['split']} split; fit error "
                  f"{single.meta['fit']['fit_error']}")
        picks = {}
        if a.peer:
            picks, pt = peer(frf, spec)
            print(f"sdypy-EMA LSCF (order 80), band and picks at the reference: {pt:.1f} s, "
                  f"{len(picks)} of {len(spec['ref_hz'])} picked")
        default = {}
        if a.peer_default:
            default, pt = peer_default(frf, spec)
            print(f"sdypy-EMA defaults (LSCF order 100, whole band {frf.frequency[0]:.4g}-"
                  f"{frf.frequency[-1]:.4g} Hz, select_closest_poles at the reference): "
                  f"{pt:.1f} s, {len(default)} of {len(spec['ref_hz'])} within "
                  f"{100 * spec['match']:.2g} %")
        cols = [c for c, on in (("one denominator Hz | ζ % |", single is not None),
                                ("sdypy-EMA best Hz | ζ % |", a.peer),
                                ("sdypy-EMA default Hz | ζ % |", a.peer_default)) if on]
        print("| reference Hz | modaltool Hz | ζ % | MPC |" + "".join(" " + c for c in cols))
        print("|---:|---:|---:|---:|" + "---:|---:|" * len(cols))
        for r in spec["ref_hz"]:
            i = s["pairs"].get(r)
            row = f"| {r:.3f} | " + (f"{model.modes[i].frequency_hz:.3f} | "
                                     f"{100 * model.modes[i].damping_ratio:.3f} | "
                                     f"{model.modes[i].mpc:.3f} |" if i is not None else "- | - | - |")
            one = {}
            if single is not None:
                j = s1["pairs"].get(r)
                if j is not None:
                    one[r] = (single.modes[j].frequency_hz, single.modes[j].damping_ratio)
            for on, got in ((single is not None, one), (a.peer, picks), (a.peer_default, default)):
                if on:
                    p = got.get(r)
                    row += f" {p[0]:.3f} | {100 * p[1]:.3f} |" if p else " - | - |"
            print(row)
        paired = set(s["pairs"].values())
        others = [m.frequency_hz for i, m in enumerate(model.modes) if i not in paired]
        if others:
            print("- modes beside the reference: " + ", ".join(f"{x:.2f}" for x in others) + " Hz"
                  + (f" ({', '.join(f'{x:.2f}' for x in s['also'])} Hz: {spec['also_from']})"
                     if s["also"] else ""))
        for c in (model.meta or {}).get("candidates") or []:
            ref = any(abs(c["frequency_hz"] - r) <= spec["match"] * r for r in spec["ref_hz"])
            print(f"- candidate, not a mode: {c['frequency_hz']:.3f} Hz, ζ "
                  f"{100 * c['damping_ratio']:.3f} %" + (" (A REFERENCE MODE)" if ref else "")
                  + ": " + "; ".join(c["reasons"]))
        for w in dict.fromkeys(str(w.message) for w in said):  # each text once
            print(f"- warning: {w}")
        if a.check and not meets_bar(s, spec):
            failed.append(name)
    if failed:
        print(f"below the bar: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def meets_bar(s, spec) -> bool:
    """The bar of a set: found at least ``bar_found``, no split mode, nothing invented (except
    beside a peak-picked list)."""
    return (s["found"] >= spec["bar_found"] and s["split"] == 0
            and (spec.get("extra_ok") or s["invented"] == 0))


if __name__ == "__main__":
    sys.exit(main())
