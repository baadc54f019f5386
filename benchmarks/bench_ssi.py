"""Benchmark of SSI-cov (issue 25): 16 channels at 1 kHz for 10 minutes, 4 references, orders to 60.

The record is simulated from a known modal model by the exact modal-coordinate recursion
``q_{t+1} = exp(λ/fs) q_t + e_t`` (complex white e; ``y = Σ φ_r Re q_r`` plus 5 % white sensor
noise), the same as tests/test_ssi.py. Prints the wall time of ``ssi_cov`` (correlations and the
realisation separately too), the peak memory of the process, and the clusters of the
stabilisation diagram against the true modes.

    python benchmarks/bench_ssi.py [--seconds 600] [--f-min 5]
"""
from __future__ import annotations

import argparse
import math
import platform
import resource
import time

import numpy as np

from modaltool.fitting.ssi import output_correlations, ssi_block_rows, ssi_cov, ssi_from_correlations
from modaltool.fitting.stabilisation import cluster_poles, stabilisation_diagram

FS = 1000.0
MODES = [(12.0, 0.02), (27.0, 0.015), (41.0, 0.01), (66.0, 0.02)]
N_CH, REFS = 16, [0, 4, 8, 12]


def simulate(seconds, seed=0):
    from scipy.signal import lfilter

    rng = np.random.default_rng(seed)
    n = int(seconds * FS)
    phi = rng.standard_normal((len(MODES), N_CH))
    y = np.zeros((N_CH, n))
    for (f, z), p in zip(MODES, phi, strict=True):
        w = 2 * math.pi * f
        mu = np.exp(complex(-z * w, w * math.sqrt(1 - z * z)) / FS)
        q = lfilter([1.0], [1.0, -mu], rng.standard_normal(n) + 1j * rng.standard_normal(n))
        y += np.outer(p, q.real / q.real.std())
    y += 0.05 * y.std(axis=1, keepdims=True) * rng.standard_normal(y.shape)
    return y


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--f-min", type=float, default=5.0)
    args = ap.parse_args()
    y = simulate(args.seconds)
    orders = list(range(2, 62, 2))
    i, _ = ssi_block_rows(FS, N_CH, len(REFS), max(orders), args.f_min)
    t0 = time.perf_counter()
    R = output_correlations(y, FS, refs=REFS, max_lag=2 * i - 1)
    t1 = time.perf_counter()
    ssi_from_correlations(R, FS, orders, block_rows=i)
    t2 = time.perf_counter()
    per = ssi_cov(y, FS, orders, refs=REFS, f_min_hz=args.f_min)
    t3 = time.perf_counter()
    print(f"{platform.processor() or platform.machine()}, numpy {np.__version__}")
    print(f"{N_CH} x {y.shape[1]} samples, {len(REFS)} references, orders 2..60, {i} block rows "
          f"(Toeplitz {i * N_CH} x {i * len(REFS)})")
    print(f"correlations {t1 - t0:.2f} s, realisation {t2 - t1:.2f} s, ssi_cov {t3 - t2:.2f} s, "
          f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    clusters = cluster_poles(stabilisation_diagram(per, (args.f_min, 100.0)))
    for c in clusters:
        f0, z0 = min(MODES, key=lambda m: abs(m[0] - c.frequency_hz))
        print(f"  {c.frequency_hz:8.3f} Hz (true {f0:g}, {100 * (c.frequency_hz / f0 - 1):+.3f} %)"
              f"  ζ {c.damping_ratio:.4f} (true {z0:g}, {100 * (c.damping_ratio / z0 - 1):+.1f} %)"
              f"  {c.n_orders} orders")


if __name__ == "__main__":
    main()
