"""Figures of a dynamic result file: time series at chosen arc lengths, envelopes along it.

:func:`plot_result` reads a file written by ``vivjax run`` and draws, with
``matplotlib.figure.Figure`` (the process's pyplot state and backend are not touched):

- ``time_series.png``: effective tension, bending moment and maximum tensile stress
  against time at the chosen arc lengths (default: near the bottom, the middle and the
  top), and the magnitude of the top reaction;
- ``envelopes.png``: minimum, mean and maximum along the arc length of the effective
  tension, the bending moment, the maximum tensile stress and the displacement from the
  static shape.

The title is the config's ``description`` (or the file name), read from the stored config
text in its stored format (TOML or YAML). The file is read through
:func:`vivjax._io.results.read_result`. ``vivjax plot`` is its
command: the result must be a complete HDF5 result of ``vivjax run`` (not the partial
file of a run), the arc lengths within the riser (0 to its length), and the folder goes
through :func:`vivjax._io.files.claim_output`. Imports only h5py, numpy, matplotlib and
:mod:`vivjax._io`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from vivjax._io.files import claim_output
from vivjax._io.results import Quantities, read_result
from vivjax._io.results_file import dataset_path
from vivjax._io.schema import ConfigError

#: quantities of a dynamic result file that the figures read
QUANTITIES = (
    "effective_tension",
    "max_tensile_stress",
    "bending_moment",
    "reaction_top",
    "position",
)

#: datasets of a dynamic result file that the figures read
REQUIRED_DATASETS = (
    "time",
    *(f"{g}/arc_length" for g in ("nodes", "segments", "joints")),
    *(dataset_path(k) for k in QUANTITIES),
)


def _quantity(q: Quantities, name: str) -> np.ndarray:
    """The time series ``name`` of ``q``, read by :func:`plot_result` (in :data:`QUANTITIES`)."""
    value = getattr(q, name)
    assert value is not None, f"read_result did not read {name}, asked for in QUANTITIES"
    return value


def _nearest(s: np.ndarray, at) -> list[int]:
    return sorted({int(np.argmin(np.abs(s - a))) for a in at})


def _check_at(at, length: float) -> None:
    """Refuse an arc length that is not finite or lies outside 0 .. ``length``."""
    tol = 1e-9 * max(1.0, length)
    for a in at:
        if not (math.isfinite(a) and -tol <= a <= length + tol):
            raise ConfigError(
                f"--at {a:g}: outside the riser; give arc lengths from 0 to {length:g} m "
                "(from the bottom end)"
            )


def default_folder(path) -> Path:
    """``RESULT stem + _plots`` beside the result."""
    path = Path(path)
    return path.with_name(path.stem + "_plots")


def plot_result(path, folder=None, at=None) -> list[Path]:
    """Draw the figures of a dynamic result file into ``folder`` (default:
    :func:`default_folder`); ``at``: arc lengths [m] of the time series, 0 to the riser's
    length. Returns the paths written.

    **Raises:** :class:`~vivjax._io.schema.ConfigError` for a file that is not an HDF5
    result of ``vivjax run`` (naming the file, or its missing dataset) and for an arc
    length outside the riser; :class:`vivjax._io.files.IncompleteResultError` for the
    partial file of a run."""
    from matplotlib.figure import Figure

    path = Path(path)
    folder = Path(folder) if folder is not None else default_folder(path)
    r = read_result(path, QUANTITIES, dynamic=True, why="cannot plot it")
    length = float(r.arc_length.nodes[-1])
    if at:
        _check_at(at, length)
    title = r.description or path.name
    t, q = r.time, r.dynamic
    # read_result(dynamic=True) refuses a file without /time or without a quantity asked for
    assert t is not None and q is not None, "read_result(dynamic=True) returned no time series"
    s_seg, s_joint, s_node = r.arc_length.segments, r.arc_length.joints, r.arc_length.nodes
    te, moment, stress = (
        _quantity(q, k) for k in ("effective_tension", "bending_moment", "max_tensile_stress")
    )
    top = np.linalg.norm(_quantity(q, "reaction_top"), axis=-1)
    position = _quantity(q, "position")
    static = r.static.position if r.static is not None else None
    at = [0.05 * length, 0.5 * length, 0.95 * length] if not at else list(at)
    folder.mkdir(parents=True, exist_ok=True)
    written = []

    fig = Figure(figsize=(8, 10))
    axes = fig.subplots(4, 1, sharex=True)
    for j in _nearest(s_seg, at):
        axes[0].plot(t, te[:, j] / 1e3, label=f"s = {s_seg[j]:.4g} m")
        axes[2].plot(t, stress[:, j] / 1e6, label=f"s = {s_seg[j]:.4g} m")
    for j in _nearest(s_joint, at) if s_joint.size else []:
        axes[1].plot(t, moment[:, j] / 1e3, label=f"s = {s_joint[j]:.4g} m")
    axes[3].plot(t, top / 1e3, color="k")
    axes[0].set_ylabel("effective tension [kN]")
    axes[1].set_ylabel("bending moment [kN m]")
    axes[2].set_ylabel("max tensile stress [MPa]")
    axes[3].set_ylabel("|top reaction| [kN]")
    axes[3].set_xlabel("time [s]")
    for ax in axes[:3]:
        if ax.lines:
            ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle(title)
    fig.tight_layout()
    written.append(folder / "time_series.png")
    fig.savefig(written[-1], dpi=110)

    fig = Figure(figsize=(8, 10))
    axes = fig.subplots(4, 1, sharex=True)
    reference = static if static is not None else position.mean(axis=0)
    displacement = np.linalg.norm(position - reference, axis=-1)
    rows = [
        (s_seg, te / 1e3, "effective tension [kN]"),
        (s_joint, moment / 1e3, "bending moment [kN m]"),
        (s_seg, stress / 1e6, "max tensile stress [MPa]"),
        (s_node, displacement, "displacement from statics [m]"),
    ]
    for ax, (s, values, label) in zip(axes, rows, strict=True):
        if s.size:
            ax.fill_between(
                s, values.min(axis=0), values.max(axis=0), alpha=0.35, label="min to max"
            )
            ax.plot(s, values.mean(axis=0), label="mean")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axes[-1].set_xlabel("arc length from the bottom end [m]")
    fig.suptitle(f"{title}: envelopes over {t[0]:g} to {t[-1]:g} s")
    fig.tight_layout()
    written.append(folder / "envelopes.png")
    fig.savefig(written[-1], dpi=110)
    return written


def plot_from_args(args) -> int:
    """``vivjax plot RESULT.h5 [-o FOLDER] [--at S ...]``."""
    from vivjax._errors import UserError

    path = Path(args.result)
    if not path.is_file():
        raise ConfigError(f"result file {str(path)!r} does not exist")
    folder = Path(args.output) if args.output else default_folder(path)
    with claim_output(folder, [path], folder=True) as folder:
        try:
            written = plot_result(path, folder, args.at)
        except UserError:
            raise
        except (KeyError, ValueError) as err:
            raise ConfigError(f"{path}: cannot plot it ({err})") from None
    for p in written:
        print(f"figure written to {p}")
    return 0
