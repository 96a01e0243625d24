""":class:`ResultWriter` (:mod:`vivjax._io.results_file`): a dynamic run streamed chunk by
chunk to its partial folder, resumed from it, then written as one HDF5 file and renamed
into place.

Imports :mod:`vivjax._io.files` and the parts of :mod:`vivjax._io.results_file`.
"""

from __future__ import annotations

import datetime
import json
from pathlib import Path
from typing import Literal, Self

import h5py
import numpy as np

from vivjax._io.files import durable_write, fault_point, load_arrays, remove_tree, save_arrays
from vivjax._io.result_checkpoint import (
    _CHECKPOINT_FIELDS,
    _checkpoint_of,
    _end_of,
    _write_checkpoint,
)
from vivjax._io.result_fill import _truncate, _write_chunk
from vivjax._io.result_layout import (
    QUANTITIES,
    _create,
    _root_attrs,
    _time_scale,
    _write_axes,
    check_config_format,
    write_static_group,
)
from vivjax._io.result_partial import (
    _FORMAT,
    _HEADER,
    _STATIC,
    _split_static,
    _static_arrays,
    _write_errors,
    chunk_name,
    finish_partial,
    new_partial_folder,
    partial_file,
    partial_folder,
    resume_parts,
    text_digest,
)

_BATCH_BYTES = 64 << 20


_KEEP_BYTES = 256 << 20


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
        header, static = resume_parts(
            folder,
            _HEADER,
            _FORMAT,
            {"config_sha256": text_digest(config_text)},
            "a different config",
            inputs,
            "run",
            _STATIC,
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
