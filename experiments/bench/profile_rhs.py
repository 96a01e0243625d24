"""Where the right-hand side spends its time: each part of vivjax._physics.dynamics.rhs timed
alone inside a compiled loop (inputs change every iteration so XLA cannot hoist them)."""

from __future__ import annotations

import os
import time

import equinox as eqx
import jax
import jax.numpy as jnp
from common import vivjax_model

from vivjax._physics.dynamics import (
    accelerations,
    apply_constraints,
    external_forces,
    internal_forces,
    prescribed_motion,
    rhs,
)
from vivjax._physics.hydrodynamics import segment_flow
from vivjax._physics.node_mass import NodeMass
from vivjax._physics.structure import damping_forces, elastic_forces, pressure_forces
from vivjax._solvers.simulate import initial_state
from vivjax._solvers.statics import solve_statics


def _timed(fn, model, r, v, evals=1000, repeats=3):
    @eqx.filter_jit
    def loop(model, r, v):
        def body(c, t):
            rr, vv = c
            out = fn(model, t, rr, vv)
            s = sum(jnp.sum(x) for x in jax.tree_util.tree_leaves(out))
            return (rr + 1e-12 * s, vv + 1e-12 * s), None

        return jax.lax.scan(body, (r, v), jnp.arange(evals) * 1e-3)[0]

    jax.block_until_ready(loop(model, r, v))
    best = 1e9
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(loop(model, r, v))
        best = min(best, time.perf_counter() - t)
    return best / evals * 1e6


def _mass(r):
    """A node mass of the riser's shape with inputs that change every iteration."""
    t = r[1:] - r[:-1]
    t = t / jnp.linalg.norm(t, axis=-1, keepdims=True)
    b = 1.0 + r[1:, 2] * 1e-6
    return NodeMass(scalar=3.0 + r[:, 0] * 1e-6, coefficient=b, tangent=t)


def profile(n_segments=50):
    cfg, model, settings, r0 = vivjax_model(n_segments=n_segments)
    r = jnp.asarray(solve_statics(model, r0).position)
    v = 0.01 * jnp.ones_like(r)
    y = initial_state(model, r)
    lift = y.lift
    parts = {
        "loop overhead (r + v sum)": lambda m, t, r, v: r + v,
        "prescribed_motion": lambda m, t, r, v: prescribed_motion(m, t),
        "apply_constraints": lambda m, t, r, v: apply_constraints(m, t, r, v),
        "elastic_forces (grad of U)": lambda m, t, r, v: elastic_forces(m, r),
        "damping_forces (grad of R, jvp)": lambda m, t, r, v: damping_forces(m, r, v),
        "pressure_forces": lambda m, t, r, v: pressure_forces(m, r),
        "internal_forces (all)": lambda m, t, r, v: internal_forces(m, r, v),
        "segment_flow": lambda m, t, r, v: segment_flow(m, t, r, v)[0].normal_velocity,
        "external_forces": lambda m, t, r, v: external_forces(m, t, r, v, lift)[:2],
        "node mass solve": lambda m, t, r, v: _mass(r).solve(v),
        "accelerations": lambda m, t, r, v: accelerations(m, t, r, v, lift)[0],
        "rhs (total)": lambda m, t, r, v: (
            rhs(t, eqx.tree_at(lambda s: (s.position, s.velocity), y, (r, v)), m).velocity
        ),
    }
    out = {name: _timed(fn, model, r, v) for name, fn in parts.items()}
    out["load"] = os.getloadavg()[0]
    return out


if __name__ == "__main__":
    import sys

    n = int(sys.argv[1]) if len(sys.argv) > 1 else 50
    for k, val in profile(n).items():
        print(f"{k:36s} {val:8.1f} us")
