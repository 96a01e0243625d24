"""Two-point stencils along the riser (node to segment and back) as reduce-window sums.

Nodes 0..N carry positions and velocities; segments 0..N-1 lie between nodes j and j + 1.
Three stencils connect them:

    differences(x)_j = x_{j+1} - x_j,   midpoints(x)_j = (x_j + x_{j+1}) / 2,
    to_nodes(y)_i    = (y_{i-1} + y_i) / 2    (y_{-1} = y_N = 0),
    node_differences(y)_i = y_i - y_{i-1}     (y_{-1} = y_N = 0; minus the transpose of
                                               ``differences``: node forces of segment pulls).

Each is one ``lax.reduce_window`` sum over windows of two (the differences with the signs
s_j = (-1)^j folded in: x_{j+1} - x_j = -s_j (s_j x_j + s_{j+1} x_{j+1}), exact in floating
point). Written with slices and concatenations instead, XLA's CPU fusion would inline the
whole per-segment computation that produces ``y`` into every node-level consumer and
evaluate it once per node, neighbour and component; a reduce window is not fused with
its operand, so per-segment work is done once. The same holds for the transposes in
reverse mode (JAX transposes a reduce-window sum into another one). Values are
bitwise those of the slice forms.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float


def _pair_sum(x: Array, padding) -> Array:
    """x_j + x_{j+1} along axis 0 (with ``padding`` rows of zeros on axis 0)."""
    nd = x.ndim
    return jax.lax.reduce_window(
        x,
        np.zeros((), x.dtype),
        jax.lax.add,
        (2,) + (1,) * (nd - 1),
        (1,) * nd,
        [padding] + [(0, 0)] * (nd - 1),
    )


def _signs(n: int, ndim: int, dtype) -> Array:
    s = np.where(np.arange(n) % 2 == 0, 1.0, -1.0).reshape((n,) + (1,) * (ndim - 1))
    return jnp.asarray(s, dtype=dtype)


def differences(x: Float[Array, "nodes ..."]) -> Float[Array, "segments ..."]:
    """x_{j+1} - x_j along axis 0."""
    s = _signs(x.shape[0], x.ndim, x.dtype)
    return -s[:-1] * _pair_sum(s * x, (0, 0))


def midpoints(x: Float[Array, "nodes ..."]) -> Float[Array, "segments ..."]:
    """(x_j + x_{j+1}) / 2 along axis 0."""
    return 0.5 * _pair_sum(x, (0, 0))


def to_nodes(per_segment: Float[Array, "segments ..."]) -> Float[Array, "nodes ..."]:
    """Half of each segment's value onto each of its two end nodes."""
    return _pair_sum(0.5 * per_segment, (1, 1))


def node_differences(per_segment: Float[Array, "segments ..."]) -> Float[Array, "nodes ..."]:
    """y_i - y_{i-1} onto the nodes (zero beyond the ends): node i is pulled by +y_i from the
    segment above it and by -y_{i-1} from the one below."""
    n = per_segment.shape[0]
    s = _signs(n + 1, per_segment.ndim, per_segment.dtype)
    return s * _pair_sum(s[:-1] * per_segment, (1, 1))
