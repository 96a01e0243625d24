"""Running a sweep: the chunks not yet done, here or on Dask, into the sweep file.

:func:`run_sweep` runs the chunks (:mod:`vivjax.sweep._chunks`) not yet done, in this
process or on Dask (:mod:`vivjax.sweep._distributed`), appends each to the output file as it
completes (:mod:`vivjax.sweep._output`) and stops after the chunk in progress on SIGINT.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from vivjax._interrupts import Interrupted, StopRequest
from vivjax._precision import require_x64
from vivjax._progress import progress_bar
from vivjax.sweep._chunks import (  # noqa: F401  (Plan, make_plan, run_chunk: public here too)
    PLAN_PROGRESS_CASES,
    Plan,
    base_geometry,
    chunk_size,
    cross_flow_frequency,
    make_plan,
    run_chunk,
)
from vivjax.sweep._config import Sweep, check_chunk_memory

if TYPE_CHECKING:
    from vivjax._io.config import Config

#: A sweep stopped (SIGINT, SIGTERM) after writing the chunks done so far to the partial
#: folder: :class:`vivjax._interrupts.Interrupted` (``partial``, ``done``, ``total``).
SweepInterrupted = Interrupted


@dataclass
class SweepOutcome:
    path: Path
    plan: Plan
    n_cases: int
    n_chunks: int
    ran_chunks: int
    failed: list[int]
    wall: float
    natural_frequency: float


def run_sweep(
    sweep: Sweep,
    output: str | Path,
    *,
    resume: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    client=None,
    task: Callable | None = None,
    progress: bool | None = None,
    on_chunk: Callable[[int, dict], None] | None = None,
    modes: bool = True,
) -> SweepOutcome:
    """Run ``sweep`` into ``output`` (its chunks kept in ``output.partial.d`` as they
    complete, the file written from them and renamed into place at the end).

    Chunks run in this process, or on Dask with ``workers`` (a LocalCluster of that many
    processes), ``scheduler`` (an existing cluster's address) or ``client``; ``task`` is the
    function a Dask task runs (default :func:`vivjax.sweep._distributed.chunk_task`).
    ``resume`` continues from ``output.partial.d``, skipping the chunks it holds (those
    that verify).
    ``on_chunk(index, result)`` runs after each chunk is written; a ``KeyboardInterrupt``
    from it, or SIGINT, stops the sweep after that write. ``modes``: store the base case's
    first cross-flow natural frequency (needed for reduced-velocity plots).

    **Raises:** :class:`ConfigError` (cases that do not batch, a chunk too large for the
    machine's memory: :func:`~vivjax.sweep._config.check_chunk_memory`), ``ResumeError``,
    :class:`SweepInterrupted`.
    """
    from vivjax.sweep._output import SweepWriter

    require_x64()
    check_chunk_memory(sweep)
    start = time.perf_counter()
    plan, built = make_plan(
        sweep, progress=progress if sweep.n_cases >= PLAN_PROGRESS_CASES else False
    )
    output = Path(output)
    if resume:
        writer = SweepWriter.resume(output, sweep, plan)
    else:
        f_n = cross_flow_frequency(sweep) if modes else float("nan")
        writer = SweepWriter(output, sweep, plan, base_geometry(sweep), f_n)
    todo = [i for i in range(sweep.n_chunks) if i not in writer.done_chunks()]
    done_cases = sweep.n_cases - sum(len(sweep.chunk(i)) for i in todo)
    bar = progress_bar(sweep.n_cases, "sweep", "case", progress, initial=done_cases)
    ran = 0
    try:
        with (
            StopRequest("the chunk in progress") as stop,
            _chunk_results(sweep, plan, built, todo, workers, scheduler, client, task) as results,
        ):
            for index, result in results:
                writer.write_chunk(index, result)
                ran += 1
                bar.update(len(result["cases"]))
                if on_chunk is not None:
                    on_chunk(index, result)
                if stop() and ran < len(todo):
                    raise KeyboardInterrupt
    except KeyboardInterrupt:
        bar.close()
        done = len(writer.done_chunks())
        writer.abandon()
        raise SweepInterrupted.of_sweep(writer.partial, done, sweep.n_chunks) from None
    except BaseException:
        bar.close()
        writer.abandon()
        raise
    bar.close()
    failed = writer.failed_cases()
    f_n = writer.natural_frequency()
    writer.close()
    return SweepOutcome(
        path=output,
        plan=plan,
        n_cases=sweep.n_cases,
        n_chunks=sweep.n_chunks,
        ran_chunks=ran,
        failed=failed,
        wall=time.perf_counter() - start,
        natural_frequency=f_n,
    )


@contextlib.contextmanager
def _chunk_results(sweep, plan, built, todo, workers, scheduler, client, task):
    """(index, result) of each chunk in ``todo`` as it completes."""
    if workers is None and scheduler is None and client is None:
        yield ((i, run_chunk(sweep, i, plan, built)) for i in todo)
        return
    from vivjax.sweep import _distributed as distributed

    with contextlib.ExitStack() as stack_:
        if client is None:
            client = stack_.enter_context(distributed.dask_client(workers, scheduler))
        results = distributed.chunk_results(client, sweep.payload(), plan.as_dict(), todo, task)
        stack_.callback(results.close)
        yield results


def case_results_folder(output: str | Path) -> Path:
    """Where ``sweep.execution.case_results`` puts the result files: ``<stem>_cases/``."""
    output = Path(output)
    return output.with_name(output.stem + "_cases")


def case_result_path(folder: str | Path, c: int) -> Path:
    """The result file of flat case ``c``."""
    return Path(folder) / f"case_{c:04d}.h5"


def case_config(sweep: Sweep, c: int) -> Config:
    """Case ``c``'s model config with its TOML text (which its result file stores)."""
    from vivjax._io.config import config_from_dict, dict_to_toml

    raw = sweep.case_raw(c)
    return config_from_dict(raw, sweep.base.base_dir, text=dict_to_toml(raw))


def run_case_results(sweep: Sweep, folder: str | Path, progress: bool | None = None) -> list:
    """Run every case as ``vivjax run`` does (statics, then the time integration) into
    ``folder/case_<i>.h5``; returns the paths. A complete file that stores the case's
    config is kept (so a repeated sweep runs only the missing cases), an interrupted one
    is resumed. Each file's root attribute ``config_dir`` is the base config's folder,
    against which ``vivjax post`` resolves the relative paths of the stored config (table
    and RAO files).
    """
    from vivjax._io.results import read_result
    from vivjax._io.results_file import partial_folder, write_result_attributes
    from vivjax._pipeline import run_dynamics

    require_x64()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for c in range(sweep.n_cases):
        config = case_config(sweep, c)
        path = case_result_path(folder, c)
        paths.append(path)
        if path.is_file():
            stored = read_result(path, (), check=False)
            same = stored.config == config.text and stored.incomplete is None
            if same:
                continue
            path.unlink()
        run_dynamics(config, path, progress=progress, resume=partial_folder(path).is_dir())
        write_result_attributes(
            path,
            config_dir=str(Path(sweep.base.base_dir).resolve()),
            sweep_case=sweep.describe(c),
        )
    return paths
