"""The sweep results file: HDF5 with dimension scales, written chunk by chunk, resumable.

Layout of ``sweep.h5`` (every dataset has ``units`` and ``long_name``; its axes are HDF5
dimension scales, so ``xarray.open_dataset(path, engine="h5netcdf")`` gives named
dimensions):

- Case coordinates: ``combine = "product"``: one 1-D dimension scale per parameter, named
  by its key (``riser.top.position[0]`` for an entry of a list key), the responses having
  one dimension per parameter in the config's order; ``combine = "zip"``: a ``case``
  dimension scale (0 .. n - 1) and each parameter a 1-D dataset over it, listed in the
  responses' ``coordinates`` attribute.
- ``node``, ``segment``, ``joint`` (index scales) with ``node_arc_length``,
  ``segment_arc_length``, ``joint_arc_length`` (m, of the base case) over them.
- One dataset per response (:data:`vivjax.sweep._config.RESPONSES`), shape
  (case dimensions..., node | segment | joint); NaN for a case that failed or has not run.
- ``case_ok`` (case dimensions; 1 ran, 0 failed, -1 not run yet), ``chunk_done`` over
  ``chunk`` (1 when the chunk is written), ``natural_frequency_cf`` (Hz, the base case's
  first cross-flow mode; NaN when not computed).
- With ``save_time_series``: ``time_series/<name>`` (case dimensions..., time, node |
  segment) over the window's output times ``time``.
- Root attributes: ``vivjax_version``, ``created``, ``sweep_config`` and ``base_config``
  (the texts), ``base_config_format``, ``combine``, ``window`` (s), ``solver``.

While the sweep runs, its completed chunks are kept in the folder ``NAME.partial.d``:
``sweep.json`` (the SHA-256 of the sweep and base config texts and of every file the base
config names, the creation time), ``setup.npz`` (the base case's arc lengths and natural
frequency) and one ``chunk_000000.npz`` ... per completed chunk (its cases' responses and
``ok``), each ``.npz`` with the SHA-256 of its arrays, written under a temporary name,
flushed to the disk and renamed. A killed sweep loses at most the chunks in progress:
:meth:`SweepWriter.resume` refuses a folder from other config texts or changed input
files, verifies every chunk and runs again those that are missing or damaged. When every
chunk is in, the HDF5 file is written as ``NAME.partial`` from the folder, renamed into
place, and the folder removed.

:func:`read_sweep` reads a finished file into a :class:`SweepResult`; the paths of the
layout are known only here.

May import :mod:`vivjax._io`.
"""

from __future__ import annotations

import datetime
import json
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from vivjax._io.build import input_files
from vivjax._io.files import (
    durable_write,
    fault_point,
    file_digests,
    load_arrays,
    remove_tree,
    save_arrays,
)
from vivjax._io.results import attr_text, open_hdf5, reader_with_units
from vivjax._io.results_file import (
    ResumeError,
    changed_input,
    chunk_name,
    finish_partial,
    new_partial_folder,
    partial_file,
    partial_folder,
    put_scale,
    read_header,
    text_digest,
)
from vivjax._io.schema import config_format
from vivjax._version import __version__
from vivjax.sweep._config import RESPONSES, TIME_SERIES, Sweep

DIM_DOCS = {
    "node": "node index from the bottom end",
    "segment": "segment index from the bottom end",
    "joint": "joint index from the bottom end",
}


_HEADER, _SETUP, _FORMAT = "sweep.json", "setup.npz", "vivjax-sweep-partial-1"


def sweep_inputs(sweep: Sweep) -> dict[str, str]:
    """SHA-256 of every file the base config names (tables, records, motions) and of the
    scatter diagram."""
    files: list[str | Path] = list(input_files(sweep.base))
    if sweep.scatter is not None:
        files.append(sweep.scatter)
    return file_digests(files)


def _scale(f, name, data, units, long_name):
    return put_scale(f, name, data, units, long_name, dtype=None)


def _base_format(sweep: Sweep) -> str:
    """The base config's format: that of its file's suffix; TOML for ``[sweep.model]``."""
    return config_format(sweep.base_source) or "toml"


