"""Several references (issue 23): the poly-reference fit beside the one-denominator fit and
sdypy-EMA, as whole processes, on the sets that have several references.

- the two-direction TCP test: `tests/data/tcp_xy_model.yaml` (12, 20.0 along +X, 20.1 along +Y,
  47 Hz, ζ 1.5 %) simulated hit along +X and along +Y (5 hits each, force noise 0.05 N,
  response noise 2e-3 m/s²), `modaltool frf hx.h5 hy.h5 --merge`;
- the ULiège frame (3 accelerometers × 74 hammer points, by reciprocity 3 references), when
  its data are under ``--data`` (``benchmarks/prepare_real_data.py``; not redistributable).

For each: ``modaltool fit FILE -o report.yaml`` (no options: the references chosen
automatically), the same with ``--references none`` (one common denominator, the
single-reference estimate) and a script of numpy and sdypy-EMA alone that loads the same FRFs
(all of them as rows) from an ``.npz`` and runs its LSCF at its best: its band set to the
reference modes' range, order 80, and for each reference frequency the stable pole nearest it
picked from its own chart (``bench_fit.pick_stable``: better picks than a person could make).
Best wall and CPU time of ``--repeat`` runs after one warm-up, and the modes found against the
reference (within 0.5 %, one to one, ``real_data.score``).

    python benchmarks/bench_references.py [--data DIR] [--repeat 3]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from _timing import child, machine  # noqa: E402
from bench_fit import pick_stable, user_env  # noqa: E402
from real_data import SETS, load, present, score  # noqa: E402

TCP_MODEL = HERE.parent / "tests" / "data" / "tcp_xy_model.yaml"
TCP_SPEC = {"ref_hz": [12.0, 20.0, 20.1, 47.0], "match": 0.002}

PEER = """
import sys, warnings
import numpy as np
from sdypy import EMA
d = np.load(sys.argv[1])
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    m = EMA.Model(frf=np.conj(d["H"]), freq=d["f"], lower=float(d["band"][0]),
                  upper=float(d["band"][1]), pol_order_high=80, frf_form="accelerance")
    m.get_poles(method="lscf", show_progress=False)
    freqs, damps = pick_stable(m, list(d["targets"]))
np.savez(sys.argv[2], freqs=np.array(freqs), damps=np.array(damps))
"""


def tcp_file(folder: Path) -> Path:
    """The two-direction TCP test as the commands a user types."""
    run = [sys.executable, "-m", "modaltool"]
    for d in ("X", "Y"):
        subprocess.run(run + ["simulate", str(TCP_MODEL), "-o", str(folder / f"h{d}.h5"),
                              "--hit", f"tcp:+{d}", "--hits", "5", "--noise-force", "0.05",
                              "--noise-response", "2e-3", "--seed", str(3 + (d == "Y"))],
                       check=True, capture_output=True)
    out = folder / "xy.frf.h5"
    subprocess.run(run + ["frf", str(folder / "hX.h5"), str(folder / "hY.h5"), "--merge", "-o",
                          str(out)], check=True, capture_output=True)
    return out


def frame_file(data: str, folder: Path) -> Path | None:
    if not present(data, "plane_uliege_meca0062"):
        return None
    from modaltool.io import write_frf

    out = folder / "frame.frf.h5"
    write_frf(load(data, "plane_uliege_meca0062"), out)
    return out


def best_of(argv, env, repeat, cleanup=None):
    runs = []
    for _ in range(repeat + 1):
        if cleanup:
            cleanup()
        runs.append(child(argv, env))
    return min(r[0] for r in runs[1:]), min(r[1] for r in runs[1:])


def modes_of(report: Path):
    from modaltool.io.report import read_report

    return read_report(report)


def run_set(name, path, spec, folder, repeat):
    import inspect

    from modaltool.io import read_frf

    rows = []
    rep = folder / f"{name}.report.yaml"
    for label, extra in (("modaltool fit (no options: references chosen)", []),
                         ("modaltool fit --references none (one denominator)",
                          ["--references", "none"])):
        argv = [sys.executable, "-m", "modaltool", "fit", str(path), "-o", str(rep)] + extra
        w, c = best_of(argv, user_env(), repeat, lambda: rep.unlink(missing_ok=True))
        s = score(modes_of(rep), spec)
        rows.append((label, w, c, s["found"], len(spec["ref_hz"]), s["invented"] + s["split"]))
    frf = read_frf(path)
    npz, res = folder / f"{name}.npz", folder / f"{name}.peer.npz"
    ref = spec["ref_hz"]
    np.savez(npz, f=frf.frequency, H=frf.H.reshape(-1, frf.frequency.size),
             band=np.array([0.8 * min(ref), 1.1 * max(ref)]), targets=np.array(ref))
    script = folder / "peer.py"
    script.write_text("import numpy as np\n" + inspect.getsource(pick_stable) + PEER)
    argv = [sys.executable, str(script), str(npz), str(res)]
    best = None
    for env in (user_env(), user_env(OPENBLAS_NUM_THREADS="1")):
        wc = best_of(argv, env, repeat)
        if best is None or wc[1] < best[1]:
            best = wc
    d = np.load(res)
    picked = SimpleNamespace(modes=[SimpleNamespace(frequency_hz=float(x)) for x in d["freqs"]])
    s = score(picked, spec)
    rows.append(("sdypy-EMA LSCF 80, band and picks at the reference", best[0], best[1],
                 s["found"], len(ref), s["invented"] + s["split"]))
    return frf, rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=os.environ.get("MODALTOOL_REALDATA", "../realdata"))
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    print(f"machine: {machine()}; whole processes, best of {a.repeat} after a warm-up")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sets = [("tcp_two_directions", tcp_file(folder), TCP_SPEC)]
        fr = frame_file(a.data, folder)
        if fr is not None:
            sets.append(("plane_uliege_meca0062", fr, SETS["plane_uliege_meca0062"]))
        else:
            print(f"(the ULiège frame is not under {a.data}: benchmarks/prepare_real_data.py)")
        for name, path, spec in sets:
            frf, rows = run_set(name, path, spec, folder, a.repeat)
            print(f"\n{name}: {frf.n_out} outputs x {frf.n_in} inputs x {frf.frequency.size} "
                  f"lines; reference {', '.join(f'{x:g}' for x in spec['ref_hz'])} Hz")
            print("| what | wall s | CPU s | found | others/split |")
            print("|---|---:|---:|---:|---:|")
            for label, w, c, found, of, other in rows:
                print(f"| {label} | {w:.2f} | {c:.2f} | {found} of {of} | {other} |")
            peer_cpu = rows[2][2]
            print(f"speed-up over sdypy-EMA (CPU, whole process): {peer_cpu / rows[0][2]:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
