"""HDF5 result files: the public layout, CF-style attributes and atomic writes.

Layout (docs/results.md): root attributes ``vivjax_version``, ``config``,
``config_format`` ("toml" or "yaml"), ``created``; ``/time``; groups ``/nodes``,
``/segments``, ``/joints``, ``/reactions`` with a time axis; the same groups under
``/static`` without it; ``/modes``. Every dataset has ``units`` and ``long_name``
attributes, and its axes are HDF5 dimension scales (``time``, ``nodes/arc_length``,
``segments/arc_length``, ``joints/arc_length``, ``component``), so xarray opens each
group with the h5netcdf engine with named dimensions.

The paths of the layout are known here (:data:`QUANTITIES`, :func:`dataset_path`); the
reader is :func:`vivjax._io.results.read_result`.

A statics file is written through :func:`vivjax._io.files.durable_write`; a dynamic run's
file is laid out as ``NAME.partial`` next to the target and renamed into place when
complete (``os.replace`` is atomic on POSIX), so an interrupted run never leaves a
truncated file under the final name. A dynamic run keeps its completed chunks in the
folder ``NAME.partial.d`` as it goes, one checksummed file each, and writes the HDF5 file
from them at the end (:class:`ResultWriter`): an HDF5 file open for writing is not safe
against a killed process, a folder of whole files renamed into place is.
"""

from __future__ import annotations

import contextlib
import datetime
import hashlib
import json
import os
import sys
from pathlib import Path
from typing import Literal, Self

import h5py
import numpy as np

from vivjax._errors import RunError, UserError
from vivjax._io.files import (
    atomic_write,
    durable_write,
    fault_point,
    fsync_path,
    load_arrays,
    remove_tree,
    save_arrays,
)
from vivjax._version import __version__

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


#: formats of the config text a result file stores (root attribute ``config_format``)
CONFIG_FORMATS = ("toml", "yaml")


def _name(key):
    return {"reaction_bottom": "bottom", "reaction_top": "top"}.get(key, key)


def dataset_path(key: str, static: bool = False) -> str:
    """The HDF5 path of quantity ``key`` (:data:`QUANTITIES`), under ``/static`` with
    ``static``: ``dataset_path("reaction_top")`` is ``"reactions/top"``."""
    path = f"{QUANTITIES[key][0]}/{_name(key)}"
    return f"static/{path}" if static else path


def put_dataset(g, name, data, units, long_name, dims=(), dtype=np.float64) -> h5py.Dataset:
    """Create dataset ``name`` in ``g`` (``data`` as ``dtype``; None keeps its own) with its
    ``units`` and ``long_name`` and the dimension scales ``dims`` attached (None: none on
    that axis)."""
    data = np.asarray(data) if dtype is None else np.asarray(data, dtype=dtype)
    ds = g.create_dataset(name, data=data)
    ds.attrs["units"] = units
    ds.attrs["long_name"] = long_name
    for i, scale in enumerate(dims):
        if scale is not None:
            ds.dims[i].attach_scale(scale)
    return ds


def put_scale(g, name, data, units, long_name, dtype=np.float64) -> h5py.Dataset:
    """:func:`put_dataset` made an HDF5 dimension scale of its own name."""
    ds = put_dataset(g, name, data, units, long_name, dtype=dtype)
    ds.make_scale(name)
    return ds


def check_config_format(fmt: str) -> str:
    if fmt not in CONFIG_FORMATS:
        raise ValueError(f"config_format = {fmt!r}: expected one of {', '.join(CONFIG_FORMATS)}")
    return fmt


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


def _max_tail(shape):
    """HDF5 maximum shape of the axes after time: fixed, except an empty axis (unlimited, so
    that its chunk of 1 fits)."""
    return tuple(d if d > 0 else None for d in shape[1:])