class SweepWriter:
    """Keeps a sweep's completed chunks in ``NAME.partial.d`` and writes ``NAME`` from
    them when all are in (module docstring)."""

    def __init__(
        self,
        path,
        sweep: Sweep,
        plan,
        geometry: dict,
        natural_frequency: float,
        *,
        _reopen: bool = False,
    ):
        self.path = Path(path)
        self.tmp = partial_file(self.path)
        self.partial = partial_folder(self.path)
        self.sweep, self.plan = sweep, plan
        self.failed: dict[int, list[int]] = {}  # chunk written: its failed cases
        if _reopen:
            return
        self.header = {
            "format": _FORMAT,
            "sweep_sha256": text_digest(sweep.text),
            "base_sha256": text_digest(sweep.base_text),
            "inputs": sweep_inputs(sweep),
            "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        }
        self.geometry, self.f_n = dict(geometry), float(natural_frequency)
        setup: dict[str, np.ndarray | np.float64] = {
            f"arc_{k}": np.asarray(v, dtype=np.float64) for k, v in self.geometry.items()
        }
        setup["natural_frequency_cf"] = np.float64(self.f_n)

        def started(tmp):
            save_arrays(tmp / _SETUP, setup)
            durable_write(tmp / _HEADER, lambda p: p.write_text(json.dumps(self.header)))

        new_partial_folder(self.partial, started)

    @classmethod
    def resume(cls, path, sweep: Sweep, plan) -> SweepWriter:
        """Reopen ``path``'s partial folder: refuses one written from other config texts
        or input files that have changed since; keeps the chunks that verify.

        **Raises:** :class:`ResumeError`, naming the file.
        """
        folder = partial_folder(Path(path))
        header = read_header(folder, _HEADER, _FORMAT)
        same = header.get("sweep_sha256") == text_digest(sweep.text)
        if not same or header.get("base_sha256") != text_digest(sweep.base_text):
            raise ResumeError(
                f"{folder} was written from a different sweep or base config; not "
                "resuming (run without --resume to start again)"
            )
        changed = changed_input(header.get("inputs", {}), sweep_inputs(sweep))
        if changed is not None:
            raise ResumeError(
                f"{folder}: the input file {changed} has changed since the sweep started; "
                "not resuming (run without --resume to start again)"
            )
        setup = load_arrays(folder / _SETUP)
        if setup is None:
            raise ResumeError(
                f"{folder / _SETUP} is damaged (its checksum does not match); "
                "run again without --resume"
            )
        w = cls(path, sweep, plan, {}, float("nan"), _reopen=True)
        w.header = header
        w.geometry = {d: setup[f"arc_{d}"] for d in DIM_DOCS if f"arc_{d}" in setup}
        w.f_n = float(setup["natural_frequency_cf"])
        keep = {_HEADER, _SETUP}
        for index in range(sweep.n_chunks):
            result = w._chunk(index)
            if result is not None:
                keep.add(chunk_name(index))
                w.failed[index] = _failed(result)
        for p in folder.iterdir():  # damaged chunks, temporary files: run again
            if p.name not in keep:
                remove_tree(p)
        return w

    def _chunk(self, index: int) -> dict | None:
        """Chunk ``index``'s stored result, or None when missing or damaged."""
        result = load_arrays(self.partial / chunk_name(index))
        if result is None or result.get("cases") is None:
            return None
        if result["cases"].tolist() != list(self.sweep.chunk(index)):
            return None
        return result

    def done_chunks(self) -> set[int]:
        return set(self.failed)

    def write_chunk(self, index: int, result: dict) -> None:
        """Store a chunk's responses (leading axis: its cases) and ``ok`` as one file."""
        save_arrays(self.partial / chunk_name(index), result, fault="sweep.chunk")
        fault_point("sweep.chunk.renamed")
        self.failed[index] = _failed(result)

    def failed_cases(self) -> list[int]:
        return sorted(c for cases in self.failed.values() for c in cases)

    def natural_frequency(self) -> float:
        return self.f_n

    def abandon(self) -> None:
        """Stop, keeping the partial folder for ``--resume``."""

    def close(self) -> None:
        """Write the HDF5 file from the partial folder, rename it into place and remove
        the folder."""
        with h5py.File(self.tmp, "w") as f:
            self._layout(f)
            for index in range(self.sweep.n_chunks):
                result = self._chunk(index)
                if result is None:
                    raise OSError(
                        f"{self.partial / chunk_name(index)} is missing or damaged; run "
                        "the same command with --resume to run it again"
                    )
                self._write(f, index, result)
                if index == self.sweep.n_chunks // 2:
                    fault_point("sweep.assemble")
        finish_partial(self.tmp, self.path)
        fault_point("sweep.replaced")
        remove_tree(self.partial)

    def _layout(self, f) -> None:
        sweep, plan, geometry = self.sweep, self.plan, self.geometry
        f.attrs.update(
            vivjax_version=__version__,
            created=self.header["created"],
            sweep_config=sweep.text,
            base_config=sweep.base_text,
            base_config_format=_base_format(sweep),
            combine=sweep.combine,
            window=np.asarray(sweep.window, dtype=np.float64),
            solver=plan.solver,
        )
        case_scales, coords = self._case_axes(f, sweep)
        extra = {}
        for dim, arc in geometry.items():
            extra[dim] = _scale(f, dim, np.arange(arc.size, dtype=np.int64), "1", DIM_DOCS[dim])
            a = f.create_dataset(f"{dim}_arc_length", data=np.asarray(arc, dtype=np.float64))
            a.attrs.update(
                units="m",
                long_name=f"unstretched arc length of the {dim} from the bottom end (base case)",
            )
            a.dims[0].attach_scale(extra[dim])
        shape = sweep.shape
        for name in plan.keep:
            dim, units, long_name = RESPONSES[name]
            tail = () if dim is None else (geometry[dim].size,)
            ds = f.create_dataset(name, shape=shape + tail, dtype=np.float64, fillvalue=np.nan)
            ds.attrs.update(units=units, long_name=long_name)
            self._attach(
                ds,
                case_scales + ([] if dim is None else [extra[dim]]),
                coords + ([] if dim is None else [f"{dim}_arc_length"]),
            )
        if plan.time_series:
            t = _scale(f, "time", plan.times, "s", "time of the window's outputs")
            g = f.create_group("time_series")
            for name, (dim, units, long_name) in TIME_SERIES.items():
                ds = g.create_dataset(
                    name,
                    shape=shape + (plan.count, geometry[dim].size),
                    dtype=np.float64,
                    fillvalue=np.nan,
                )
                ds.attrs.update(units=units, long_name=long_name)
                self._attach(ds, case_scales + [t, extra[dim]], [])
        ok = f.create_dataset("case_ok", shape=shape, dtype=np.int8, fillvalue=-1)
        ok.attrs.update(
            units="1",
            long_name="1: the case ran, 0: its statics or dynamics "
            "failed (responses NaN), -1: not run yet",
        )
        self._attach(ok, case_scales, coords)
        chunk = _scale(
            f,
            "chunk",
            np.arange(sweep.n_chunks, dtype=np.int64),
            "1",
            f"chunk of {sweep.chunk_cases} cases, in flat case order",
        )
        done = f.create_dataset("chunk_done", data=np.zeros(sweep.n_chunks, dtype=np.int8))
        done.attrs.update(units="1", long_name="1 when the chunk's results are written")
        done.dims[0].attach_scale(chunk)
        fn = f.create_dataset("natural_frequency_cf", data=self.f_n)
        fn.attrs.update(
            units="Hz",
            long_name="lowest mostly cross-flow natural frequency of "
            "the base case (added mass included)",
        )

    @staticmethod
    def _case_axes(f, sweep: Sweep):
        if sweep.combine == "product":
            scales = []
            for p in sweep.parameters:
                scales.append(
                    _scale(
                        f,
                        p.name,
                        np.asarray(p.values, dtype=np.float64),
                        p.unit or "1",
                        _long_name(p),
                    )
                )
            return scales, []
        case = _scale(f, "case", np.arange(sweep.n_cases, dtype=np.int64), "1", "case index")
        for p in sweep.parameters:
            ds = f.create_dataset(p.name, data=np.asarray(p.values, dtype=np.float64))
            ds.attrs.update(units=p.unit or "1", long_name=_long_name(p))
            ds.dims[0].attach_scale(case)
        return [case], [p.name for p in sweep.parameters]

    @staticmethod
    def _attach(ds, scales, coords):
        for i, s in enumerate(scales):
            ds.dims[i].attach_scale(s)
        if coords:
            ds.attrs["coordinates"] = " ".join(coords)

    def _write(self, f, index: int, result: dict) -> None:
        """Write a chunk's responses into the open file, then mark it done."""
        shape = self.sweep.shape
        for j, c in enumerate(result["cases"].tolist()):
            where = np.unravel_index(c, shape)
            for name, value in result.items():
                if name in ("cases", "ok"):
                    continue
                f[name][where] = value[j]
            f["case_ok"][where] = 1 if result["ok"][j] else 0
        f["chunk_done"][index] = 1


def _failed(result: dict) -> list[int]:
    return [int(c) for c, ok in zip(result["cases"], result["ok"], strict=True) if not ok]


def _long_name(p) -> str:
    entry = "" if p.index is None else f", entry {p.index}"
    return f"{p.doc}{entry} (swept {p.name})" if p.doc else f"swept {p.name}"


# ----------------------------------------------------------------------------------------
# the reader


@dataclass(frozen=True)
class SweepResult:
    """A sweep file (:func:`read_sweep`; the layout of the module docstring).

    ``parameters``: the swept keys in the config's order with their values (units in
    ``units``); ``responses``: each response of :data:`vivjax.sweep._config.RESPONSES` the
    file holds, shape (case dimensions..., node | segment | joint), NaN where a case failed
    or has not run; ``case_ok`` (1 ran, 0 failed, -1 not run yet); ``arc_length``: the base
    case's arc lengths [m] by ``node``, ``segment``, ``joint``; ``time`` [s] and
    ``time_series`` with ``save_time_series`` (else None and {}); ``units`` maps every
    dataset read to its ``units``."""

    path: Path
    vivjax_version: str
    created: str
    sweep_config: str
    base_config: str
    base_config_format: str
    combine: str
    window: np.ndarray
    solver: str
    parameters: dict
    responses: dict
    case_ok: np.ndarray
    chunk_done: np.ndarray
    natural_frequency_cf: float
    arc_length: dict
    time: np.ndarray | None = None
    time_series: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, ...]:
        """The case dimensions: one per parameter (``product``) or (cases,) (``zip``)."""
        return tuple(self.case_ok.shape)

    def base_data(self) -> dict:
        """The base config, validated (defaults filled in), from its stored text."""
        from vivjax._io.config import validate_config
        from vivjax._io.schema import parse_text

        return validate_config(parse_text(self.base_config, self.base_config_format))


