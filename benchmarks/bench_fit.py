"""Benchmark of the automatic modal fit (issue 3, item 10; issue 15, item 4).

A synthetic FRF set: 30 outputs x 1 input, 0-500 Hz at 0.25 Hz, accelerance, 6 modes from 18 to
380 Hz with damping 0.5-5 % and a close pair at 145 and 147.9 Hz, complex noise at 40 dB SNR
(relative to each FRF's RMS). modaltool's automatic fit (no options) beside sdypy-EMA's LSCF
at its best: its band set to the modes' range (lower=5, upper=450 Hz), order 50, the stable
pole nearest each true frequency picked from its own chart (better than a person clicking),
then its LSFD. Time and accuracy (worst relative frequency and damping error, lowest MAC) side
by side, in one run:

- in-process: the fit alone, from the FRF array to modes with shapes (best of --repeat);
- whole process: as a user runs them, a fresh Python each time (best of --repeat wall and
  CPU = user + system of the child, after one warm-up run, bytecode caching on):
  ``modaltool fit FILE.frf.h5 -o report.yaml`` and a script of numpy and sdypy-EMA alone that
  loads the same FRFs from an .npz and runs sdypy-EMA as above (with its BLAS as installed and
  with one thread; the better of the two).

    python benchmarks/bench_fit.py [--repeat 3] [--seed 0] [--markdown]
"""
from __future__ import annotations

import os

# in-process, both libraries run with one BLAS thread, as modaltool's command line does
# (modaltool/threads.py); the whole processes below get the peer's BLAS as installed as well
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402  (the variable must be set before numpy is imported)
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from _timing import child, machine  # noqa: E402  (benchmarks/, the script's folder)
from modaltool.model.capture import Channel
from modaltool.fitting import fit_modes
from modaltool.measure.frf import FRFSet
from modaltool.model.modal import ModalModel, Mode, mac, synthesize

TRUE = [(18.0, 0.02), (62.0, 0.01), (145.0, 0.005), (147.9, 0.008), (260.0, 0.03), (380.0, 0.05)]
N_OUT = 30
#: sdypy-EMA's band, Hz: the modes' range (its best, as issue 15 measured it)
PEER_BAND = (5, 450)


def make_frf(seed: int = 0, snr_db: float = 40.0):
    """The benchmark FRF set and its true modal model."""
    rng = np.random.default_rng(seed)
    x = (np.arange(N_OUT) + 0.5) / N_OUT
    outs = tuple(Channel.from_name(f"p{i}:+X", "acceleration") for i in range(N_OUT))
    ins = (Channel.from_name("p0:+X", "force"),)
    modes = []
    for k, (f, z) in enumerate(TRUE):
        shape = np.sin((k + 1) * np.pi * x + 0.3 * k) + 0.2 * rng.standard_normal(N_OUT)
        shape = 0.3 * shape / np.max(np.abs(shape))
        if abs(shape[0]) < 0.1:
            shape[0] = 0.15
        modes.append(Mode(f, z, shape=shape))
    model = ModalModel(modes, outs, ins)
    freq = np.arange(0.25, 500.0 + 1e-9, 0.25)
    H = synthesize(model, freq)
    rms = np.sqrt(np.mean(np.abs(H) ** 2, axis=-1, keepdims=True))
    noise = rms * 10 ** (-snr_db / 20) * (rng.standard_normal(H.shape)
                                          + 1j * rng.standard_normal(H.shape)) / np.sqrt(2)
    return FRFSet(freq, H + noise, None, outs, ins), model


def errors(freqs, damps, shapes, model):
    """Worst relative frequency and damping errors, lowest MAC, missed and spurious counts."""
    used, df, dz, mm, missed = set(), 0.0, 0.0, 1.0, 0
    for k, t in enumerate(model.modes):
        cand = [(abs(f - t.frequency_hz) / t.frequency_hz, i) for i, f in enumerate(freqs)
                if i not in used]
        if not cand or min(cand)[0] > 0.01:
            missed += 1
            continue
        d, i = min(cand)
        used.add(i)
        df = max(df, d)
        dz = max(dz, abs(damps[i] - t.damping_ratio) / t.damping_ratio)
        mm = min(mm, mac(shapes[i], t.shape))
    return dict(df=df, dz=dz, mac=mm, missed=missed, spurious=len(freqs) - len(used))


def run_modaltool(frf, model):
    t0 = time.perf_counter()
    fit = fit_modes(frf)
    dt = time.perf_counter() - t0
    e = errors([m.frequency_hz for m in fit.modes], [m.damping_ratio for m in fit.modes],
               [m.shape for m in fit.modes], model)
    return dt, e


