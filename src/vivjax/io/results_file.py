"""HDF5 result files: the public layout, CF-style attributes and atomic writes.

Layout (see README, "Result files"): root attributes ``vivjax_version``, ``config``,
``created``; ``/time``; groups ``/nodes``, ``/segments``, ``/joints``, ``/reactions`` with a
time axis; the same groups under ``/static`` without it; ``/modes``. Every dataset has
``units`` and ``long_name`` attributes, and its axes are HDF5 dimension scales (``time``,
``nodes/arc_length``, ``segments/arc_length``, ``joints/arc_length``, ``component``), so
xarray opens each group with the h5netcdf engine with named dimensions.

Files are written to ``NAME.partial`` next to the target and renamed into place when
complete (``os.replace`` is atomic on POSIX), so an interrupted run never leaves a
truncated file under the final name. A dynamic run appends its chunks to resizable
datasets as it goes.
"""

from __future__ import annotations

import contextlib
import datetime
import hashlib
import json
import os
import sys
from pathlib import Path

import h5py
import numpy as np

from vivjax import __version__
from vivjax.errors import RunError, UserError

QUANTITIES = {
    # name: (group, units, long_name, per)
    "position": ("nodes", "m", "node position", "nodes"),
    "velocity": ("nodes", "m/s", "node velocity", "nodes"),
    "effective_tension": ("segments", "N", "effective tension", "segments"),
    "wall_tension": ("segments", "N", "wall tension", "segments"),
    "axial_stress": ("segments", "Pa", "axial stress in the wall", "segments"),
    "bending_stress": ("segments", "Pa", "bending stress at the outer fibre", "segments"),
    "max_tensile_stress": (
        "segments",
        "Pa",
        "maximum tensile stress (axial + bending)",
        "segments",
    ),
    "curvature": ("joints", "1/m", "curvature", "joints"),
    "bending_moment": ("joints", "N m", "bending moment", "joints"),
    "reaction_bottom": ("reactions", "N", "force of the bottom support on the riser", None),
    "reaction_top": ("reactions", "N", "force of the top support on the riser", None),
}


def _name(key):
    return {"reaction_bottom": "bottom", "reaction_top": "top"}.get(key, key)


def _scale(ds, name, units, long_name):
    ds.attrs["units"] = units
    ds.attrs["long_name"] = long_name
    ds.make_scale(name)
    return ds


def _write_axes(root, arc):
    """Dimension scales of one layout root (the file root or /static)."""
    g = root.require_group("nodes")
    nodes = _scale(
        g.create_dataset("arc_length", data=arc["nodes"]),
        "nodes_arc_length",
        "m",
        "unstretched arc length of the node from the bottom end",
    )
    g = root.require_group("segments")
    segs = _scale(
        g.create_dataset("arc_length", data=arc["segments"]),
        "segments_arc_length",
        "m",
        "unstretched arc length of the segment midpoint",
    )
    g = root.require_group("joints")
    joints = _scale(
        g.create_dataset("arc_length", data=arc["joints"]),
        "joints_arc_length",
        "m",
        "unstretched arc length of the joint",
    )
    root.require_group("reactions")
    return {"nodes": nodes, "segments": segs, "joints": joints}


def _component_scale(g):
    """The ``component`` coordinate (x, y, z) of a group, created once."""
    if "component" not in g:
        ds = g.create_dataset("component", data=["x", "y", "z"], dtype=h5py.string_dtype())
        ds.attrs["units"] = "1"
        ds.attrs["long_name"] = "vector component (x, y horizontal, z up)"
        ds.make_scale("component")
    return g["component"]


def _time_scale(g, time, n0=None, reserve=False):
    """The group's own ``time`` coordinate (a copy of /time): created (its space reserved
    for ``time.size`` outputs with ``reserve``), or written from output ``n0`` on (by
    default its end), grown where it is too short."""
    time = np.asarray(time, dtype=np.float64)
    if "time" not in g:
        extra = {"dcpl": _early()} if reserve else {}
        ds = g.create_dataset("time", data=time, maxshape=(None,), chunks=(256,), **extra)
        ds.attrs.update(units="s", long_name="time")
        ds.make_scale("time")
        return ds
    ds = g["time"]
    n0 = ds.shape[0] if n0 is None else n0
    if ds.shape[0] < n0 + time.size:
        ds.resize((n0 + time.size,))
    ds[n0 : n0 + time.size] = time
    return ds


def _attach(ds, scales):
    for i, s in enumerate(scales):
        ds.dims[i].attach_scale(s)


