"""Statics of a tension-only chain without bending stiffness lying partly on the seabed,
against Irvine's elastic catenary with a grounded, frictionless part
(docs/references.md#seabed-catenary)."""

import numpy as np
import pytest

from vivjax._solvers.statics import solve_statics

from cases import (
    CHAIN_DEPTH,
    CHAIN_DIAMETER,
    CHAIN_EA,
    CHAIN_LENGTH,
    CHAIN_MASS,
    CHAIN_SPAN,
    mooring_chain,
)
from support import model_from, seabed_catenary_shape, seabed_catenary_solution, statics_from

# the lumped-mass chain's error against the continuous catenary is second order in the
# segment length: 1.1e-3 in H at 30 segments, so (30 / 110)^2 x 1.1e-3 = 8e-5 at 110
CHAIN_TOL = 1e-4  # H and top tension at 110 segments
CHAIN_POSITION_TOL = 1e-5  # of the length at 110 segments: 8.4e-5 at 30, x (30 / 110)^2
CHAIN_TOL_30 = 2e-3  # at 30 segments
MAX_ITERATIONS = 10  # Newton from the discrete elastic catenary (3 when measured)


@pytest.fixture(scope="module")
def closed_form():
    w = (CHAIN_MASS - 1025.0 * np.pi / 4 * CHAIN_DIAMETER**2) * 9.81
    h, grounded = seabed_catenary_solution(
        CHAIN_SPAN, CHAIN_DEPTH, CHAIN_LENGTH, w, CHAIN_EA, guess=(800.0, 10.0)
    )
    return w, h, grounded


@pytest.fixture(scope="module")
def chains():
    return {n: statics_from(mooring_chain(n)) for n in (30, 110)}


def errors(out, closed_form):
    w, h, grounded = closed_form
    top = out.results["reaction_top"]
    t_ref = np.hypot(h, w * (CHAIN_LENGTH - grounded))
    x, z = seabed_catenary_shape(out.arc["nodes"], h, grounded, w, CHAIN_EA)
    r = out.results["position"]
    position = np.max(np.hypot(r[:, 0] - x, r[:, 2] - (z - CHAIN_DEPTH))) / CHAIN_LENGTH
    return abs(top[0]) / h - 1, np.linalg.norm(top) / t_ref - 1, position


def test_chain_of_110_segments_is_the_elastic_catenary(chains, closed_form):
    out = chains[110]
    sol = out.solution
    print(f"residual {sol.residual:.3g}, {sol.iterations} iterations")
    assert sol.load_steps == 1 and sol.iterations <= MAX_ITERATIONS
    assert sol.residual <= 1e-8
    err_h, err_top, err_pos = errors(out, closed_form)
    print(f"H {err_h:.3g}, top tension {err_top:.3g}, positions {err_pos:.3g} of the length")
    assert abs(err_h) < CHAIN_TOL
    assert abs(err_top) < CHAIN_TOL
    assert err_pos < CHAIN_POSITION_TOL
    # every suspended segment is taut, and the chain leaves the seabed where the closed
    # form says, to a segment
    assert np.all(out.results["effective_tension"] > 0)
    _, _, grounded = closed_form
    z = out.results["position"][:, 2]
    touching = out.arc["nodes"][z < -CHAIN_DEPTH]
    assert touching.max() == pytest.approx(grounded, abs=CHAIN_LENGTH / 110)


def test_chain_converges_with_the_segments(chains, closed_form):
    err30 = errors(chains[30], closed_form)
    err110 = errors(chains[110], closed_form)
    print("30 segments:", err30, "110 segments:", err110)
    assert max(abs(e) for e in err30) < CHAIN_TOL_30
    h30, h110 = (abs(chains[n].results["reaction_top"][0]) for n in (30, 110))
    assert h30 == pytest.approx(h110, rel=CHAIN_TOL_30)
    # second order: (110 / 30)^2 = 13
    assert abs(err30[0]) > 8 * abs(err110[0])


def test_chain_from_a_slack_start(chains):
    """From the straight chord every segment is slack (the chord is shorter than the
    chain): the Jacobian's stand-in for slack segments keeps Newton's method on course to
    the same equilibrium."""
    _, model, _ = model_from(mooring_chain(30))
    r = np.asarray(chains[30].solution.position)
    straight = np.linspace(r[0], r[-1], r.shape[0])
    sol = solve_statics(model, straight, use_catenary_guess=False)
    print(f"residual {sol.residual:.3g}, {sol.iterations} iterations")
    assert sol.load_steps == 1
    np.testing.assert_allclose(sol.position, r, rtol=0, atol=1e-9 * CHAIN_LENGTH)
