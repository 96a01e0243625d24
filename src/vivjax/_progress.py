"""Progress of long runs: a bar on a terminal, plain lines in a log.

:func:`progress_bar` returns a tqdm bar when standard error is a terminal and plain text
lines otherwise (a log file, a CI job, a notebook without widgets), so a long first run
in a batch job still says how far it is. A line gives the count, the simulated time, the
wall time and an estimate of the time left; the estimate uses the rate after the first
update, which holds the compilation, so it leaves compilation out. Lines come at most every
``VIVJAX_PROGRESS_INTERVAL`` seconds (default 5) and at the end. Imports nothing from
vivjax.
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any, Protocol


def _in_notebook_with_widgets() -> bool:
    if "ipykernel" not in sys.modules:
        return False
    try:
        import ipywidgets  # noqa: F401
    except ImportError:
        return False
    return True


def _clock(seconds: float) -> str:
    seconds = max(0.0, seconds)
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


class ProgressReporter(Protocol):
    """What :func:`progress_bar` returns: a tqdm bar, a :class:`LineProgress` or a silent
    reporter."""

    def update(self, k: int = 1) -> Any: ...

    def set_postfix(self, **values: Any) -> Any: ...

    def close(self) -> Any: ...


class LineProgress:
    """Plain progress lines on a stream, at most one every ``interval`` seconds."""

    def __init__(
        self,
        total: int,
        desc: str,
        unit: str,
        *,
        seconds_per_unit: float | None = None,
        initial: int = 0,
        interval: float | None = None,
        stream=None,
    ) -> None:
        self.total, self.desc, self.unit = total, desc, unit
        self.seconds_per_unit = seconds_per_unit
        self.n = initial
        if interval is None:
            interval = float(os.environ.get("VIVJAX_PROGRESS_INTERVAL", "5"))
        self.interval = interval
        self.stream = sys.stderr if stream is None else stream
        self.start = time.perf_counter()
        self._first: tuple[float, int] | None = None
        self._last_print = -float("inf")
        self.postfix = ""

    def set_postfix(self, **values) -> None:
        """Values shown at the end of the next line (as tqdm's ``set_postfix``)."""
        self.postfix = ", ".join(f"{k}={v}" for k, v in values.items())

    def update(self, k: int = 1) -> None:
        self.n += k
        now = time.perf_counter()
        if self._first is None:
            self._first = (now, self.n)
        if now - self._last_print >= self.interval or self.n >= self.total:
            self._last_print = now
            self.stream.write(self.line(now) + "\n")
            self.stream.flush()

    def line(self, now: float) -> str:
        wall = now - self.start
        parts = [f"{self.desc}: {self.n}/{self.total} {self.unit}"]
        if self.seconds_per_unit is not None:
            t = self.n * self.seconds_per_unit
            parts.append(f"t = {t:g} s of {self.total * self.seconds_per_unit:g} s")
        parts.append(f"wall {_clock(wall)}")
        t0, n0 = self._first or (now, self.n)
        if self.n < self.total and self.n > n0 and now > t0:
            rate = (self.n - n0) / (now - t0)
            parts.append(f"ETA {_clock((self.total - self.n) / rate)}")
        if self.postfix:
            parts.append(self.postfix)
        return ", ".join(parts)

    def close(self) -> None:
        pass


class _Silent:
    n = 0

    def update(self, k: int = 1) -> None:
        self.n += k

    def set_postfix(self, **values) -> None:
        pass

    def close(self) -> None:
        pass


def progress_bar(
    total: int,
    desc: str,
    unit: str,
    enabled: bool | None = None,
    *,
    seconds_per_unit: float | None = None,
    initial: int = 0,
) -> ProgressReporter:
    """A progress reporter with ``update(k)`` and ``close()``.

    ``enabled``: None shows progress (a bar on a terminal, lines elsewhere), False shows
    nothing, True shows it as for None.
    """
    if enabled is False:
        return _Silent()
    if sys.stderr.isatty():
        from tqdm.std import tqdm

        return tqdm(total=total, initial=initial, desc=desc, unit=unit)
    if _in_notebook_with_widgets():
        from tqdm.notebook import tqdm

        return tqdm(total=total, initial=initial, desc=desc, unit=unit)
    return LineProgress(total, desc, unit, seconds_per_unit=seconds_per_unit, initial=initial)
