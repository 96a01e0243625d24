"""A result in progress (:mod:`vivjax._io.results_file`): ``NAME.partial``, the file assembled
under that name and then renamed into place, and the folder ``NAME.partial.d`` of a run's
(or a sweep's) completed chunks: its names, its JSON header and the SHA-256 digests it
keeps, the folder created whole, the static arrays it stores; :class:`ResumeError`,
:class:`ResultWriteError` and a failed write turned into the latter.

Imports :mod:`vivjax._errors`, :mod:`vivjax._io.files` and the quantities of
:mod:`vivjax._io.result_layout`.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import sys
from pathlib import Path

import numpy as np

from vivjax._errors import RunError, UserError
from vivjax._io.files import fsync_path, load_arrays, remove_tree
from vivjax._io.result_layout import QUANTITIES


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


class ResumeError(UserError, RuntimeError):
    """A partial result cannot be resumed (missing, damaged, or from other inputs)."""


class ResultWriteError(RunError, OSError):
    """Writing a chunk of the partial result failed (a full disk, a file-size limit, an I/O
    error); the completed chunks are kept, so ``--resume`` continues from the last one once
    the cause is removed."""


_HEADER, _STATIC = "run.json", "static.npz"


_FORMAT = "vivjax-run-partial-1"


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


def resume_parts(
    folder: Path,
    header_name: str,
    fmt: str,
    expected: dict,
    written_from: str,
    inputs: dict | None,
    job: str,
    arrays_name: str,
    hint: str = "",
) -> tuple[dict, dict]:
    """``(header, arrays)`` of the partial ``folder`` of a job to resume: its header (whose
    ``expected`` digests must match: else it was written from ``written_from``), the input
    files it read (unchanged since the ``job`` started) and its arrays file ``arrays_name``
    (whose checksum must match). ``hint`` ends the first two messages.

    **Raises:** :class:`ResumeError`, naming the folder or the file.
    """
    header = read_header(folder, header_name, fmt)
    if any(header.get(key) != value for key, value in expected.items()):
        raise ResumeError(f"{folder} was written from {written_from}; not resuming{hint}")
    changed = changed_input(header.get("inputs", {}), inputs)
    if changed is not None:
        raise ResumeError(
            f"{folder}: the input file {changed} has changed since the {job} started; "
            f"not resuming{hint}"
        )
    arrays = load_arrays(folder / arrays_name)
    if arrays is None:
        raise ResumeError(
            f"{folder / arrays_name} is damaged (its checksum does not match); "
            "run again without --resume"
        )
    return header, arrays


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


def _static_arrays(arc, static) -> dict:
    arrays = {f"arc_{k}": np.asarray(v) for k, v in arc.items()}
    if static is not None:
        arrays.update({f"static_{k}": np.asarray(static[k]) for k in QUANTITIES})
    return arrays


def _split_static(arrays):
    arc = {k[4:]: v for k, v in arrays.items() if k.startswith("arc_")}
    static = {k[7:]: v for k, v in arrays.items() if k.startswith("static_")}
    return arc, (static or None)
