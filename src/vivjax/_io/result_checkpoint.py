"""The checkpoints of a dynamic run (:mod:`vivjax._io.results_file`): the state after a
chunk's last output (position, velocity and lift-model states, soil and in-line VIV states
where there are any, time, output count, solver steps) read back from a chunk's arrays as a
restart point, and written as the ``/checkpoint`` group of a result file with a SHA-256
digest of it.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

_CHECKPOINT_FIELDS = (("position", "m"), ("velocity", "m/s"), ("lift", "1"))


def _checkpoint_digest(time: float, outputs: int, arrays) -> str:
    h = hashlib.sha256(f"{time!r} {outputs}".encode())
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


def _end_of(arrays) -> int:
    return int(arrays["first"]) + arrays["time"].shape[0]


def _checkpoint_of(arrays) -> dict:
    ck = {name: arrays[f"state_{name}"] for name, _ in _CHECKPOINT_FIELDS}
    ck["soil"] = arrays["state_soil"] if "state_soil" in arrays else None
    ck["inline"] = arrays["state_inline"] if "state_inline" in arrays else None
    ck["time"] = float(arrays["state_time"])
    ck["outputs"] = _end_of(arrays)
    ck["solver_steps"] = int(json.loads(str(arrays["state_attrs"])).get("solver_steps", 0))
    return ck


def _write_checkpoint(f, arrays, outputs: int):
    """``/checkpoint``: the state after the last output (position, velocity, lift), its
    time, output count, the chunk's attributes and a SHA-256 ``digest`` of them."""
    g = f.create_group("checkpoint")
    data = [arrays[f"state_{name}"] for name, _ in _CHECKPOINT_FIELDS]
    for (name, units), a in zip(_CHECKPOINT_FIELDS, data, strict=True):
        g.create_dataset(name, data=a).attrs.update(
            units=units, long_name=f"{name} of the last saved state (restart point)"
        )
    if "state_soil" in arrays:  # a soil seabed: per node q, z_m, u_m and s
        data.append(arrays["state_soil"])
        g.create_dataset("soil", data=arrays["state_soil"]).attrs.update(
            units="N/m, m, m, m",
            long_name="soil states of the last saved state: per node the resistance q "
            "(N/m), the largest penetration z_m (m), the largest uplift below it u_m (m) "
            "and the uplift past the suction peak s (m)",
        )
    if "state_inline" in arrays:  # in-line VIV: per segment two amplitude estimators
        data.append(arrays["state_inline"])
        g.create_dataset("inline", data=arrays["state_inline"]).attrs.update(
            units="m2/s2, m2/s2, m2/s4, m2/s4 (in-line, then cross-flow)",
            long_name="in-line VIV states of the last saved state: per segment the in-line "
            "then the cross-flow estimator (p1, p2 of v^2; q1, q2 of a^2)",
        )
    time = float(arrays["state_time"])
    g.attrs["time"] = time
    g.attrs["outputs"] = outputs
    g.attrs.update(json.loads(str(arrays["state_attrs"])))
    g.attrs["digest"] = _checkpoint_digest(time, outputs, data)