def pick_stable(m, targets, df=0.01, dz=0.05):
    """Hand-like picks on sdypy-EMA's stabilisation chart: for each target (true) frequency the
    stable pole (frequency 1 %, damping 5 % against the previous order) nearest it, at any
    order — better picks than a person could make, who does not know the truth. (sdypy-EMA 0.31's own ``select_closest_poles`` matches the targets
    against its signed frequencies, all negative for the physical poles here, and returns
    zeros, so the pick is done here, as a person clicking on the chart would.)"""
    pole_ind, freqs, damps = [], [], []
    orders = len(m.all_poles)

    # sdypy-EMA's LSCF returns poles as -ln(z)/dt: a physical pole has Im < 0 and Re > 0
    # (its own complex_freq_to_freq_and_damp gives it a negative frequency and ζ > 0)
    def fz(p):
        return abs(p) / (2 * np.pi), p.real / abs(p)

    for ft in targets:
        found, best = None, None
        for j in range(1, orders):
            cur = np.asarray(m.all_poles[j])
            prev = np.asarray(m.all_poles[j - 1])
            for i in np.flatnonzero((cur.imag < 0) & (cur.real > 0)):
                f1, z1 = fz(cur[i])
                if abs(f1 - ft) / ft > 0.01:
                    continue
                q = prev[np.argmin(np.abs(prev - cur[i]))]
                f0, z0 = fz(q)
                if abs(f1 - f0) / f1 < df and z0 > 0 and abs(z1 - z0) / z0 < dz:
                    if best is None or abs(f1 - ft) < best:
                        best, found = abs(f1 - ft), (j, int(i), f1, z1)
        if found is None:
            continue
        pole_ind.append(found[:2])
        freqs.append(found[2])
        damps.append(found[3])
    m.pole_ind = np.asarray(pole_ind, dtype=int)
    m.nat_freq, m.nat_xi = np.array(freqs), np.array(damps)
    return freqs, damps


def run_sdypy(frf, model):
    from sdypy import EMA

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # sdypy-EMA's LSFD takes the FRFs in the e^(-jωt) sign convention (MAC 0.02 with
        # modaltool's e^(+jωt) FRFs, 0.86 with their conjugates): give it the conjugates
        m = EMA.Model(frf=np.conj(frf.H[:, 0, :]), freq=frf.frequency, lower=PEER_BAND[0],
                      upper=PEER_BAND[1], pol_order_high=50, frf_form="accelerance",
                      driving_point=0)
        m.get_poles(method="lscf", show_progress=False)
        freqs, damps = pick_stable(m, [t.frequency_hz for t in model.modes])
        _, A = m.get_constants(method="lsfd")
    dt = time.perf_counter() - t0
    e = errors(freqs, damps, [A[:, i] for i in range(A.shape[1])], model)
    return dt, e


PEER_MAIN = """
import sys, warnings
import numpy as np
from sdypy import EMA
d = np.load(sys.argv[1])
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    m = EMA.Model(frf=np.conj(d["H"][:, 0, :]), freq=d["f"], lower=float(d["band"][0]),
                  upper=float(d["band"][1]), pol_order_high=50, frf_form="accelerance",
                  driving_point=0)
    m.get_poles(method="lscf", show_progress=False)
    freqs, damps = pick_stable(m, list(d["targets"]))
    _, A = m.get_constants(method="lsfd")
np.savez(sys.argv[2], freqs=freqs, damps=damps, A=A)
"""


def peer_script() -> str:
    """The peer as a user's script: numpy and sdypy-EMA only (not this module, not modaltool),
    the same calls as :func:`run_sdypy`, the picks saved for the parent to score."""
    import inspect

    return "import numpy as np\n" + inspect.getsource(pick_stable) + PEER_MAIN


def user_env(**extra) -> dict:
    """The environment of a user's shell: bytecode caching on (pip installs compile it; this
    sandbox sets PYTHONDONTWRITEBYTECODE, which recompiles every module on every start)."""
    from modaltool.threads import BLAS_THREAD_VARIABLES

    env = {k: v for k, v in os.environ.items()
           if k != "PYTHONDONTWRITEBYTECODE" and k not in BLAS_THREAD_VARIABLES}
    env.update(extra)
    return env


def whole_process(frf, model, seed, repeat) -> dict:
    """Best wall and CPU of modaltool's and the peer's whole processes on the same FRFs, after
    one warm-up run each (bytecode cached, files in the page cache, as a user's second run).
    The peer runs with its BLAS as installed and with one thread (OPENBLAS_NUM_THREADS=1, what
    modaltool's CLI sets for itself), and gets the better of the two; its picks are scored."""
    from modaltool.io import write_frf

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        h5 = Path(tmp) / "partA.frf.h5"
        write_frf(frf, h5)
        npz = Path(tmp) / "partA.npz"
        np.savez(npz, f=frf.frequency, H=frf.H, band=np.array(PEER_BAND, float),
                 targets=np.array([m.frequency_hz for m in model.modes]))
        script = Path(tmp) / "peer.py"
        script.write_text(peer_script())
        res = Path(tmp) / "peer_out.npz"
        cmds = {"modaltool": ([sys.executable, "-m", "modaltool", "fit", str(h5), "-o",
                               str(Path(tmp) / "r.yaml")], [user_env()]),
                "sdypy": ([sys.executable, str(script), str(npz), str(res)],
                          [user_env(), user_env(OPENBLAS_NUM_THREADS="1")])}
        for name, (argv, envs) in cmds.items():
            best = None
            for env in envs:
                runs = []
                for k in range(repeat + 1):
                    (Path(tmp) / "r.yaml").unlink(missing_ok=True)
                    runs.append(child(argv, env))
                w, c = min(r[0] for r in runs[1:]), min(r[1] for r in runs[1:])
                if best is None or c < best[1]:
                    best = (w, c)
            out[name] = best
        d = np.load(res)
        out["sdypy_errors"] = errors(list(d["freqs"]), list(d["damps"]),
                                     [d["A"][:, i] for i in range(d["A"].shape[1])], model)
    return out


