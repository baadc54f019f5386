"""Streaming continuous HDF5 captures (DESIGN.md §4.1 standard layout) hit by hit from disk."""
from __future__ import annotations

import numpy as np

from ..capture import Channel
from ..errors import InputError
from ._util import check_fs_option, reading
from .hdf5 import (_capture_meta, _convert, _dataset, _force_channel, _open, _read_multichannel,
                   _read_response_paths, _sample_rate)

__all__ = ["open_stream"]


def open_stream(path, *, force=None, response=None, fs=None, fs_attr=None, force_column=None,
                min_bytes: int = 0):
    """A :class:`~modaltool.stream.StreamCapture` of a continuous capture — the standard layout
    (``force (n,)``, ``response (n_ch, n)``) or one dataset per channel (``response=[paths]``) —
    or None when the file is segmented or holds fewer than ``min_bytes`` of samples (then
    :func:`read_capture` reads it whole).

    The file is opened again for each piece read, so no handle is held between reads.
    """
    from ..stream import StreamCapture

    force = force if force is not None else force_column
    with reading(path, "the HDF5 capture"):
        fs = check_fs_option(fs)
        with _open(path) as f:
            if "force" not in f and force is None:
                return None
            ds_f = _dataset(f, force or "force", "force", "--force PATH")
            if ds_f.ndim != 1:
                return None
            n = int(ds_f.shape[0])
            if response is None:
                ds_r = f.get("response")
                if ds_r is None or getattr(ds_r, "ndim", 0) != 2:
                    return None
                dss, plan = [ds_r], [(ds_r.name, c) for c in range(ds_r.shape[0])]
            else:  # one dataset per channel (or a multi-channel one under another name)
                paths = [response] if isinstance(response, (str, bytes)) else list(response)
                dss = [_dataset(f, str(p), "response", "--response PATH") for p in paths]
                if any(d.ndim not in (1, 2) for d in dss):
                    return None
                plan = [(d.name, c) for d in dss
                        for c in ([None] if d.ndim == 1 else range(d.shape[0]))]
            if n * (len(plan) + 1) * 8 < min_bytes:
                return None
            for ds in (ds_f, *dss):
                if ds.dtype.kind not in "fiu":
                    raise InputError(f"dataset {ds.name!r} holds {ds.dtype} values, not real "
                                     "numbers", hint="store samples as floating-point numbers")
                if ds.shape[-1] != n:
                    raise InputError(f"force has {n} samples but {ds.name!r} has "
                                     f"{ds.shape[-1]}", hint="every channel must have the same "
                                                             "length; export the record again")
            # channels and unit factors from the same code as read_capture, on unit samples
            cname, point, direction, unit, sens, recorded = _force_channel(ds_f)
            one, q = _convert(np.ones(1), unit, "force", sens, f"force dataset {ds_f.name!r}")
            if q != "force":
                raise InputError(f"force dataset {ds_f.name!r} is in {unit!r}, not a force unit",
                                 hint="store the hammer force in N, kN or lbf (attribute unit)")
            f_factor = float(one[0])
            fchan = Channel(cname or "", point, direction, "force", recorded or unit or "N", sens)
            if response is None:
                _, factors, chans = _read_multichannel(dss[0], np.ones((len(plan), 1)), 1)
                r_factor = factors[:, 0].copy()
            else:
                _, parts, chans = _read_response_paths(
                    f, paths, 1, samples=lambda d: np.ones(d.shape[:-1] + (1,)))
                r_factor = np.array([float(np.ravel(x)[0]) for x in parts])
                names = [c.name for c in chans]
                dup = sorted({x for x in names if names.count(x) > 1})
                if dup:
                    raise InputError(f"duplicate channel name {dup[0]!r}",
                                     hint="give each channel its own name")
            rate = _sample_rate(f, [ds_f, *dss], fs, fs_attr)
            meta = _capture_meta(f)
            f_name = ds_f.name
    meta.update(source=str(path), format="hdf5", force_point=fchan.point,
                force_direction=list(fchan.direction), streamed=True)

    def reader(a, b):
        with reading(path, "the HDF5 capture"), _open(path) as h:
            fx = h[f_name][a:b].astype(np.float64)
            if len({name for name, _ in plan}) == 1 and plan[0][1] is not None:
                rx = h[plan[0][0]][:, a:b].astype(np.float64)
            else:
                rx = np.empty((len(plan), b - a))
                for i, (name, row) in enumerate(plan):
                    rx[i] = h[name][a:b] if row is None else h[name][row, a:b]
        fx *= f_factor
        rx *= r_factor[:, None]
        return fx, rx

    def force_reader(a, b):
        with reading(path, "the HDF5 capture"), _open(path) as h:
            fx = h[f_name][a:b].astype(np.float64)
        fx *= f_factor
        return fx

    return StreamCapture(rate, n, fchan, tuple(chans), meta, reader, force_reader)
