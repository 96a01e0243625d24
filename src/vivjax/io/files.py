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

Imports only :mod:`vivjax.errors`.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import secrets
from collections.abc import Callable, Iterable
from pathlib import Path

from vivjax.errors import UserError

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
    inputs: Iterable[str | os.PathLike] = (),
    option: str = "-o",
    *,
    folder: bool = False,
):
    """Check an output against the command's ``inputs`` and hold its lock: ``with
    claim_output(out, inputs) as out: ...``.

    ``inputs`` is every file the command reads (the config, the record, result and table
    files it names). A file output (:func:`check_output`) is refused when it is a folder,
    one of the inputs, or in a folder that does not exist; a ``folder`` output
    (:func:`check_output_folder`) when it is a file. The lock file ``OUTPUT.lock`` must not
    be an input either (it is removed at the end). **Raises:** :class:`OutputError`.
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

    def __init__(self, output: str | os.PathLike):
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
