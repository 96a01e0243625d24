"""Calibration losses: simulated runs against measured ones, as normalised residual vectors.

Every loss term is written as a vector of residuals ``r`` whose sum of squares is the
term's contribution, so the same function gives the loss (``sum r^2``), its gradient, and
the Jacobian of a Gauss-Newton covariance. Each run gives a residual vector of fixed length
(padded samples and missing channels are zero), and a batch of runs is one ``jax.vmap``
over stacked models and data, so the batched loss is exactly the sum of the per-run
losses. Optional smoothness regularisation (:mod:`vivjax.calibration._problem`) penalises
the change of slope of a table along log10(Re).

This module holds the batches of runs (:class:`RunBatch`, :func:`batch_residuals`,
:func:`batch_solve_status`) and the coefficients placed in a run's model
(:func:`with_coefficients`); it re-exports the parts it is built from, so every name
below imports from here:

- :mod:`vivjax.calibration._solves`: :class:`SolveSettings`, :func:`solve_states`,
  :func:`solve_status` (how runs are simulated, and why a solve failed);
- :mod:`vivjax.calibration._rigid_residuals`: the rigid-cylinder runs (:class:`RunData`,
  :func:`make_run_data`, :func:`run_residuals`, the terms :data:`TERMS`);
- :mod:`vivjax.calibration._flexible_residuals`: the flexible-riser runs
  (:class:`FlexibleRunData`, :func:`make_flexible_run_data`,
  :func:`flexible_run_residuals`, the terms :data:`FLEXIBLE_TERMS`);
- :mod:`vivjax.calibration._samples`: the window, thinning and padding of a run's samples
  and the measured dominant frequency, shared by both.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float

from vivjax._model import Model
from vivjax.calibration._flexible_residuals import (
    FLEXIBLE_TERMS,
    FlexibleRunData,
    flexible_observation_residuals,
    flexible_run_residuals,
    flexible_statistics,
    make_flexible_run_data,
    no_gauges,
    simulate_flexible_channels,
    simulate_flexible_observations,
    strain_statistics,
    tracking_statistics,
    with_flexible_measured,
)
from vivjax.calibration._rigid_residuals import (
    STATISTICS,
    TERMS,
    RunData,
    make_run_data,
    observation_residuals,
    run_residuals,
    simulate_observations,
    statistics,
    with_measured,
)
from vivjax.calibration._solves import SolveSettings, solve_states, solve_status

__all__ = [
    "FLEXIBLE_TERMS",
    "STATISTICS",
    "TERMS",
    "FlexibleRunData",
    "RunBatch",
    "RunData",
    "SolveSettings",
    "batch_residuals",
    "batch_solve_status",
    "flexible_observation_residuals",
    "flexible_run_residuals",
    "flexible_statistics",
    "make_flexible_run_data",
    "make_run_data",
    "model_residuals",
    "no_gauges",
    "observation_residuals",
    "run_residuals",
    "simulate_flexible_channels",
    "simulate_flexible_observations",
    "simulate_observations",
    "solve_states",
    "solve_status",
    "stack",
    "statistics",
    "strain_statistics",
    "tracking_statistics",
    "with_coefficients",
    "with_flexible_measured",
    "with_measured",
]


T = TypeVar("T")


class RunBatch(eqx.Module):
    """Runs simulated together: stacked models and data (leading axis: runs)."""

    models: Model
    data: RunData
    settings: SolveSettings = eqx.field(static=True)


def stack(trees: Sequence[T]) -> T:
    """Stack a list of equal-structure pytrees along a new leading axis (runs)."""
    return jax.tree.map(lambda *xs: jnp.stack(xs), *trees)


def with_coefficients(model: Model, hydrodynamics, lift_fields: dict | None = None) -> Model:
    """``model`` with ``hydrodynamics`` and the lift-model fields ``lift_fields`` placed in
    it (field name -> a scalar, e.g. ``a``, ``epsilon``, ``cl0`` of a
    :class:`~vivjax._physics.lift.WakeOscillatorLift`, or a table, the ``excitation`` of a
    :class:`~vivjax._physics.lift.ResponseLift`). The model keeps its own
    ``roughness``, ``turbulence_intensity`` and ``drag_factor`` (those of its record and
    set-up), so records of different roughness share one set of coefficients."""
    own = model.hydrodynamics
    hydrodynamics = eqx.tree_at(
        lambda h: (h.roughness, h.turbulence_intensity, h.drag_factor),
        hydrodynamics,
        (own.roughness, own.turbulence_intensity, own.drag_factor),
    )
    model = eqx.tree_at(lambda m: m.hydrodynamics, model, hydrodynamics)
    if lift_fields:
        names = tuple(lift_fields)
        model = eqx.tree_at(
            lambda m: tuple(getattr(m.lift_model, k) for k in names),
            model,
            tuple(
                v if isinstance(v, eqx.Module) else jnp.reshape(v, ())
                for v in (lift_fields[k] for k in names)
            ),
        )
    return model


def batch_residuals(
    hydrodynamics, batch: RunBatch, lift_fields: dict | None = None
) -> Float[Array, "runs residuals"]:
    """Residuals of every run of a batch with the given ``Hydrodynamics`` (vmapped).

    ``lift_fields`` as :func:`with_coefficients`. Rigid-cylinder batches
    (:class:`RunData`) and flexible-riser batches (:class:`FlexibleRunData`) are told apart
    by their data type (at trace time)."""

    def one(model, data):
        return model_residuals(hydrodynamics, model, data, batch.settings, lift_fields)

    return jax.vmap(one)(batch.models, batch.data)


def model_residuals(
    hydrodynamics, model: Model, data, settings: SolveSettings, lift_fields: dict | None = None
) -> Float[Array, " residuals"]:
    """The residual vector of one run of a batch (``model`` and ``data`` of that run) with
    the given ``Hydrodynamics`` and ``lift_fields`` (:func:`with_coefficients`)."""
    model = with_coefficients(model, hydrodynamics, lift_fields)
    if isinstance(data, FlexibleRunData):
        return flexible_run_residuals(model, data, settings)
    return run_residuals(model, data, settings)


def batch_solve_status(
    hydrodynamics, batch: RunBatch, lift_fields: dict | None = None
) -> tuple[Bool[Array, " runs"], Bool[Array, " runs"]]:
    """:func:`solve_status` of every run of a batch: ``(out_of_steps (runs,), failed
    (runs,))``."""

    def one(model, data):
        model = with_coefficients(model, hydrodynamics, lift_fields)
        return solve_status(model, data.t0, data.ts, batch.settings)

    return jax.vmap(one)(batch.models, batch.data)
