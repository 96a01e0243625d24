"""The load cases of ``vivjax post``: a result file's window of outputs and its rebuilt model.

:func:`read_case` reads a dynamic result file through :func:`vivjax._io.results.read_result`
(the quantities post-processing needs, in the time window only), and rebuilds the model
from the config text the file stores, in the format it stores (root attribute
``config_format``; TOML for a file without it). The window is the fatigue config's, else
the samples after the first :data:`RUN_START_FRACTION` of the run (the start-up
transient); it needs at least 3 samples.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from vivjax._errors import UserError
from vivjax._io.results import read_result
from vivjax._io.results_file import dataset_path
from vivjax._io.schema import ConfigError

if TYPE_CHECKING:
    from vivjax._io.config import Config
    from vivjax._model import Model

RUN_START_FRACTION = 0.2
"""The default window starts after this fraction of the run (the start-up transient)."""

#: quantities of a dynamic result file that post-processing reads
QUANTITIES = ("effective_tension", "wall_tension", "bending_moment", "curvature", "position")

#: datasets of a dynamic result file that post-processing reads
REQUIRED_DATASETS = (
    "time",
    *(f"{g}/arc_length" for g in ("nodes", "segments", "joints")),
    *(dataset_path(k) for k in QUANTITIES),
)

_WHY = "post-processing needs the outputs of vivjax run"


@dataclass
class CaseWindow:
    """One load case's window of a result file and its rebuilt model."""

    path: Path
    probability: float
    name: str
    time: np.ndarray  # (nt,) the window's samples
    incomplete: str | None
    config: Config
    model: Model
    arc: dict  # nodes, segments, joints
    data: dict  # effective_tension, wall_tension, bending_moment, curvature, position
    static_position: np.ndarray | None
    warnings: list = field(default_factory=list)


def rebuild_model(
    text: str, fmt: str, path: Path, config_dir: str | None = None
) -> tuple[Config, Model]:
    """The (config, model) of a result file from its stored config text in format ``fmt``;
    relative paths in it are tried against the result's folder, the folder its root
    attribute ``config_dir`` names (the base config's, in a sweep's case result), then the
    working folder."""
    from vivjax._io.build import build_model
    from vivjax._io.config import parse_config

    first = None
    bases = [path.parent] + ([Path(config_dir)] if config_dir else []) + [Path(".")]
    for base in bases:
        try:
            config = parse_config(text, fmt, base)
            model, _ = build_model(config)
            return config, model
        except UserError as err:
            first = first or err
    lines = getattr(first, "problems", None) or str(first).splitlines()
    raise ConfigError(f"{path}: cannot rebuild the model from the config it stores ({lines[0]})")


def window_mask(t: np.ndarray, window, path: Path, warn) -> np.ndarray:
    """The outputs of times ``t`` inside ``window`` (t0, t1) [s] (None: the default
    window); ``warn(line)`` is told of a window that ends after the last output."""
    if window is None:
        t0, t1 = RUN_START_FRACTION * float(t[-1]), float(t[-1])
    else:
        t0, t1 = window
        if t1 > t[-1] + 1e-9 * max(1.0, abs(t[-1])):
            warn(
                f"{path}: the window ends at {t1:g} s, after the last output "
                f"({t[-1]:g} s); using the samples up to {t[-1]:g} s"
            )
    keep = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    if keep.sum() < 3:
        raise ConfigError(
            f"{path}: {int(keep.sum())} samples in the window "
            f"[{t0:g}, {t1:g}] s (outputs from {t[0]:g} to {t[-1]:g} s); "
            "need at least 3"
        )
    return keep


def read_case(path: Path, probability: float, name: str, window) -> CaseWindow:
    """Load case ``name`` of probability ``probability``: the window of ``path``.

    **Raises:** :class:`~vivjax._io.schema.ConfigError` for a file that is missing, not
    HDF5, not a dynamic result, without a dataset post-processing needs or a stored
    config, with too few samples in the window, or whose config does not rebuild the
    model of its mesh; :class:`vivjax._io.files.IncompleteResultError` for the partial file
    of a run."""
    warnings: list[str] = []
    window_warnings: list[str] = []
    times = {}

    def select(t):
        times["all"] = t
        keep = window_mask(t, window, path, window_warnings.append)
        idx = np.flatnonzero(keep)
        return slice(int(idx[0]), int(idx[-1]) + 1)

    result = read_result(path, QUANTITIES, select, dynamic=True, why=_WHY)
    # read_result(dynamic=True) refuses a file without /time
    assert result.time is not None, "read_result(dynamic=True) returned no time"
    if not result.config:
        raise ConfigError(f"{path}: the result file stores no config (root attribute 'config')")
    if result.incomplete is not None:
        warnings.append(
            f"{path} is marked incomplete ({result.incomplete}); using its outputs "
            f"up to t = {times['all'][-1]:g} s"
        )
    warnings += window_warnings
    data = {k: getattr(result.dynamic, k) for k in QUANTITIES}
    arc = result.arc_length.as_dict()
    static = result.static.position if result.static is not None else None
    if static is None:
        warnings.append(
            f"{path}: no static shape (/static/nodes/position); displacements "
            "are from the mean position over the window"
        )
    config, model = rebuild_model(result.config, result.config_format, path, result.config_dir)
    if model.n_nodes != arc["nodes"].size:
        raise ConfigError(
            f"{path}: its config builds {model.n_nodes} nodes, the file holds {arc['nodes'].size}"
        )
    return CaseWindow(
        path,
        float(probability),
        name,
        result.time,
        result.incomplete,
        config,
        model,
        arc,
        data,
        static,
        warnings,
    )
