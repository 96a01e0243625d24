"""The validated sweep (:class:`Sweep`): its base config, parameters and settings, its
cases (shape, values, configs, chunks), the window the responses are taken over
(:func:`window_outputs`), what a worker receives (:meth:`Sweep.payload`), and the memory a
chunk of cases takes (:func:`chunk_memory`, refused by :func:`check_chunk_memory` where it
would not fit in the machine's memory).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from vivjax._io.config import Config, ConfigError, config_from_dict
from vivjax.sweep._parameters import Parameter, apply_values

__all__ = [
    "CHUNK_MEMORY_FRACTION",
    "CHUNK_QUANTITIES",
    "Sweep",
    "check_chunk_memory",
    "chunk_memory",
    "machine_memory",
    "window_outputs",
]


#: arrays of (cases, outputs, nodes, 3) float64 a chunk holds at once: the positions and
#: velocities of the window's saved states and as many working arrays of the responses
CHUNK_QUANTITIES = 4

#: the fraction of the machine's memory a chunk may take
CHUNK_MEMORY_FRACTION = 0.5


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: its text, the base model config, the parameters and settings."""

    text: str
    fmt: str
    source: str
    folder: str
    base_text: str
    base_source: str
    base_file: str | None  # the base model config file; None for an inline [sweep.model]
    base: Config
    base_raw: dict = field(repr=False)
    parameters: tuple[Parameter, ...]
    combine: str
    window: tuple[float, float]
    keep: tuple[str, ...]
    save_time_series: bool
    chunk_cases: int
    shard: bool
    scatter: str | None = None  # the scatter diagram file, when the cases are its cells
    case_results: bool = False

    @property
    def shape(self) -> tuple[int, ...]:
        """Case dimensions: one per parameter (product) or (cases,) (zip)."""
        if self.combine == "zip":
            return (len(self.parameters[0]),)
        return tuple(len(p) for p in self.parameters)

    @property
    def n_cases(self) -> int:
        return math.prod(self.shape)

    @property
    def n_chunks(self) -> int:
        return -(-self.n_cases // self.chunk_cases)

    def chunk(self, i: int) -> range:
        """The flat case indices of chunk ``i``."""
        return range(i * self.chunk_cases, min((i + 1) * self.chunk_cases, self.n_cases))

    def case_values(self, c: int) -> tuple:
        """The parameters' values of flat case ``c`` (product: C order, the first parameter
        varying slowest)."""
        if self.combine == "zip":
            return tuple(p.values[c] for p in self.parameters)
        where = np.unravel_index(c, self.shape)
        return tuple(p.values[int(i)] for p, i in zip(self.parameters, where, strict=True))

    def case_raw(self, c: int) -> dict:
        """The base config's plain data with case ``c``'s values written in."""
        return apply_values(self.base_raw, self.base.data, self.parameters, self.case_values(c))

    def case_config(self, c: int) -> Config:
        return config_from_dict(self.case_raw(c), self.base.base_dir)

    def describe(self, c: int) -> str:
        """``key = value, ...`` of case ``c``."""
        return ", ".join(
            f"{p.name} = {v:g}" for p, v in zip(self.parameters, self.case_values(c), strict=True)
        )

    def payload(self) -> dict:
        """What a worker needs to run chunks of this sweep (:func:`sweep_from_payload`): the
        validated sweep itself, so a worker reads no file and validates nothing again."""
        return {"sweep": self}

    @property
    def duration(self) -> float:
        return float(self.base.data["simulation"]["duration"])

    @property
    def output_interval(self) -> float:
        return float(self.base.data["simulation"]["output_interval"])

    def window_outputs(self) -> tuple[int, int]:
        """(first, count): the window's outputs are k * output_interval for k in
        first .. first + count - 1 (k >= 1)."""
        return window_outputs(self.window, self.output_interval)


def window_outputs(window, output_interval: float) -> tuple[int, int]:
    first = max(1, math.ceil(window[0] / output_interval - 1e-9))
    last = math.floor(window[1] / output_interval + 1e-9)
    return first, last - first + 1


def chunk_memory(sweep: Sweep) -> int:
    """Bytes a chunk holds at once, estimated as chunk_cases x outputs of the window x
    nodes x 3 x 8 B x :data:`CHUNK_QUANTITIES`."""
    nodes = int(sweep.base.data["riser"]["segments"]) + 1
    outputs = sweep.window_outputs()[1]
    return sweep.chunk_cases * outputs * nodes * 3 * 8 * CHUNK_QUANTITIES


def machine_memory() -> int | None:
    """The machine's physical memory in bytes (None where the system does not say)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return None


def _gb(n: float) -> str:
    return f"{n / 1e9:.3g} GB"


def check_chunk_memory(sweep: Sweep, memory: int | None = None) -> None:
    """Refuse a chunk (:func:`chunk_memory`) larger than :data:`CHUNK_MEMORY_FRACTION` of
    ``memory`` (default: :func:`machine_memory`), naming ``sweep.execution.chunk_cases``,
    its value and the largest that fits. **Raises:** :class:`ConfigError`."""
    memory = machine_memory() if memory is None else memory
    if not memory:
        return
    need, limit = chunk_memory(sweep), CHUNK_MEMORY_FRACTION * memory
    if need <= limit:
        return
    per_case = need / sweep.chunk_cases
    nodes = int(sweep.base.data["riser"]["segments"]) + 1
    outputs = sweep.window_outputs()[1]
    raise ConfigError(
        f"sweep.execution.chunk_cases = {sweep.chunk_cases}: a chunk needs about "
        f"{_gb(need)} ({sweep.chunk_cases} cases x {outputs} outputs x {nodes} nodes x 3 x "
        f"8 B x {CHUNK_QUANTITIES}); at most {max(1, int(limit // per_case))} on this "
        f"machine ({CHUNK_MEMORY_FRACTION:g} of its {_gb(memory)} of memory)",
        sweep.source,
    )
