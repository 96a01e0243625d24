"""Stopping long jobs cleanly on Ctrl-C or SIGTERM.

:class:`Interrupted` is the one exception of a job that stopped on request: a run after a
chunk, a sweep after a chunk, a fit after an iteration (``vivjax._pipeline.RunInterrupted``,
``vivjax.sweep._run.SweepInterrupted`` and ``vivjax.calibration._optimise.FitInterrupted``
are this class). The command line ends it with status 130 and its message, followed by
the command that continues the job when :attr:`Interrupted.resume` is set.

:class:`StopRequest` turns the first SIGINT or SIGTERM into a request that the job asks for
at its next safe point (after a chunk of a run or a sweep is written, after an iteration
of a fit): the job then writes what it has and ends with a line saying how to resume. The
signal handler only sets a flag, so the signal never raises inside library code (an XLA
callback, an HDF5 write). A second signal raises ``KeyboardInterrupt`` at once. Outside
the main thread (where Python cannot install handlers) the request is never set. Imports
nothing from vivjax.
"""

from __future__ import annotations

import contextlib
import signal
import sys
from pathlib import Path
from typing import Any

__all__ = ["Interrupted", "StopRequest"]


class Interrupted(RuntimeError):  # noqa: N818 - a request, not an error
    """A job stopped on request (Ctrl-C, SIGTERM) at a safe point.

    ``partial`` is the partial result (a run's or a sweep's folder), ``checkpoint`` a fit's
    checkpoint, ``time`` the simulated time reached, ``done`` / ``total`` the chunks or
    iterations; each is None where it does not apply. ``resume`` is the command line that
    continues the job (set by the command that ran it; the CLI prints it).
    """

    def __init__(
        self,
        message: str,
        *,
        partial: str | Path | None = None,
        checkpoint: str | Path | None = None,
        time: float | None = None,
        done: int | None = None,
        total: int | None = None,
        resume: str | None = None,
    ):
        super().__init__(message)
        self.partial = None if partial is None else Path(partial)
        self.checkpoint = None if checkpoint is None else Path(checkpoint)
        self.time, self.done, self.total, self.resume = time, done, total, resume

    @classmethod
    def of_run(cls, time: float, partial: str | Path) -> Interrupted:
        """A time integration stopped at ``time`` after a chunk was written."""
        return cls(
            f"stopped at t = {time:g} s; the partial result is {partial}",
            time=time,
            partial=partial,
        )

    @classmethod
    def of_sweep(cls, partial: str | Path, done: int, total: int) -> Interrupted:
        """A sweep stopped after ``done`` of ``total`` chunks."""
        return cls(
            f"sweep stopped after {done} of {total} chunks; the results so far are in {partial}",
            partial=partial,
            done=done,
            total=total,
        )

    @classmethod
    def of_fit(cls, checkpoint: str | Path | None, done: int, total: int) -> Interrupted:
        """A fit stopped after iteration ``done`` of ``total``; its state is in the
        checkpoint (when there is one), so ``resume`` continues it to the uninterrupted
        result."""
        where = f"the checkpoint is {checkpoint}" if checkpoint else "no checkpoint was kept"
        return cls(
            f"fit stopped after iteration {done} of {total}; {where}",
            checkpoint=checkpoint,
            done=done,
            total=total,
        )


class StopRequest:
    """Context manager and callable: ``with StopRequest("the current chunk") as stop: ...
    if stop(): ...``; ``what`` names the point the job stops after."""

    def __init__(self, what: str = "the current step"):
        self.what = what
        self.requested = False
        self._previous: dict[int, Any] = {}  # what signal.signal returned

    def _handle(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        print(
            f"\nvivjax: stopping after {self.what} (Ctrl-C again to stop at once)",
            file=sys.stderr,
            flush=True,
        )

    def __enter__(self) -> StopRequest:
        for sig in (signal.SIGINT, signal.SIGTERM):
            with contextlib.suppress(ValueError):  # not the main thread
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    def __call__(self) -> bool:
        return self.requested
