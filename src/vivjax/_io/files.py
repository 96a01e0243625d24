"""Safe output files: atomic writes, one writer per output, inputs never overwritten.

- :func:`atomic_write`: write through a temporary file beside the target, then
  ``os.replace`` (atomic on POSIX), so a reader never sees half a file.
- :func:`check_output`: refuse an output path that is a folder, that is one of the
  command's inputs, or whose folder does not exist.
- :class:`OutputLock`: an exclusive ``fcntl`` lock on ``OUTPUT.lock``, so two processes
  writing the same output do not interleave; the second gets a clear message.
- :func:`claim_output`: the one rule every command's outputs go through: the checks of
  :func:`check_output` (or :func:`check_output_folder` for a folder of figures), then the
  lock, for the life of a ``with`` block. The writers themselves write atomically
  (``NAME.partial`` or a temporary file, then ``os.replace``).
- :func:`file_digests`: SHA-256 of input files, stored with a partial result so that a
  resumed run refuses a changed input.
- :func:`check_complete_result`: refuse, as an input of ``vivjax post`` or ``plot``, the
  partial file of a run in progress or stopped (its reserved outputs are not data).

Imports only :mod:`vivjax._errors`.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import secrets
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from types import ModuleType

from vivjax._errors import UserError

fcntl: ModuleType | None
try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: no lock, the rest still works
    fcntl = None


class OutputError(UserError, ValueError):
    """An output path that cannot be written safely."""


class IncompleteResultError(UserError, ValueError):
    """A result file given as an input is the partial file of an unfinished run."""


def atomic_write(path: str | os.PathLike, write: Callable[[Path], None]) -> None:
    """Write through ``write(tmp)`` to a temporary file beside ``path``, then os.replace."""
    path = Path(path)
    tmp = path.parent / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _same(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def check_output(
    output: str | os.PathLike, inputs: Iterable[str | os.PathLike] = (), option: str = "-o"
) -> Path:
    """The output path, checked: not a folder, not an input, in an existing folder."""
    out = Path(output)
    if out.is_dir():
        raise OutputError(f"{option} {str(out)!r}: is a folder; give a file name")
    for item in inputs:
        if item is not None and _same(out, Path(item)):
            raise OutputError(
                f"{option} {str(out)!r}: is an input of this command "
                f"({item}); writing it would destroy the input"
            )
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(f"{option} {str(out)!r}: the folder {str(parent)!r} does not exist")
    return out


def check_output_folder(
    folder: str | os.PathLike, inputs: Iterable[str | os.PathLike] = (), option: str = "-o"
) -> Path:
    """A folder of output files, checked: not an existing file (an input or not), its parent
    folder exists."""
    out = Path(folder)
    for item in inputs:
        if item is not None and _same(out, Path(item)):
            raise OutputError(
                f"{option} {str(out)!r}: is an input of this command "
                f"({item}); give a folder for the figures"
            )
    if out.exists() and not out.is_dir():
        raise OutputError(f"{option} {str(out)!r}: is a file; give a folder for the figures")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(f"{option} {str(out)!r}: the folder {str(parent)!r} does not exist")
    return out


def _lock_path(output: Path) -> Path:
    return output.with_name(output.name + ".lock")


@contextlib.contextmanager
def claim_output(
    output: str | os.PathLike,
    inputs: Iterable[str | os.PathLike | None] = (),
    option: str = "-o",
    *,
    folder: bool = False,
) -> Iterator[Path]:
    """Check an output against the command's ``inputs`` and hold its lock: ``with
    claim_output(out, inputs) as out: ...``.

    ``inputs`` is every file the command reads (the config, the record, result and table
    files it names; None entries are skipped). A file output (:func:`check_output`) is
    refused when it is a folder, one of the inputs, or in a folder that does not exist; a
    ``folder`` output (:func:`check_output_folder`) when it is a file. The lock file
    ``OUTPUT.lock`` must not be an input either (it is removed at the end).
    **Raises:** :class:`OutputError`.
    """
    inputs = [Path(p) for p in inputs if p is not None]
    check = check_output_folder if folder else check_output
    out = check(output, inputs, option)
    lock = _lock_path(out)
    for item in inputs:
        if _same(lock, item):
            raise OutputError(
                f"{option} {str(out)!r}: its lock file {str(lock)!r} is an input of this "
                "command; choose another output"
            )
    with OutputLock(out):
        yield out


def named_files(table, base_dir: str | os.PathLike) -> list[Path]:
    """The files a config table names (coefficient tables, records), resolved against
    ``base_dir``: every string value, at any depth, that is the path of an existing file
    (the inputs of :func:`claim_output` for configs without a dedicated list)."""
    if isinstance(table, dict):
        return [p for value in table.values() for p in named_files(value, base_dir)]
    if isinstance(table, list | tuple):
        return [p for value in table for p in named_files(value, base_dir)]
    if isinstance(table, str | Path) and str(table):
        path = Path(table).expanduser()
        path = path if path.is_absolute() else Path(base_dir) / path
        return [path] if path.is_file() else []
    return []


class OutputLock:
    """An exclusive lock on ``OUTPUT.lock`` for the life of a ``with`` block."""

    def __init__(self, output: str | os.PathLike) -> None:
        self.output = Path(output)
        self.path = _lock_path(self.output)
        self._fd: int | None = None

    def __enter__(self) -> OutputLock:
        self._fd = os.open(self.path, os.O_CREAT | os.O_RDWR, 0o644)
        if fcntl is not None:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(self._fd)
                self._fd = None
                raise OutputError(
                    f"{self.output} is being written by another process (lock {self.path}); "
                    "wait for it or choose another output"
                ) from None
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.path)
            os.close(self._fd)
            self._fd = None


PARTIAL_SUFFIX = ".partial"

#: root attributes a result file holds only while its run writes it (the outputs written
#: so far; removed when the file is renamed into place)
IN_PROGRESS_ATTRIBUTES = ("outputs",)


def check_complete_result(path: str | os.PathLike, attrs) -> None:
    """Refuse the partial file of a run (``NAME.partial``, or a file whose root ``attrs``
    mark it as still being written: :data:`IN_PROGRESS_ATTRIBUTES`, or ``complete`` false)
    with the command that resumes it. A run that failed and was kept under its final name
    (root attribute ``incomplete``) is not refused.
    **Raises:** :class:`IncompleteResultError`."""
    path = Path(path)
    partial = path.name.endswith(PARTIAL_SUFFIX)
    partial = partial or any(name in attrs for name in IN_PROGRESS_ATTRIBUTES)
    if "complete" in attrs and not bool(attrs["complete"]):
        partial = True
    if partial:
        final = path.name[: -len(PARTIAL_SUFFIX)] if path.name.endswith(PARTIAL_SUFFIX) else None
        target = f" -o {path.with_name(final)}" if final else ""
        raise IncompleteResultError(
            f"{path}: is the file of an incomplete run (in progress or stopped); its "
            f"outputs are not all written: resume it with vivjax run CONFIG{target} --resume"
        )


def file_digests(paths: Iterable[str | os.PathLike]) -> dict[str, str]:
    """SHA-256 (hex) of each file, keyed by its path as given."""
    out = {}
    for p in paths:
        h = hashlib.sha256()
        with open(p, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        out[str(p)] = h.hexdigest()
    return out


def fsync_path(path: str | os.PathLike) -> None:
    """Flush a file's or a folder's data and metadata to the disk (``fsync``)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def durable_write(
    path: str | os.PathLike, write: Callable[[Path], None], fault: str | None = None
) -> None:
    """:func:`atomic_write` with the temporary file flushed to the disk before the rename
    and the folder after it, so the new file survives a power cut as well as a killed
    process: under ``path`` there is the old file or the whole new one, never a part.
    ``fault`` names the :func:`fault_point` between the write and the rename."""

    def synced(tmp: Path) -> None:
        write(tmp)
        fsync_path(tmp)
        if fault is not None:
            fault_point(fault)

    atomic_write(path, synced)
    with contextlib.suppress(OSError):  # a folder that cannot be opened (Windows)
        fsync_path(Path(path).parent)