def small_file(repeat) -> dict:
    """Issue 15's small FRF file (sample_data/bump.h5 -> 3 x 1 x 2560 lines, 4 modes):
    ``modaltool fit`` as a whole process, and the start-up floor of what it imports."""
    from modaltool.io import write_frf
    from modaltool.jobs.measure import frf_from_file

    sample = Path(__file__).resolve().parents[1] / "sample_data" / "bump.h5"
    with tempfile.TemporaryDirectory() as tmp:
        h5 = Path(tmp) / "bump.frf.h5"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            write_frf(frf_from_file(sample), h5)
        rows = {}
        for name, argv in (("modaltool fit bump.frf.h5", [sys.executable, "-m", "modaltool", "fit",
                                                          str(h5), "-o", str(Path(tmp) / "r.yaml")]),
                           ("python -c 'import numpy, h5py, yaml, click' (its import floor)",
                            [sys.executable, "-c", "import numpy, h5py, yaml, click"])):
            runs = []
            for _ in range(repeat + 1):
                (Path(tmp) / "r.yaml").unlink(missing_ok=True)
                runs.append(child(argv, user_env()))
            rows[name] = (min(r[0] for r in runs[1:]), min(r[1] for r in runs[1:]))
    return rows


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--markdown", action="store_true", help="print a Markdown table")
    a = p.parse_args(argv)
    frf, model = make_frf(a.seed)
    import contextlib
    import io

    rows = []
    for name, fn in (("modaltool fit (automatic)", run_modaltool),
                     (f"sdypy-EMA LSCF 50, band {PEER_BAND[0]}-{PEER_BAND[1]} Hz, "
                      "its own chart's picks + LSFD", run_sdypy)):
        try:
            with contextlib.redirect_stderr(io.StringIO()):  # sdypy-EMA's progress bars
                runs = [fn(frf, model) for _ in range(a.repeat)]
        except ImportError:
            rows.append((name, None, None))
            continue
        rows.append((name, min(r[0] for r in runs), runs[0][1]))
    whole = whole_process(frf, model, a.seed, a.repeat) if all(r[1] for r in rows) else {}
    print(f"machine: {machine()}")
    print(f"data: {N_OUT} outputs x 1 input, {frf.frequency.size} lines 0.25-500 Hz, "
          f"6 modes {', '.join(f'{f:g} Hz/{100 * z:g} %' for f, z in TRUE)}, 40 dB SNR, "
          f"seed {a.seed}; times = best of {a.repeat}")
    head = ["method", "in-process s", "whole process wall s", "whole process CPU s",
            "max |df|/f", "max |dz|/z", "min MAC", "missed", "spurious"]
    lines = []
    for (name, t, e), key in zip(rows, ("modaltool", "sdypy")):
        if t is None:
            lines.append([name, "not installed"] + [""] * 7)
            continue
        w = whole.get(key, (float("nan"), float("nan")))
        lines.append([name, f"{t:.3f}", f"{w[0]:.2f}", f"{w[1]:.2f}", f"{e['df']:.2e}",
                      f"{e['dz']:.2e}", f"{e['mac']:.6f}", str(e["missed"]), str(e["spurious"])])
    if a.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for r in lines:
            print("| " + " | ".join(r) + " |")
    else:
        w = [max(len(h), *(len(r[i]) for r in lines)) for i, h in enumerate(head)]
        print("  ".join(h.ljust(x) for h, x in zip(head, w)))
        for r in lines:
            print("  ".join(c.ljust(x) for c, x in zip(r, w)))
    if whole:
        e = whole["sdypy_errors"]
        print(f"sdypy-EMA as a whole process (its picks scored): max |df|/f {e['df']:.2e}, "
              f"max |dz|/z {e['dz']:.2e}, min MAC {e['mac']:.6f}, missed {e['missed']}")
        m, s = whole["modaltool"], whole["sdypy"]
        print(f"speed-up, whole process: {s[0] / m[0]:.2f}x wall, {s[1] / m[1]:.2f}x CPU; "
              f"in-process: {rows[1][1] / rows[0][1]:.2f}x")
    print("\nthe small FRF file of issue 15 (sample_data/bump.h5 -> 3 x 1 x 2560 lines), whole "
          f"processes, best of {a.repeat} after a warm-up:")
    for name, (w, c) in small_file(a.repeat).items():
        print(f"  {name:70s} wall {w:.2f} s  CPU {c:.2f} s")


if __name__ == "__main__":
    main()
