"""The one mapping of errors to exit statuses and ``vivjax:`` lines on stderr.

:func:`exit_status` runs a command and turns what it raises into a status: 2 for bad input
(:class:`vivjax._errors.UserError`), 1 for a computation that failed
(:class:`vivjax._errors.RunError`), 130 for a job stopped on request
(:class:`vivjax._interrupts.Interrupted`), each printed as one line per problem without a
traceback. With ``process=True`` (the ``vivjax`` command, :func:`vivjax.cli.main`) it also
maps what ends a process: Ctrl-C (130), other I/O errors and a full disk (1), memory (1)
and any other exception (1, "internal error"). ``debug=True`` (``--debug``) raises instead
of mapping. The script entry points (``calibrate_main``, ``synth_main``, ``sweep_from_args``,
``import_main``, ``check_main``) map with the same function, ``process=False``: Ctrl-C and a
fault of vivjax itself reach the script as exceptions.

Imports only :mod:`vivjax._errors` and :mod:`vivjax._interrupts`.
"""

from __future__ import annotations

import errno
import os
import sys
from collections.abc import Callable

from vivjax._errors import RunError, UserError
from vivjax._interrupts import Interrupted

#: exit statuses
OK, FAILED, BAD_INPUT, STOPPED = 0, 1, 2, 130


def error_lines(err: BaseException) -> list[str]:
    """The lines of an error's message (a config error's problems, a record error's header
    naming the file and its problems), or the error's class name for an empty one."""
    return str(err).splitlines() or [type(err).__name__]


def _say(lines, prefix: str = "") -> None:
    for line in lines:
        print(f"vivjax: {prefix}{line}", file=sys.stderr)


def _stopped(err: Interrupted) -> list[str]:
    lines = error_lines(err)
    if err.resume:
        lines[-1] += f"; continue with: {err.resume}"
    return lines


def exit_status(
    call: Callable[[], int | None],
    *,
    debug: bool = False,
    process: bool = False,
    hard_exit: bool = False,
) -> int:
    """``call()``'s exit status (module docstring); ``hard_exit``: end the process with
    ``os._exit(1)`` after a failed write (:class:`RunError` that is an ``OSError``), whose
    open HDF5 handle would crash the interpreter's clean-up."""
    try:
        return int(call() or 0)
    except Interrupted as err:
        if debug:
            raise
        _say(_stopped(err))
        return STOPPED
    except UserError as err:
        if debug:
            raise
        kind = "config error: " if type(err).__name__.endswith("ConfigError") else ""
        _say(error_lines(err), kind)
        return BAD_INPUT
    except RunError as err:
        if debug:
            raise
        _say(error_lines(err))
        if hard_exit and isinstance(err, OSError):
            # A failed HDF5 write leaves a file handle that the library cannot close, and
            # its clean-up at interpreter exit would crash the process: end it here. The
            # partial file on disk is as its last complete write left it.
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(FAILED)
        return FAILED
    except KeyboardInterrupt:
        if debug or not process:
            raise
        _say(["interrupted"])
        return STOPPED
    except OSError as err:
        if debug or not process:
            raise
        if err.errno == errno.ENOSPC:
            what = f" writing {err.filename}" if err.filename else ""
            _say(
                [
                    f"no space left on the device{what}; free some space and rerun "
                    "(a dynamic run continues with --resume)"
                ]
            )
        else:
            _say([str(err)])
        return FAILED
    except MemoryError:
        if debug or not process:
            raise
        _say(["out of memory; use fewer segments, outputs or cases"])
        return FAILED
    except Exception as err:  # noqa: BLE001 - the last line of defence: one line, no traceback
        if debug or not process:
            raise
        first = str(err).splitlines()[0] if str(err) else ""
        _say(
            [
                f"internal error: {type(err).__name__}: {first}"
                " (rerun with --debug for the traceback)"
            ]
        )
        return FAILED