def array_digest(arrays) -> str:
    """SHA-256 (hex) of named arrays: each name, dtype, shape and bytes, in name order."""
    import numpy as np

    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save_arrays(path: str | os.PathLike, arrays, fault: str | None = None) -> None:
    """Write named arrays to an ``.npz`` file with their :func:`array_digest` (entry
    ``sha256``), through :func:`durable_write`."""
    import numpy as np

    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    digest = np.asarray(array_digest(arrays))

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            np.savez(f, sha256=digest, **arrays)

    durable_write(path, write, fault)


def load_arrays(path: str | os.PathLike) -> dict | None:
    """The arrays of a :func:`save_arrays` file, or None when it is missing, does not
    read, or its digest does not match (a torn or damaged file)."""
    import zipfile

    import numpy as np

    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
        return None
    digest = arrays.pop("sha256", None)
    if digest is None or str(digest) != array_digest(arrays):
        return None
    return arrays


def remove_tree(path: str | os.PathLike) -> None:
    """Remove a file or a folder with everything in it; nothing when it is not there."""
    import shutil

    path = Path(path)
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


#: Environment variable of :func:`fault_point`.
FAULT_POINT_VARIABLE = "VIVJAX_FAULT_POINT"
_fault_counts: dict[str, int] = {}


def fault_point(name: str) -> None:
    """A test hook at a named point of a write: with ``VIVJAX_FAULT_POINT=NAME`` (or
    ``NAME:N``) the process kills itself with SIGKILL the first (N-th) time it gets here,
    as a crash or ``kill -9`` would. Unset, it does nothing."""
    spec = os.environ.get(FAULT_POINT_VARIABLE)
    if not spec:
        return
    want, _, count = spec.partition(":")
    if want != name:
        return
    _fault_counts[name] = _fault_counts.get(name, 0) + 1
    if _fault_counts[name] == int(count or 1):
        import signal

        os.kill(os.getpid(), signal.SIGKILL)