def _early():
    """A dataset-creation property list that allocates (and fills) the file space of a
    dataset when it is created, so later writes into it never grow the file."""
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    return dcpl


def _create(root, key, data, scales, time=None, total=None):
    """Create one quantity in its group, its coordinates attached (time, arc length,
    component, each a dimension scale in the same group so xarray sees them). With
    ``total``, a time series is created for ``total`` outputs, its space reserved, with
    ``data`` one output's shape."""
    group, units, long_name, per = QUANTITIES[key]
    g = root[group]
    data = np.asarray(data, dtype=np.float64)
    dims = []
    if total is not None:
        shape = (total,) + data.shape
        ds = g.create_dataset(
            _name(key),
            shape=shape,
            dtype=np.float64,
            maxshape=(None,) + shape[1:],
            chunks=(max(1, min(total, 64)),) + shape[1:],
            dcpl=_early(),
        )
        dims.append(g["time"] if "time" in g else _time_scale(g, np.zeros(total), reserve=True))
    elif time is not None:
        shape = data.shape
        ds = g.create_dataset(
            _name(key),
            data=data,
            maxshape=(None,) + shape[1:],
            chunks=(max(1, min(shape[0], 64)),) + shape[1:],
        )
        dims.append(g["time"] if "time" in g else _time_scale(g, time))
    else:
        ds = g.create_dataset(_name(key), data=data)
    if per is not None:
        dims.append(scales[per])
    if ds.ndim > len(dims):
        dims.append(_component_scale(g))
    ds.attrs["units"] = units
    ds.attrs["long_name"] = long_name
    _attach(ds, dims)
    return ds


