"""The node mass matrices in structured form, with a closed-form solve.

Node i carries half of each adjacent segment's structure, contents and added mass. The
added mass of segment s is ma_s (I - t_s t_s^T) (normal added mass,
:mod:`vivjax._physics.hydrodynamics`), so with b_s = ma_s / 2 and the tangents
t1 = t_{i-1}, t2 = t_i of the segments left and right of the node (b = 0, t = 0 where
there is none):

    M_i = a_i I - b1 t1 t1^T - b2 t2 t2^T,     a_i = m_i + b1 + b2,

a scaled identity minus a rank-two update, M = a I - U C U^T with U = [t1 t2] and
C = diag(b1, b2). Woodbury's identity in the form that stays valid for b = 0,

    M^-1 f = (f + U S C U^T f) / a,      S = (a I_2 - C G)^-1,   G = U^T U,

needs two dot products and a 2 x 2 solve per node instead of assembling (nodes, 3, 3)
matrices and solving them (Cramer's rule): a few element-wise operations on (nodes,)
arrays, which vectorise over a batch and have a short reverse pass. det(a I - C G) >=
a m_i > 0 for unit tangents, so the solve is defined wherever the node has mass.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float


def _left(x):
    """Per-segment x onto the nodes as the segment LEFT of each node (zero at node 0)."""
    return jnp.concatenate([jnp.zeros_like(x[:1]), x])


def _right(x):
    """Per-segment x onto the nodes as the segment RIGHT of each node (zero at node N)."""
    return jnp.concatenate([x, jnp.zeros_like(x[:1])])


def _dot(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _sides(b, t):
    """Coefficient and tangent of the segments left (1) and right (2) of each node."""
    return _left(b), _left(t), _right(b), _right(t)


def _woodbury(a, b, t, f):
    """M^-1 f by the module docstring's formula (x = (f + q1 t1 + q2 t2) / a)."""
    b1, t1, b2, t2 = _sides(b, t)
    g11, g22, c = _dot(t1, t1), _dot(t2, t2), _dot(t1, t2)
    p1, p2 = b1 * _dot(t1, f), b2 * _dot(t2, f)
    d1, d2 = a - b1 * g11, a - b2 * g22
    det = d1 * d2 - b1 * b2 * c * c
    q1 = (d2 * p1 + b1 * c * p2) / det
    q2 = (b2 * c * p1 + d1 * p2) / det
    return (f + q1[:, None] * t1 + q2[:, None] * t2) / a[:, None]


def _matvec(a, b, t, x):
    """M x (module docstring)."""
    b1, t1, b2, t2 = _sides(b, t)
    return a[:, None] * x - (b1 * _dot(t1, x))[:, None] * t1 - (b2 * _dot(t2, x))[:, None] * t2


@jax.custom_jvp
def _solve(a, b, t, f):
    """x = M^-1 f by the Woodbury formula; see :meth:`NodeMass.solve` for its derivative."""
    return _woodbury(a, b, t, f)


@_solve.defjvp
def _solve_jvp(primals, tangents):
    a, b, t, f = primals
    da, db, dt, df = tangents
    x = _woodbury(a, b, t, f)
    dmx = jax.jvp(lambda a_, b_, t_: _matvec(a_, b_, t_, x), (a, b, t), (da, db, dt))[1]
    dx = jax.lax.custom_linear_solve(
        lambda y: _matvec(a, b, t, y), df - dmx, lambda _, g: _woodbury(a, b, t, g), symmetric=True
    )
    return x, dx


class NodeMass(eqx.Module):
    """M_i = a_i I - b_{i-1} t_{i-1} t_{i-1}^T - b_i t_i t_i^T (kg), see the module
    docstring. ``scalar`` a (nodes,), ``coefficient`` b (segments,), ``tangent`` t
    (segments, 3)."""

    scalar: Float[Array, " nodes"]
    coefficient: Float[Array, " segments"]
    tangent: Float[Array, "segments 3"]

    def solve(self, f: Float[Array, "nodes 3"]) -> Float[Array, "nodes 3"]:
        """M^-1 f per node (Woodbury, see the module docstring).

        Derivative by the implicit function theorem, dx = M^-1 (df - dM x), with the
        solve of the tangent through ``jax.lax.custom_linear_solve`` (M symmetric):
        reverse mode transposes it as one more Woodbury solve of the cotangent instead of
        transposing every operation of the formula. The value itself is the plain formula,
        which XLA fuses with its neighbours. On the table gradient of docs/benchmarks.md,
        paired runs in one process, this takes 0.88 x (50 segments, 5 s) and 0.87 x
        (100 segments, 30 s) the gradient time of a tangent that applies the formula to
        df - dM x; with ``custom_linear_solve`` on the value as well the forward run is
        5% slower at 100 segments."""
        return _solve(self.scalar, self.coefficient, self.tangent, f)

    def matvec(self, x: Float[Array, "nodes 3"]) -> Float[Array, "nodes 3"]:
        """M x per node."""
        return _matvec(self.scalar, self.coefficient, self.tangent, x)

    def dense(self) -> Float[Array, "nodes 3 3"]:
        """The matrices themselves (nodes, 3, 3)."""
        b1, t1, b2, t2 = _sides(self.coefficient, self.tangent)
        outer = (
            b1[:, None, None] * t1[:, :, None] * t1[:, None, :]
            + b2[:, None, None] * t2[:, :, None] * t2[:, None, :]
        )
        return self.scalar[:, None, None] * jnp.eye(3) - outer
