"""Streaming continuous HDF5 captures (DESIGN.md §4.1 standard layout) hit by hit from disk."""
from __future__ import annotations

import numpy as np

from ..capture import Channel
from ..errors import InputError
from ._util import check_fs_option, reading
from .hdf5 import (_capture_meta, _convert, _dataset, _force_channel, _open, _read_multichannel,
                   _sample_rate)

__all__ = ["open_stream"]


def open_stream(path, *, force=None, response=None, fs=None, fs_attr=None, force_column=None,
                min_bytes: int = 0):
    """A :class:`~modaltool.stream.StreamCapture` of a continuous capture of the standard layout
    (``force (n,)``, ``response (n_ch, n)``), or None when the file is another layout or holds
    fewer than ``min_bytes`` of samples (then :func:`read_capture` reads it whole).

    The file is opened again for each piece read, so no handle is held between reads.
    """
    from ..stream import StreamCapture

    force = force if force is not None else force_column
    if response is not None:
        return None
    with reading(path, "the HDF5 capture"):
        fs = check_fs_option(fs)
        with _open(path) as f:
            if "force" not in f and force is None:
                return None
            ds_f = _dataset(f, force or "force", "force", "--force PATH")
            ds_r = f.get("response")
            if ds_r is None or ds_f.ndim != 1 or getattr(ds_r, "ndim", 0) != 2:
                return None
            n = int(ds_f.shape[0])
            if n * (ds_r.shape[0] + 1) * 8 < min_bytes:
                return None
            if ds_r.shape[1] != n:
                raise InputError(f"force has {n} samples but 'response' has {ds_r.shape[1]}",
                                 hint="every channel must have the same length; export the "
                                      "record again")
            for ds, role in ((ds_f, "force"), (ds_r, "response")):
                if ds.dtype.kind not in "fiu":
                    raise InputError(f"{role} dataset {ds.name!r} holds {ds.dtype} values, not "
                                     "real numbers", hint="store samples as floating-point numbers")
            # channels and unit factors from the same code as read_capture, on unit samples
            cname, point, direction, unit, sens, recorded = _force_channel(ds_f)
            one, q = _convert(np.ones(1), unit, "force", sens, f"force dataset {ds_f.name!r}")
            if q != "force":
                raise InputError(f"force dataset {ds_f.name!r} is in {unit!r}, not a force unit",
                                 hint="store the hammer force in N, kN or lbf (attribute unit)")
            f_factor = float(one[0])
            fchan = Channel(cname or "", point, direction, "force", recorded or unit or "N", sens)
            _, factors, chans = _read_multichannel(ds_r, np.ones((ds_r.shape[0], 1)), 1)
            r_factor = factors[:, 0].copy()
            rate = _sample_rate(f, [ds_f, ds_r], fs, fs_attr)
            meta = _capture_meta(f)
            f_name, r_name = ds_f.name, ds_r.name
    meta.update(source=str(path), format="hdf5", force_point=fchan.point,
                force_direction=list(fchan.direction), streamed=True)

    def reader(a, b):
        with reading(path, "the HDF5 capture"), _open(path) as h:
            fx = h[f_name][a:b].astype(np.float64)
            rx = h[r_name][:, a:b].astype(np.float64)
        fx *= f_factor
        rx *= r_factor[:, None]
        return fx, rx

    def force_reader(a, b):
        with reading(path, "the HDF5 capture"), _open(path) as h:
            fx = h[f_name][a:b].astype(np.float64)
        fx *= f_factor
        return fx

    return StreamCapture(rate, n, fchan, tuple(chans), meta, reader, force_reader)