def _root_attrs(f, config_text):
    f.attrs["vivjax_version"] = __version__
    f.attrs["config"] = config_text
    f.attrs["created"] = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def _partial(path):
    """The temporary name a file is written under; creates the folder if needed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path.with_name(path.name + ".partial")


def write_static_group(f, static, arc):
    """Write static results (dict from :func:`vivjax.results.static_results`) to /static."""
    root = f.require_group("static")
    scales = _write_axes(root, arc)
    for key in QUANTITIES:
        _create(root, key, static[key], scales)


def write_modes_group(f, modes):
    g = f.require_group("modes")
    idx = g.create_dataset("index", data=np.arange(1, modes.frequency.size + 1))
    _scale(idx, "mode_index", "1", "mode number, by ascending frequency")
    fr = g.create_dataset("frequency", data=modes.frequency)
    fr.attrs.update(units="Hz", long_name="natural frequency")
    _attach(fr, [idx])
    zeta = g.create_dataset("damping_ratio", data=modes.damping_ratio)
    zeta.attrs.update(
        units="1", long_name="structural damping ratio of the mode, fraction of critical"
    )
    _attach(zeta, [idx])
    sh = g.create_dataset("shape", data=modes.shape)
    sh.attrs.update(units="1", long_name="mode shape, largest displacement 1")
    sh.dims[0].attach_scale(idx)
    sh.dims[2].attach_scale(_component_scale(g))
    if "static" in f:
        sh.dims[1].attach_scale(f["static/nodes/arc_length"])


def write_static_file(path, config_text, arc, static, modes=None):
    """Write a statics (and optionally modes) result file atomically."""
    tmp = _partial(path)
    with h5py.File(tmp, "w") as f:
        _root_attrs(f, config_text)
        write_static_group(f, static, arc)
        if modes is not None:
            write_modes_group(f, modes)
    os.replace(tmp, path)


class ResumeError(UserError, RuntimeError):
    """A partial result file cannot be resumed (missing, damaged, or from other inputs)."""


class ResultWriteError(RunError, OSError):
    """Writing a chunk to the partial file failed (a full disk, a file-size limit, an I/O
    error); the partial file keeps its last complete checkpoint, so ``--resume`` continues
    from there once the cause is removed."""


_CHECKPOINT_FIELDS = (("position", "m"), ("velocity", "m/s"), ("lift", "1"))


def _checkpoint_digest(time: float, outputs: int, arrays) -> str:
    h = hashlib.sha256(f"{time!r} {outputs}".encode())
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


@contextlib.contextmanager
def _write_errors(message, remove=None):
    """Turn a failed HDF5 write into one :class:`ResultWriteError` of ``message(reason)``;
    ``remove`` (a path) is deleted then. h5py reports a failed write as OSError or
    RuntimeError, and again from the finalisers of the objects it leaves behind (through
    sys.excepthook and sys.unraisablehook): those echoes are dropped."""
    hook, excepthook, echoes = sys.unraisablehook, sys.excepthook, []
    sys.unraisablehook = echoes.append
    sys.excepthook = lambda *exc: echoes.append(None)
    try:
        yield
    except (OSError, RuntimeError) as err:
        del echoes[:]
        if remove is not None:
            Path(remove).unlink(missing_ok=True)
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ResultWriteError(message(reason)) from err
    finally:
        sys.unraisablehook, sys.excepthook = hook, excepthook
        for echo in echoes:  # not from a failed write: reported as Python would
            if echo is not None:
                hook(echo)


class ResultWriter:
    """Streams a dynamic run to HDF5 chunk by chunk; :meth:`close` renames it into place.

    The file is ``NAME.partial`` until the run completes. It is opened for each chunk and
    closed after it, so between chunks it is a complete HDF5 file. With each chunk the
    last state is stored in ``/checkpoint`` (position, velocity and lift-model states,
    the attributes ``time`` and ``outputs``, and a SHA-256 ``digest`` of them written last),
    the restart point of :meth:`resume`. A new checkpoint is written whole to
    ``/checkpoint_next`` and then renamed over the old one, so a write that fails part-way
    (a full disk) leaves one of the two intact; a failed write raises
    :class:`ResultWriteError`. The root attribute ``inputs`` holds the SHA-256 of
    every file the config names. Use as a context manager; on an exception the partial
    file is kept and the final name is not touched.
    """

    def __init__(
        self,
        path,
        config_text,
        arc,
        static=None,
        *,
        inputs=None,
        total_outputs=None,
        _resume=False,
    ):
        self.path = Path(path)
        self.tmp = _partial(self.path)
        self.outputs = 0
        if _resume:
            return
        with (
            _write_errors(
                lambda reason: (
                    f"cannot write {self.tmp} ({reason}); the disk may be full: "
                    "free some space or write the output elsewhere"
                ),
                remove=self.tmp,
            ),
            h5py.File(self.tmp, "w") as f,
        ):
            _root_attrs(f, config_text)
            f.attrs["inputs"] = json.dumps(inputs or {}, sort_keys=True)
            scales = _write_axes(f, arc)
            if static is not None:
                write_static_group(f, static, arc)
            if total_outputs is not None and static is not None:
                # the whole run's space, reserved now: a disk too small fails here, and
                # later writes never grow the file
                _time_scale(f, np.zeros(total_outputs), reserve=True)
                for key in QUANTITIES:
                    _create(f, key, static[key], scales, total=total_outputs)
            f.attrs["outputs"] = 0

    @classmethod
    def resume(cls, path, config_text, inputs=None):
        """Reopen ``path``'s partial file; returns (writer, checkpoint dict or None).

        **Raises:** :class:`ResumeError` when there is no partial file, it does not open,
        it was written from another config or from input files that have changed since,
        or its checkpoint is missing or torn.
        """
        tmp = _partial(Path(path))
        if not tmp.is_file():
            raise ResumeError(f"nothing to resume: {tmp} does not exist")
        try:
            f = h5py.File(tmp, "r+")
        except OSError as err:
            raise ResumeError(f"{tmp} is damaged ({err}); run again without --resume") from None
        with f:
            if f.attrs.get("config") != config_text:
                raise ResumeError(f"{tmp} was written from a different config; not resuming")
            stored = json.loads(f.attrs.get("inputs", "{}"))
            changed = sorted(
                k for k in set(stored) | set(inputs or {}) if stored.get(k) != (inputs or {}).get(k)
            )
            if changed:
                raise ResumeError(
                    f"{tmp}: the input file {changed[0]} has changed since the "
                    "run started; not resuming"
                )
            w = cls(path, config_text, None, _resume=True)
            written = int(f.attrs.get("outputs", f["time"].shape[0] if "time" in f else 0))
            if written == 0:
                return w, None
            slots = [name for name in ("checkpoint_next", "checkpoint") if name in f]
            if not slots:
                raise ResumeError(
                    f"{tmp} has outputs but no checkpoint; run again without --resume"
                )
            problems = []
            for name in slots:  # the newer slot first; the first valid one is the restart
                ck, problem = _read_checkpoint(f[name], written)
                if ck is not None:
                    break
                problems.append(problem)
            else:
                raise ResumeError(f"{tmp}: {problems[-1]}; run again without --resume")
            # outputs written after the checkpoint (an interruption between the two) are
            # written again from it
            w.outputs = ck["outputs"]
        return w, ck

    def append(self, time, quantities, state=None, attrs=None):
        """Append one chunk of outputs and, with ``state`` = (position, velocity, lift) of
        the last output, the checkpoint after it; ``attrs`` are stored with the checkpoint
        (for example the solver steps so far)."""
        time = np.asarray(time, dtype=np.float64)
        with _write_errors(
            lambda reason: (
                f"writing {self.tmp} failed at t = {float(time[-1]):g} s "
                f"({reason}); the disk may be full. The partial file keeps its last "
                "checkpoint: free some space and run the same command with --resume"
            )
        ):
            self._append(time, quantities, state, attrs)

    def _append(self, time, quantities, state, attrs):
        with h5py.File(self.tmp, "r+") as f:
            n0, n = self.outputs, time.shape[0]
            if "time" not in f:
                _time_scale(f, time)
                scales = {k: f[k]["arc_length"] for k in ("nodes", "segments", "joints")}
                for key in QUANTITIES:
                    _create(f, key, quantities[key], scales, time)
            else:
                _time_scale(f, time, n0)
                for group in {q[0] for q in QUANTITIES.values()}:
                    _time_scale(f[group], time, n0)
                for key in QUANTITIES:
                    ds = f[QUANTITIES[key][0]][_name(key)]
                    if ds.shape[0] < n0 + n:
                        ds.resize((n0 + n,) + ds.shape[1:])
                    ds[n0 : n0 + n] = np.asarray(quantities[key], dtype=np.float64)
            self.outputs = n0 + n
            f.attrs["outputs"] = self.outputs
            if state is not None:
                self._checkpoint(f, float(time[-1]), state, attrs or {})

    def _checkpoint(self, f, time, state, attrs):
        if "checkpoint_next" in f:  # left by a write that failed part-way
            del f["checkpoint_next"]
        g = f.create_group("checkpoint_next")
        arrays = [np.asarray(a, dtype=np.float64) for a in state]
        for (name, units), data in zip(_CHECKPOINT_FIELDS, arrays, strict=True):
            g.create_dataset(name, data=data).attrs.update(
                units=units, long_name=f"{name} of the last saved state (restart point)"
            )
        g.attrs["time"] = time
        g.attrs["outputs"] = self.outputs
        g.attrs.update(attrs)
        g.attrs["digest"] = _checkpoint_digest(time, self.outputs, arrays)
        f.flush()
        if "checkpoint" in f:
            del f["checkpoint"]
        f.move("checkpoint_next", "checkpoint")

    def mark_incomplete(self, reason: str) -> None:
        """Keep the outputs so far under the final name, marked ``incomplete``."""
        with h5py.File(self.tmp, "r+") as f:
            f.attrs["incomplete"] = reason
        self.close()

    def close(self):
        """Rename the partial file into place, its time series cut to the outputs written."""
        with h5py.File(self.tmp, "r+") as f:
            if "time" in f and f["time"].shape[0] > self.outputs:
                _truncate(f, self.outputs)
            if "outputs" in f.attrs:
                del f.attrs["outputs"]
        os.replace(self.tmp, self.path)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        return False


def _read_checkpoint(g, n_outputs: int):
    """(checkpoint dict, None) from a checkpoint group, or (None, what is wrong with it)."""
    try:
        ck = {k: g[k][...] for k, _ in _CHECKPOINT_FIELDS}
        ck["time"] = float(g.attrs["time"])
        ck["outputs"] = int(g.attrs["outputs"])
        ck["solver_steps"] = int(g.attrs.get("solver_steps", 0))
        digest = g.attrs["digest"]
    except (KeyError, OSError):
        return None, "the checkpoint is incomplete"
    expect = _checkpoint_digest(ck["time"], ck["outputs"], [ck[k] for k, _ in _CHECKPOINT_FIELDS])
    if digest != expect:
        return None, "the checkpoint is torn (its digest does not match)"
    if n_outputs < ck["outputs"]:
        return None, "the checkpoint is after the last output"
    return ck, None


def _truncate(f, n):
    """Cut every time series of the file to its first ``n`` outputs."""
    f["time"].resize((n,))
    for group in {q[0] for q in QUANTITIES.values()}:
        f[group]["time"].resize((n,))
    for key in QUANTITIES:
        ds = f[QUANTITIES[key][0]][_name(key)]
        ds.resize((n,) + ds.shape[1:])