def _chunk_tail(shape):
    """HDF5 chunk sizes of the axes after time: the axis itself, at least 1 (a riser of one
    segment has no joint: its joint series are (time, 0), and chunks must be positive)."""
    return tuple(max(1, d) for d in shape[1:])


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
            maxshape=(None,) + _max_tail(shape),
            chunks=(max(1, min(total, 64)),) + _chunk_tail(shape),
            dcpl=_early(),
        )
        dims.append(g["time"] if "time" in g else _time_scale(g, np.zeros(total), reserve=True))
    elif time is not None:
        shape = data.shape
        ds = g.create_dataset(
            _name(key),
            data=data,
            maxshape=(None,) + _max_tail(shape),
            chunks=(max(1, min(shape[0], 64)),) + _chunk_tail(shape),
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


def _root_attrs(f, config_text, config_format="toml"):
    f.attrs["vivjax_version"] = __version__
    f.attrs["config"] = config_text
    f.attrs["config_format"] = check_config_format(config_format)
    f.attrs["created"] = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def partial_file(path) -> Path:
    """``NAME.partial``: the name a run's (or a sweep's) file is assembled under before it is
    renamed into place; creates the folder if needed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path.with_name(path.name + ".partial")


def finish_partial(tmp, path) -> None:
    """Flush the assembled ``NAME.partial`` (``tmp``) to the disk and rename it to ``path``
    (then flush the folder): the end of a run's or a sweep's file. Those files are
    assembled under the fixed name ``NAME.partial`` rather than through
    :func:`vivjax._io.files.durable_write`'s temporary names: a run lays it out (its whole
    space reserved) before the time integration, and a process killed while assembling
    leaves a file the next attempt overwrites."""
    fsync_path(tmp)
    os.replace(tmp, path)
    with contextlib.suppress(OSError):  # a folder that cannot be opened (Windows)
        fsync_path(Path(path).parent)


def write_static_group(f, static, arc) -> None:
    """Write static results (dict from :func:`vivjax.results.static_results`) to /static."""
    root = f.require_group("static")
    scales = _write_axes(root, arc)
    for key in QUANTITIES:
        _create(root, key, static[key], scales)


def write_modes_group(f, modes) -> None:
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


def write_static_file(path, config_text, arc, static, modes=None, *, config_format="toml") -> None:
    """Write a statics (and optionally modes) result file atomically
    (:func:`vivjax._io.files.durable_write`); ``config_format``: that of ``config_text``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    def write(tmp):
        with h5py.File(tmp, "w") as f:
            _root_attrs(f, config_text, config_format)
            write_static_group(f, static, arc)
            if modes is not None:
                write_modes_group(f, modes)

    durable_write(path, write)


def write_result_attributes(path, **attrs) -> None:
    """Set root attributes of a complete result file (for example ``config_dir``): the file
    is copied, changed and renamed into place (:func:`vivjax._io.files.atomic_write`)."""
    import shutil

    path = Path(path)

    def write(tmp):
        shutil.copyfile(path, tmp)
        with h5py.File(tmp, "r+") as f:
            f.attrs.update(attrs)

    atomic_write(path, write)


class ResumeError(UserError, RuntimeError):
    """A partial result cannot be resumed (missing, damaged, or from other inputs)."""


class ResultWriteError(RunError, OSError):
    """Writing a chunk of the partial result failed (a full disk, a file-size limit, an I/O
    error); the completed chunks are kept, so ``--resume`` continues from the last one once
    the cause is removed."""


_CHECKPOINT_FIELDS = (("position", "m"), ("velocity", "m/s"), ("lift", "1"))
_HEADER, _STATIC = "run.json", "static.npz"
_FORMAT = "vivjax-run-partial-1"
_BATCH_BYTES = 64 << 20
_KEEP_BYTES = 256 << 20


def partial_folder(path) -> Path:
    """``NAME.partial.d``: the completed chunks of a run writing ``NAME`` (see
    :class:`ResultWriter`)."""
    path = Path(path)
    return path.with_name(path.name + ".partial.d")


def chunk_name(index: int) -> str:
    """The file of chunk ``index`` in a partial folder (runs and sweeps)."""
    return f"chunk_{index:06d}.npz"


def text_digest(text: str) -> str:
    """SHA-256 (hex) of a text (a config's, in a partial folder's header)."""
    return hashlib.sha256(text.encode()).hexdigest()


def _checkpoint_digest(time: float, outputs: int, arrays) -> str:
    h = hashlib.sha256(f"{time!r} {outputs}".encode())
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


def new_partial_folder(folder: Path, write) -> None:
    """Create ``folder`` whole: ``write(tmp)`` fills ``folder.new``, which then replaces
    ``folder`` (removed first), so a started partial folder always holds its header."""
    tmp = folder.with_name(folder.name + ".new")
    remove_tree(tmp)
    tmp.mkdir(parents=True)
    try:
        write(tmp)
        with contextlib.suppress(OSError):  # a folder that cannot be opened (Windows)
            fsync_path(tmp)
        remove_tree(folder)
        os.replace(tmp, folder)
        with contextlib.suppress(OSError):
            fsync_path(folder.parent)
    except BaseException:
        remove_tree(tmp)
        raise


