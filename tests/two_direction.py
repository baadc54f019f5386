"""The simulated two-direction TCP test of issue 23: a close pair at 20.0 Hz (+X) and 20.1 Hz
(+Y) beside 12 and 47 Hz, ζ 1.5 % (``tests/data/tcp_xy_model.yaml``), hit once along +X and
once along +Y, and the two captures merged into one FRF set with the references ``tcp:+X`` and
``tcp:+Y`` — made through the command functions, as

    modaltool simulate tests/data/tcp_xy_model.yaml -o hx.h5 --hits 3
    modaltool simulate tests/data/tcp_xy_model.yaml -o hy.h5 --hits 3 --hit tcp:+Y
    modaltool frf hx.h5 hy.h5 --merge -o xy.frf.h5

makes them (under a second)."""
from __future__ import annotations

from pathlib import Path

MODEL = Path(__file__).parent / "data" / "tcp_xy_model.yaml"
DIRECTIONS = ("+X", "+Y")


def make_two_direction_set(folder, *, n_hits: int = 3, **simulate_options) -> dict:
    """Write ``hx.h5``, ``hy.h5`` and their merge ``xy.frf.h5`` into ``folder``.

    Parameters
    ----------
    folder : path-like
        An existing folder (a test's ``tmp_path``).
    n_hits : int
        Hits per capture (default 3).
    **simulate_options
        More options of :func:`modaltool.measure.synth.simulate` for both captures
        (``noise_force``, ``noise_response``, ``seed``: the +Y capture gets ``seed + 1``).

    Returns
    -------
    dict
        ``{"model": MODEL, "hx": path, "hy": path, "merged": path}``.
    """
    from modaltool.jobs.measure import merged_frf_job, simulate_file

    folder = Path(folder)
    seed = simulate_options.pop("seed", 0)
    paths = {}
    for k, d in enumerate(DIRECTIONS):
        paths["h" + d[1].lower()] = p = folder / f"h{d[1].lower()}.h5"
        simulate_file(MODEL, p, n_hits=n_hits, hit=f"tcp:{d}", seed=seed + k, **simulate_options)
    merged = folder / "xy.frf.h5"
    merged_frf_job([paths["hx"], paths["hy"]], out=merged)
    return {"model": MODEL, **paths, "merged": merged}