def parameter_names(f) -> list[str]:
    """The swept keys of an open sweep file, in the config's order."""
    ds = f["case_ok"]
    if attr_text(f.attrs["combine"]) == "product":
        return [ds.dims[i][0].name.lstrip("/") for i in range(ds.ndim)]
    return attr_text(ds.attrs["coordinates"]).split()


def read_sweep(path) -> SweepResult:
    """Read a finished sweep file into a :class:`SweepResult`.

    **Raises:** :class:`~vivjax._io.schema.ConfigError` naming the file for one that does
    not exist, is not HDF5 or is not a sweep file (no ``/case_ok``)."""
    from vivjax._io.schema import ConfigError

    path = Path(path)
    f = open_hdf5(path, "sweep file")
    units: dict[str, str] = {}
    read = reader_with_units(f, units)
    with f:
        if "case_ok" not in f or "combine" not in f.attrs:
            raise ConfigError(f"{path}: not a sweep file of vivjax sweep (no /case_ok)")
        a = f.attrs
        names = parameter_names(f)
        series = {}
        if "time_series" in f:
            series = {k: read(f"time_series/{k}") for k in TIME_SERIES if k in f["time_series"]}
        return SweepResult(
            path=path,
            vivjax_version=attr_text(a.get("vivjax_version", "")),
            created=attr_text(a.get("created", "")),
            sweep_config=attr_text(a.get("sweep_config", "")),
            base_config=attr_text(a.get("base_config", "")),
            base_config_format=attr_text(a.get("base_config_format", "toml")),
            combine=attr_text(a["combine"]),
            window=np.asarray(a.get("window", [np.nan, np.nan]), dtype=np.float64),
            solver=attr_text(a.get("solver", "")),
            parameters={n: read(n) for n in names},
            responses={n: read(n) for n in RESPONSES if n in f},
            case_ok=read("case_ok"),
            chunk_done=read("chunk_done"),
            natural_frequency_cf=float(read("natural_frequency_cf")),
            arc_length={d: read(f"{d}_arc_length") for d in DIM_DOCS if f"{d}_arc_length" in f},
            time=read("time") if "time" in f else None,
            time_series=series,
            units=units,
        )