def read_header(folder: Path, name: str, fmt: str) -> dict:
    """The JSON header of a partial folder; :class:`ResumeError` when there is no folder
    or the header does not read."""
    if not folder.is_dir():
        raise ResumeError(f"nothing to resume: {folder} does not exist")
    try:
        header = json.loads((folder / name).read_text())
        if not isinstance(header, dict) or header.get("format") != fmt:
            raise ValueError(f"not a {fmt} header")
    except (OSError, ValueError) as err:
        raise ResumeError(
            f"{folder / name} is damaged ({err}); run again without --resume"
        ) from None
    return header


def changed_input(stored: dict, inputs: dict | None) -> str | None:
    """The first input file whose SHA-256 differs between ``stored`` and ``inputs``."""
    inputs = inputs or {}
    changed = sorted(k for k in set(stored) | set(inputs) if stored.get(k) != inputs.get(k))
    return changed[0] if changed else None


@contextlib.contextmanager
def _write_errors(message, remove=()):
    """Turn a failed write into one :class:`ResultWriteError` of ``message(reason)``;
    the paths in ``remove`` (files or folders) are deleted then. h5py reports a failed
    write as OSError or RuntimeError, and again from the finalisers of the objects it
    leaves behind (through sys.excepthook and sys.unraisablehook): those echoes are
    dropped."""
    hook, excepthook, echoes = sys.unraisablehook, sys.excepthook, []
    sys.unraisablehook = echoes.append
    sys.excepthook = lambda *exc: echoes.append(None)
    try:
        yield
    except (OSError, RuntimeError) as err:
        del echoes[:]
        for path in remove:
            remove_tree(path)
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ResultWriteError(message(reason)) from err
    finally:
        sys.unraisablehook, sys.excepthook = hook, excepthook
        for echo in echoes:  # not from a failed write: reported as Python would
            if echo is not None:
                hook(echo)


