"""What the towing-tank set-ups (:mod:`vivjax.calibration._setups`) share:
:class:`SetupError`; the run's flow along +x (:func:`run_flow`: a tow speed or the run's
current profile; every run's depth table padded to the record's longest, so the runs share
one pytree structure; the speeds at the segment midpoints and the notes of the flow); the
record's ``roughness_kd`` and ``turbulence_intensity`` in the hydrodynamics table; and the
component frequencies of a mode-tuned response lift model (:func:`set_lift_modes`).

Imports :mod:`vivjax._errors`, :mod:`vivjax._io.records`, :mod:`vivjax._model`,
:mod:`vivjax._physics.lift` and :mod:`vivjax._solvers.modes`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, cast

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from vivjax._errors import UserError
from vivjax._io.records import Record, Run
from vivjax._model import Model
from vivjax._physics.lift import ModalResponseLift
from vivjax._solvers.modes import with_lift_modes


class SetupError(UserError, ValueError):
    """A record or run cannot be turned into a model (unsupported kind, missing data)."""


def needs_lift_modes(model: Model) -> bool:
    """Whether ``model`` has a mode-tuned response lift model whose component frequencies
    are still to be set (``components = "modes"`` without ``frequencies``)."""
    lift = model.lift_model
    return isinstance(lift, ModalResponseLift) and bool(
        np.any(np.isnan(np.asarray(lift.frequencies)))
    )


def set_lift_modes(models: list[Model], dof: str | None = None) -> list[Model]:
    """The models with the component frequencies of a mode-tuned response lift model set to
    their cross-flow wet natural frequencies (:func:`vivjax._solvers.modes.with_lift_modes`)
    at the rest position ``boundary.anchor`` (the static state of the calibration set-ups,
    which start there); unchanged for any other lift model. The frequencies are those of
    the coefficients the models carry (the starting values of a calibration) and stay fixed
    while coefficients are fitted.

    **Raises:** :class:`SetupError` for a forced-motion set-up (``dof = "forced_cf"``), which
    has no natural modes to tune to."""
    if not any(needs_lift_modes(m) for m in models):
        return list(models)
    if dof == "forced_cf":
        raise SetupError(
            "hydrodynamics.lift_model.components = 'modes': a forced-motion record "
            "(dof 'forced_cf') has no natural modes; give hydrodynamics.lift_model.frequencies"
        )
    return [with_lift_modes(m, m.boundary.anchor) for m in models]


def _record_hydrodynamics(record: Record, hydrodynamics: Mapping | None) -> dict:
    """``hydrodynamics`` with the record's ``/model`` ``roughness_kd`` and
    ``turbulence_intensity``, where the record gives them, as ``roughness`` and
    ``turbulence_intensity`` (the record wins over the config: it is what was tested). Keys
    set to None (a default not given) are dropped, so a validated table validates again."""

    def given(d: Mapping) -> dict:
        return {k: given(v) if isinstance(v, Mapping) else v for k, v in d.items() if v is not None}

    out = given(dict(hydrodynamics or {}))
    if record.model.roughness_kd is not None:
        out["roughness"] = float(record.model.roughness_kd)
    if record.model.turbulence_intensity is not None:
        out["turbulence_intensity"] = float(record.model.turbulence_intensity)
    return out


def run_flow(run: Run) -> tuple[np.ndarray, np.ndarray]:
    """``(depths (K,), speeds (K,))`` of a run's flow along +x: ``[0], [tow_speed]`` for a
    tow at one speed, the two columns of ``current_profile`` otherwise (depth below the
    mean surface, m; speed, m/s; piecewise linear in depth, constant beyond the ends)."""
    if run.current_profile is None:
        # a valid run gives tow_speed or current_profile (the record check requires one)
        return np.zeros(1), np.array([float(cast(float, run.tow_speed))])
    profile = np.asarray(run.current_profile, dtype=np.float64)
    return profile[:, 0].copy(), profile[:, 1].copy()


def _flow_levels(runs) -> int:
    """The depth levels every run's current table is padded to (one pytree structure)."""
    return max(run_flow(run)[0].size for run in runs)


def _with_flow(model: Model, run: Run, levels: int) -> tuple[Model, np.ndarray]:
    """``model`` in the run's current (a :class:`~vivjax._physics.current.DepthProfileCurrent`
    of ``levels`` depths along +x, the table padded below its last depth with its last
    speed, which the constant extrapolation gives anyway), and the speeds at the segment
    midpoints (m/s). A run with a tow speed and one level is the same pytree with the same
    arrays as the uniform current of the set-up's config."""
    depths, speeds = run_flow(run)
    pad = levels - depths.size
    depths = np.concatenate([depths, depths[-1] + np.arange(1, pad + 1)])
    speeds = np.concatenate([speeds, np.full(pad, speeds[-1])])
    model = eqx.tree_at(
        lambda m: (
            m.environment.current.depths,
            m.environment.current.speeds,
            m.environment.current.headings,
        ),
        model,
        (jnp.asarray(depths), jnp.asarray(speeds), jnp.zeros(levels)),
    )
    anchor = np.asarray(model.boundary.anchor)
    mid_depth = np.maximum(-0.5 * (anchor[1:, 2] + anchor[:-1, 2]), 0.0)
    return model, np.interp(mid_depth, depths, speeds)


def _flow_note(run: Run, at_segments: np.ndarray, diameter: float, nu: float) -> dict:
    """``tow_speed`` (None for a profile), ``current_profile`` (for a profile),
    ``speed_max`` the largest |speed| at a segment midpoint and ``reynolds`` from it."""
    speed_max = float(np.max(np.abs(at_segments)))
    note: dict[str, Any] = {"tow_speed": run.tow_speed, "speed_max": speed_max}
    if run.current_profile is not None:
        note["current_profile"] = np.asarray(run.current_profile)
    note["reynolds"] = speed_max * diameter / nu
    return note
