"""Interpolation kernels of the coefficient tables, differentiable in values and query.

Every axis is interpolated with a monotone piecewise-cubic Hermite interpolant (PCHIP,
Fritsch and Carlson, SIAM J. Numer. Anal. 17, 1980; docs/references.md#pchip-interpolation)
with zero end slopes, one axis after the other (a tensor product): reynolds first, in
log10(Re), then each further axis in the table's order, in its linear coordinate (k/D,
turbulence intensity, A/D, f D / U, degrees). Queries beyond a grid end are clamped.
Imports nothing from vivjax.
"""

from __future__ import annotations

import interpax
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

# --------------------------------------------------------------------------------------
# Interpolation kernels
# --------------------------------------------------------------------------------------


def _cell(grid: Float[Array, " points"], xq: Float[Array, " queries"]) -> tuple[Array, Array]:
    """Cell index i (grid[i] <= xq <= grid[i + 1]) and local coordinate t in [0, 1].

    `xq` must already lie within the grid. `grid` is short, so compare-all search is
    both the fastest and the simplest to compile.
    """
    i = jnp.searchsorted(grid, xq, side="right", method="compare_all") - 1
    i = jnp.clip(i, 0, grid.shape[0] - 2)
    x0 = grid[i]
    return i, (xq - x0) / (grid[i + 1] - x0)


def _expand(t: Array, ndim: int) -> Array:
    return t.reshape(t.shape + (1,) * (ndim - 1))


def _hermite(
    grid: Float[Array, " points"], xq: Float[Array, "*queries"], values: Float[Array, "points ..."]
) -> Float[Array, "*queries ..."]:
    """PCHIP along axis 0 of `values` at `xq`, which must lie within `grid` (at least two
    points, strictly increasing, in the coordinate of interpolation).

    Slopes come from `interpax.approx_df(..., method="monotonic-0")`: Fritsch-Carlson
    harmonic-mean slopes, zero where the data turn, and zero at both ends, so the clamped
    function is C1 across the ends too. The cubic Hermite evaluation is written out here
    (it compiles in about half the time of `interpax.interp1d`). `xq` may be a scalar
    (one query, result of shape `values.shape[1:]`) or a vector (shape `xq.shape +
    values.shape[1:]`).
    """
    # interpax mixes in Python and integer constants; scope the promotion rule to this
    # call instead of relying on (or changing) the global setting.
    with jax.numpy_dtype_promotion("standard"):
        slopes = interpax.approx_df(grid, values, method="monotonic-0", axis=0)
    i, t = _cell(grid, xq)
    h = _expand(grid[i + 1] - grid[i], values.ndim)
    t = _expand(t, values.ndim)
    t2 = t * t
    t3 = t2 * t
    return (
        (2 * t3 - 3 * t2 + 1) * values[i]
        + (t3 - 2 * t2 + t) * h * slopes[i]
        + (3 * t2 - 2 * t3) * values[i + 1]
        + (t3 - t2) * h * slopes[i + 1]
    )


def _interp_log_pchip(
    xq: Float[Array, " queries"], grid: Float[Array, " points"], values: Float[Array, "points ..."]
) -> Float[Array, "queries ..."]:
    """PCHIP in log10(x) along axis 0 of `values`, clamped to the grid ends.

    Clamping happens in x before the logarithm, so x <= 0 (a segment at rest) is safe,
    with zero gradient. A one-point grid is constant.
    """
    if grid.shape[0] == 1:
        return jnp.broadcast_to(values[0], xq.shape + values.shape[1:])
    logq = jnp.log10(jnp.clip(xq, grid[0], grid[-1]))
    return _hermite(jnp.log10(grid), logq, values)


def _interp_pchip_axes(
    grids: tuple[Float[Array, " points"], ...],
    block: Float[Array, ...],
    *queries: Float[Array, ""],
) -> Float[Array, ""]:
    """PCHIP of one query point over the leading axes of `block`, one axis after the
    other in linear coordinates, clamped; a one-point axis is constant along it."""
    for grid, q in zip(grids, queries, strict=True):
        if grid.shape[0] == 1:
            block = block[0]
            continue
        block = _hermite(grid, jnp.clip(q, grid[0], grid[-1]), block)
    return block


@jax.jit
def _evaluate(
    grids: tuple[Float[Array, " points"], ...],
    values: Float[Array, ...],
    reynolds: Float[Array, " queries"],
    queries: tuple[Float[Array, " queries"], ...],
) -> Float[Array, " queries"]:
    # Re first, on the fixed values, so the Re slopes never depend on the query and the
    # result is C1 in Re whatever the other coordinates are; then each further axis on
    # the block already interpolated, per query. (jit only speeds up eager calls; inside
    # a caller's jit it is inlined.)
    out = _interp_log_pchip(reynolds, grids[0], values)
    if queries:
        out = jax.vmap(lambda block, *q: _interp_pchip_axes(grids[1:], block, *q))(out, *queries)
    return out