class ResultWriter:
    """Streams a dynamic run chunk by chunk to a partial folder; :meth:`close` writes the
    HDF5 file from it and renames that into place.

    Nothing is written in place, so a process killed at any moment (``kill -9``, a crash,
    a power cut) loses at most the chunk in progress. ``NAME.partial.d/`` holds

    - ``run.json``: the SHA-256 of the config text and of every file it names
      (``inputs``), the creation time and the number of outputs;
    - ``static.npz``: the arc lengths and the static results;
    - ``chunk_000000.npz``, ``chunk_000001.npz``, ...: one per completed chunk, its output
      times and quantities and the state after its last output (position, velocity and
      lift-model states, time, output count, solver steps: the restart point).

    Every ``.npz`` carries the SHA-256 of its arrays, and every file is written under a
    temporary name, flushed to the disk and renamed (:func:`vivjax._io.files.save_arrays`);
    the folder is created whole (``NAME.partial.d.new`` renamed). :meth:`resume` checks
    the header against the config and the input files, verifies every chunk and
    continues after the last of the unbroken verified ones (a damaged chunk and those
    after it are removed and run again). :meth:`close` writes ``NAME.partial`` (the
    layout of :mod:`this module <vivjax._io.results_file>`, a ``/checkpoint`` group with
    the last state) and renames it to ``NAME``, then removes the folder. The chunks this
    writer appended come from memory (up to ``_KEEP_BYTES``), the others (those of an
    earlier, resumed process) from their verified files; a writer that laid out
    ``NAME.partial`` itself fills that file in place, a resumed one writes it anew.

    When it starts, the writer creates ``NAME.partial`` with the space of every output
    reserved (``total_outputs``), so a disk too small fails before any time integration;
    it is written again at the end. A failed write raises :class:`ResultWriteError`.
    Use as a context manager; on an exception the folder is kept and the final name is
    not touched.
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
        config_format="toml",
        _resume=False,
    ):
        self.path = Path(path)
        self.tmp = partial_file(self.path)
        self.partial = partial_folder(self.path)
        self.outputs = 0
        self.chunks = 0
        self.incomplete = None
        # the arrays of the chunks this writer wrote, by chunk index, up to _KEEP_BYTES:
        # close() takes them from memory instead of reading their files back
        self._kept, self._kept_bytes = {}, 0
        # NAME.partial as __init__ laid it out (not after a resume, where it may be a
        # half-assembled file): close() fills it in place instead of laying it out again
        self._laid_out = False
        if _resume:
            return
        self.header = {
            "format": _FORMAT,
            "config_sha256": text_digest(config_text),
            "inputs": inputs or {},
            "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "total_outputs": total_outputs,
            "config_format": check_config_format(config_format),
        }
        self.config_text, self.arc, self.static = config_text, arc, static

        def started(tmp):
            save_arrays(tmp / _STATIC, _static_arrays(arc, static))
            durable_write(tmp / _HEADER, lambda p: p.write_text(json.dumps(self.header)))

        with _write_errors(
            lambda reason: (
                f"cannot write {self.tmp} ({reason}); the disk may be full: "
                "free some space or write the output elsewhere"
            ),
            remove=(self.tmp, self.partial),
        ):
            # the whole result's space, reserved now: a disk too small fails here
            with h5py.File(self.tmp, "w") as f:
                self._layout(f)
            new_partial_folder(self.partial, started)
        self._laid_out = True

    @classmethod
    def resume(cls, path, config_text, inputs=None) -> tuple[Self, dict | None]:
        """Reopen ``path``'s partial folder; returns (writer, checkpoint dict or None).

        **Raises:** :class:`ResumeError` when there is no partial folder, its header or
        static results do not read, or it was written from another config or from input
        files that have changed since.
        """
        folder = partial_folder(path)
        header = read_header(folder, _HEADER, _FORMAT)
        if header.get("config_sha256") != text_digest(config_text):
            raise ResumeError(f"{folder} was written from a different config; not resuming")
        changed = changed_input(header.get("inputs", {}), inputs)
        if changed is not None:
            raise ResumeError(
                f"{folder}: the input file {changed} has changed since the run started; "
                "not resuming"
            )
        static = load_arrays(folder / _STATIC)
        if static is None:
            raise ResumeError(
                f"{folder / _STATIC} is damaged (its checksum does not match); "
                "run again without --resume"
            )
        w = cls(path, config_text, None, _resume=True)
        w.header, w.config_text = header, config_text
        w.arc, w.static = _split_static(static)
        ck = w._verify_chunks()
        return w, ck

    def _verify_chunks(self):
        """Keep the unbroken run of verified chunks from the first, up to the last that
        holds a state; remove the rest (a damaged chunk, those after it, temporary files).
        Returns the checkpoint of the last chunk kept (None: start from the statics)."""
        verified, kept, ck, end = [], 0, None, 0
        while True:
            arrays = load_arrays(self.partial / chunk_name(len(verified)))
            if arrays is None or "time" not in arrays or int(arrays.get("first", -1)) != end:
                break
            verified.append(chunk_name(len(verified)))
            end = _end_of(arrays)
            if "state_position" in arrays:
                kept, ck = len(verified), _checkpoint_of(arrays)
        keep = set(verified[:kept]) | {_HEADER, _STATIC}
        for p in self.partial.iterdir():
            if p.name not in keep:
                remove_tree(p)
        self.chunks = kept
        self.outputs = 0 if ck is None else ck["outputs"]
        return ck

    def append(self, time, quantities, state=None, attrs=None) -> None:
        """Append one chunk of outputs and, with ``state`` = (position, velocity, lift) of
        the last output (and the soil states of a soil seabed as a fourth entry and the
        in-line VIV states as a fifth, None without them), the checkpoint after it;
        ``attrs`` are stored with the checkpoint (for example the solver steps so far)."""
        time = np.asarray(time, dtype=np.float64)
        with _write_errors(
            lambda reason: (
                f"writing {self.partial / chunk_name(self.chunks)} failed at t = "
                f"{float(time[-1]):g} s ({reason}); the disk may be full. The completed "
                f"chunks are kept in {self.partial}: free some space and run the same "
                "command with --resume"
            )
        ):
            self._append(time, quantities, state, attrs)

    def _append(self, time, quantities, state, attrs):
        arrays = {"first": np.int64(self.outputs), "time": time}
        for key in QUANTITIES:
            arrays[f"q_{key}"] = np.asarray(quantities[key], dtype=np.float64)
        if state is not None:
            soil = state[3] if len(state) > 3 else None
            inline = state[4] if len(state) > 4 else None
            for (name, _), a in zip(_CHECKPOINT_FIELDS, tuple(state[:3]), strict=True):
                arrays[f"state_{name}"] = np.asarray(a, dtype=np.float64)
            if soil is not None:
                arrays["state_soil"] = np.asarray(soil, dtype=np.float64)
            if inline is not None:
                arrays["state_inline"] = np.asarray(inline, dtype=np.float64)
            arrays["state_time"] = np.float64(time[-1])
            arrays["state_attrs"] = np.asarray(json.dumps(attrs or {}, sort_keys=True))
        save_arrays(self.partial / chunk_name(self.chunks), arrays, fault="run.chunk")
        fault_point("run.chunk.renamed")
        size = sum(np.asarray(a).nbytes for a in arrays.values())
        if self._kept_bytes + size <= _KEEP_BYTES:
            self._kept[self.chunks] = {k: np.asarray(a) for k, a in arrays.items()}
            self._kept_bytes += size
        self.chunks += 1
        self.outputs += time.shape[0]

    def mark_incomplete(self, reason: str) -> None:
        """Keep the outputs so far under the final name, marked ``incomplete``."""
        self.incomplete = reason
        self.close()

    def close(self) -> None:
        """Write the result file from the partial folder, rename it into place and remove
        the folder."""
        with _write_errors(
            lambda reason: (
                f"cannot write {self.tmp} ({reason}); the disk may be full. The completed "
                f"chunks are kept in {self.partial}: free some space and run the same "
                "command with --resume"
            ),
            remove=(self.tmp,),
        ):
            laid_out, self._laid_out = self._laid_out, False
            with h5py.File(self.tmp, "r+" if laid_out else "w") as f:
                self._assemble(f, laid_out)
            finish_partial(self.tmp, self.path)
        fault_point("run.replaced")
        remove_tree(self.partial)

    def _layout(self, f):
        """Root attributes, axes, statics and (with ``total_outputs``) the time series'
        space."""
        _root_attrs(f, self.config_text, self.header.get("config_format", "toml"))
        f.attrs["created"] = self.header["created"]
        f.attrs["inputs"] = json.dumps(self.header["inputs"], sort_keys=True)
        scales = _write_axes(f, self.arc)
        total = self.header["total_outputs"]
        if self.static is not None:
            write_static_group(f, self.static, self.arc)
            if total is not None:
                _time_scale(f, np.zeros(total), reserve=True)
                for key in QUANTITIES:
                    _create(f, key, self.static[key], scales, total=total)
        f.attrs["outputs"] = 0
        return scales

    def _assemble(self, f, laid_out=False):
        """Write the chunks into the open file, in batches of up to ``_BATCH_BYTES``
        (one HDF5 write per dataset and batch; the first chunk alone where it sets the
        datasets' chunk shape); ``laid_out``: ``f`` already holds :meth:`_layout`."""
        if not laid_out:
            self._layout(f)
        n0, last, batch, size = 0, None, [], 0

        def flush():
            nonlocal n0, batch, size
            if batch:
                time = np.concatenate([a["time"] for a in batch])
                q = {k: np.concatenate([a[f"q_{k}"] for a in batch]) for k in QUANTITIES}
                _write_chunk(f, n0, time, q)
                n0 += time.shape[0]
            batch, size = [], 0

        for k in range(self.chunks):
            name = self.partial / chunk_name(k)
            arrays = self._kept.get(k)
            if arrays is None:
                arrays = load_arrays(name)
            if arrays is None or int(arrays["first"]) != n0 + sum(a["time"].size for a in batch):
                raise OSError(f"{name} is damaged")
            batch.append(arrays)
            size += sum(a.nbytes for a in arrays.values())
            if "state_position" in arrays:
                last = arrays
            if size > _BATCH_BYTES or "time" not in f:
                flush()
            if k == self.chunks // 2:
                fault_point("run.assemble")
        flush()
        if last is not None:
            _write_checkpoint(f, last, _end_of(last))
        if "time" in f and f["time"].shape[0] > n0:
            _truncate(f, n0)
        del f.attrs["outputs"]
        if self.incomplete is not None:
            f.attrs["incomplete"] = self.incomplete

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type, exc, tb) -> Literal[False]:
        if exc_type is None:
            self.close()
        return False


def _static_arrays(arc, static) -> dict:
    arrays = {f"arc_{k}": np.asarray(v) for k, v in arc.items()}
    if static is not None:
        arrays.update({f"static_{k}": np.asarray(static[k]) for k in QUANTITIES})
    return arrays


def _split_static(arrays):
    arc = {k[4:]: v for k, v in arrays.items() if k.startswith("arc_")}
    static = {k[7:]: v for k, v in arrays.items() if k.startswith("static_")}
    return arc, (static or None)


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


def _truncate(f, n):
    """Cut every time series of the file to its first ``n`` outputs."""
    f["time"].resize((n,))
    for group in {q[0] for q in QUANTITIES.values()}:
        f[group]["time"].resize((n,))
    for key in QUANTITIES:
        ds = f[QUANTITIES[key][0]][_name(key)]
        ds.resize((n,) + ds.shape[1:])
