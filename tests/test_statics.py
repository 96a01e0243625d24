"""Statics against closed forms: Irvine's elastic catenary and the Bisshopp-Drucker elastica."""

import numpy as np
import pytest
from scipy.optimize import fsolve

from cases import cantilever, catenary
from support import statics_from

# docs/references.md#irvine-catenary, MoorPy case 4
X_F, Z_F, L, EA, W = 89.9, 59.2, 130.0, 7.51e8, 881.05
H_REF, V_TOP_REF = 31373.229, 87886.159
CATENARY_TOL = 2e-3  # the required accuracy at N = 50
ELASTICA_TOL = 1e-2


def irvine(s, h, va):
    """Irvine (1981) elastic catenary, anchor at the origin: x(s), z(s), T(s)."""
    x = h / W * (np.arcsinh((va + W * s) / h) - np.arcsinh(va / h)) + h * s / EA
    z = (
        h / W * (np.sqrt(1 + ((va + W * s) / h) ** 2) - np.sqrt(1 + (va / h) ** 2))
        + (va * s + W * s**2 / 2) / EA
    )
    return x, z, np.hypot(h, va + W * s)


@pytest.fixture(scope="module")
def irvine_solution():
    def eqs(p):
        x, z, _ = irvine(L, *p)
        return [x - X_F, z - Z_F]

    h, va = fsolve(eqs, [3e4, -2e4], xtol=1e-14)
    # the closed form reproduces the published reference before we use it
    assert h == pytest.approx(H_REF, rel=1e-6)  # MoorPy solves to about 1e-7
    assert va + W * L == pytest.approx(V_TOP_REF, rel=1e-6)  # MoorPy solves to about 1e-7
    return h, va


def catenary_errors(n, h, va):
    out = statics_from(catenary(n))
    r = out.results["position"]
    s = out.arc["nodes"]
    x, z, _ = irvine(s, h, va)
    pos_err = np.max(np.hypot(r[:, 0] - x, r[:, 2] - (z - 100.0))) / L
    _, _, t_mid = irvine(out.arc["segments"], h, va)
    ten_err = np.max(np.abs(out.results["effective_tension"] / t_mid - 1))
    top = out.results["reaction_top"]
    return pos_err, ten_err, top


def test_elastic_catenary_n50(irvine_solution):
    pos_err, ten_err, top = catenary_errors(50, *irvine_solution)
    assert pos_err < CATENARY_TOL
    assert ten_err < CATENARY_TOL
    # the top support holds the cable: force on the cable points back along -x and up
    assert abs(top[0]) == pytest.approx(H_REF, rel=CATENARY_TOL)
    assert top[2] == pytest.approx(V_TOP_REF, rel=CATENARY_TOL)


@pytest.mark.slow
def test_elastic_catenary_converges(irvine_solution):
    errs = [catenary_errors(n, *irvine_solution)[:2] for n in (10, 20, 40)]
    pos = [e[0] for e in errs]
    ten = [e[1] for e in errs]
    assert pos[0] > pos[1] > pos[2]
    assert ten[0] > ten[1] > ten[2]
    # second order in the segment length: halving it cuts the error by about 4
    assert pos[1] / pos[2] > 3.0


# Bisshopp and Drucker (1945), docs/references.md#bisshopp-drucker-elastica:
# alpha -> (tip drop / L, (L - tip x) / L, angle)
ELASTICA = {1.0: (0.30172, 0.05643), 2.0: (0.49346, 0.16064), 5.0: (0.71379, 0.38763)}


@pytest.mark.slow
@pytest.mark.parametrize("alpha", sorted(ELASTICA))
def test_large_deflection_cantilever(alpha):
    length = 3.0
    out = statics_from(cantilever(alpha, length=length))
    tip = out.results["position"][-1]
    drop, retreat = ELASTICA[alpha]
    assert (-10.0 - tip[2]) / length == pytest.approx(drop, rel=ELASTICA_TOL)
    assert (length - tip[0]) / length == pytest.approx(retreat, rel=ELASTICA_TOL)
    # equilibrium of the whole beam: the clamp carries the tip load and its moment
    react = out.results["reaction_bottom"]
    p = alpha * 500.0 / length**2
    assert react[2] == pytest.approx(p, rel=1e-6)
    assert abs(react[0]) < 1e-6 * p
