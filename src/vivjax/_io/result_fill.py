"""The time series of an open result file (:mod:`vivjax._io.results_file`) filled chunk by
chunk: created by the first chunk where the file was not laid out, otherwise written in
place from an output index on (grown where too short), and cut to the outputs written.

Imports the layout (:mod:`vivjax._io.result_layout`).
"""

from __future__ import annotations

import numpy as np

from vivjax._io.result_layout import QUANTITIES, _create, _name, _time_scale


def _write_chunk(f, n0, time, quantities):
    """Write one chunk's outputs from output ``n0`` on into the open result file."""
    n = time.shape[0]
    if "time" not in f:
        _time_scale(f, time)
        scales = {k: f[k]["arc_length"] for k in ("nodes", "segments", "joints")}
        for key in QUANTITIES:
            _create(f, key, quantities[key], scales, time)
        return
    _time_scale(f, time, n0)
    for group in {q[0] for q in QUANTITIES.values()}:
        _time_scale(f[group], time, n0)
    for key in QUANTITIES:
        ds = f[QUANTITIES[key][0]][_name(key)]
        if ds.shape[0] < n0 + n:
            ds.resize((n0 + n,) + ds.shape[1:])
        ds[n0 : n0 + n] = np.asarray(quantities[key], dtype=np.float64)


def _truncate(f, n):
    """Cut every time series of the file to its first ``n`` outputs."""
    f["time"].resize((n,))
    for group in {q[0] for q in QUANTITIES.values()}:
        f[group]["time"].resize((n,))
    for key in QUANTITIES:
        ds = f[QUANTITIES[key][0]][_name(key)]
        ds.resize((n,) + ds.shape[1:])
