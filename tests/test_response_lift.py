"""The response lift model on a spring-mounted rigid cylinder (one segment on elastic
supports, cross-flow only): lock-in, self-limited amplitude near the zero of Ce, and the
Strouhal lift as its small-amplitude limit."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq

from vivjax._io.config import ConfigError
from vivjax._physics.builtin_tables import excitation_table
from vivjax._physics.hydrodynamics import segment_flow
from vivjax._solvers.simulate import initial_state, solve_dynamics

from cases import spring_cylinder
from support import model_from, statics_from, straight

RHO, D, ST, MU, XI, FN = 1000.0, 0.1, 0.2, 10.0, 3.1e-3, 1.0
M_TOTAL = MU * RHO * D**2  # structure + potential added mass, kg/m
M_ADDED = RHO * np.pi * D**2 / 4
K = (2 * np.pi * FN) ** 2 * M_TOTAL
C = 2 * XI * np.sqrt(K * M_TOTAL)
REDUCED_VELOCITY = np.array([3.0, 5.0, 6.0, 7.0, 8.0])
T_END, T_MEASURE = 120.0, 70.0
FREQ_TOL = 0.03  # locked: f within 3 % of f_n (Ca = 1 exactly, so f_n is the in-water one)
AMP_RTOL = 0.01  # A/D against the power balance on the table: the estimator ripple is 0.1 %


def cylinder(model="response", lift=0.3):
    return spring_cylinder(
        RHO,
        D,
        M_TOTAL - M_ADDED,
        0.5,
        (0.0, 0.0, K / 2),
        (0.0, 0.0, C / 2),
        f"""[hydrodynamics]
drag_normal = 0.0
added_mass_normal = 1.0
lift = {lift}
strouhal = {ST}
[hydrodynamics.lift_model]
model = "{model}"
phases = "correlated"
seed = 1
""",
    )


@pytest.fixture(scope="module")
def sweep():
    text = cylinder()
    _, model, _ = model_from(text)
    fixed = model.boundary.fixed.at[:, :2].set(True)  # cross-flow only, a 1-DOF rig
    model = eqx.tree_at(lambda m: m.boundary.fixed, model, fixed)
    y0 = initial_state(model, straight(text))
    ts = jnp.linspace(T_MEASURE, T_END, 2001)

    def run(speed):
        m = eqx.tree_at(lambda m: m.environment.current.speeds, model, jnp.full((1,), speed))
        sol = solve_dynamics(
            m, y0, 0.0, T_END, ts, rtol=1e-6, atol=1e-9, max_steps=100_000, throw=False
        )
        return sol.ys.position[:, 0, 2] + 10.0

    z = np.asarray(eqx.filter_jit(jax.vmap(run))(jnp.asarray(REDUCED_VELOCITY * FN * D)))
    return np.asarray(ts), z


def response(ts, z):
    amp = np.sqrt(2) * np.std(z) / D
    crossings = np.flatnonzero(np.diff(np.sign(z - z.mean())) > 0)
    return amp, (len(crossings) - 1) / (ts[crossings[-1]] - ts[crossings[0]])


def balanced_amplitude(ur):
    """A/D where the excitation balances the structural damping over a cycle at f = f_n:
    Ce(A/D, 1/U_r) q pi A = pi c omega A^2, i.e. Ce = k A/D with
    k = c omega D / (0.5 rho D U^2) per unit length."""
    table = excitation_table("synthetic")
    f_hat = 1.0 / ur
    k = C * 2 * np.pi * FN * D / (0.5 * RHO * D * (ur * FN * D) ** 2)

    def g(a):
        ce = float(table(0.0, amplitude_ratio=a, frequency_ratio=f_hat))
        return ce - k * a

    return brentq(g, 0.05, 1.4)


def test_lock_in_and_self_limited_amplitude(sweep):
    ts, z = sweep
    amps, freqs = np.transpose([response(ts, zi) for zi in z])
    print("U_r", REDUCED_VELOCITY, "A/D", np.round(amps, 3), "f/fn", np.round(freqs / FN, 3))
    locked = REDUCED_VELOCITY >= 5.0
    # lock-in: the response follows the natural frequency, not St U / D
    assert np.all(np.abs(freqs[locked] / FN - 1) < FREQ_TOL)
    # outside (U_r = 3, f D / U = 0.33 where Ce < 0): forced at the Strouhal frequency
    assert freqs[0] == pytest.approx(ST * REDUCED_VELOCITY[0] * FN, rel=FREQ_TOL)
    assert amps[0] < 0.05
    # self-limited near the zero of Ce: the balance Ce = k A/D lies within
    # |k A / (dCe/dA)| < 0.05 of the zero at these low damping ratios
    for ur, amp in zip(REDUCED_VELOCITY[locked], amps[locked], strict=True):
        expected = balanced_amplitude(ur)
        print(f"U_r {ur}: A/D {amp:.3f}, power balance on the table {expected:.3f}")
        assert amp == pytest.approx(expected, rel=AMP_RTOL)


def test_small_amplitude_limit_is_the_strouhal_lift():
    """At A/D = 0 (the initial state) the force equals StrouhalLift's on the same flow."""
    _, resp, _ = model_from(cylinder("response", lift=0.7))
    _, stro, _ = model_from(cylinder("strouhal", lift=0.7))
    r = straight(cylinder())
    v = jnp.zeros_like(r).at[:, 2].set(0.03).at[:, 0].set(0.01)
    flow, _ = segment_flow(resp, 0.0, r, v)
    f_resp = resp.lift_model.force(resp.lift_model.initial_state(1), flow)
    f_stro = stro.lift_model.force(stro.lift_model.initial_state(1), flow)
    assert float(jnp.max(jnp.abs(f_stro))) > 1e-3
    np.testing.assert_allclose(f_resp, f_stro, rtol=0, atol=1e-10)


def test_response_axes_only_with_the_response_model(tmp_path):
    table = excitation_table("synthetic")
    path = tmp_path / "cd.csv"
    from vivjax import save_table_csv

    cd = type(table)(table.axes, table.grids, 1.0 + 0.0 * table.values, "x", "drag_normal")
    save_table_csv(path, cd)
    text = cylinder().replace("drag_normal = 0.0", f'drag_normal = "{path}"')
    _, model, _ = model_from(text)
    assert model.hydrodynamics.drag_normal.axes == table.axes
    with pytest.raises(ConfigError, match="supplied .* by the lift model 'response'"):
        model_from(text.replace('model = "response"', 'model = "strouhal"'))


@pytest.mark.slow
def test_a_ca_table_on_the_response_axes_is_read_at_rest_by_statics_and_modes(tmp_path):
    """Statics and the modes run with the lift off; a Ca(A/D, f_hat) table is then read at
    A/D = 0, f_hat = St. Ca = 0.5 + 2 f_hat (PCHIP reproduces a linear table exactly) is
    0.9 at St = 0.2, so the riser has the equilibrium and the wet modes of CM = 0.9."""
    from vivjax import save_table_csv, solve_modes

    from cases import forced_riser

    grid = excitation_table("synthetic")
    f_hat = grid.grids[2][None, None, :]
    ca = type(grid)(
        grid.axes, grid.grids, (0.5 + 2.0 * f_hat) + 0.0 * grid.values, "x", "added_mass_normal"
    )
    path = tmp_path / "ca.csv"
    save_table_csv(path, ca)
    const = forced_riser() + '\nstrouhal = 0.2\n[hydrodynamics.lift_model]\nmodel = "response"\n'
    table = const.replace("added_mass_normal = 0.9", f'added_mass_normal = "{path}"')
    out = {}
    for name, text in (("constant", const), ("table", table)):
        _, model, _ = model_from(text)
        r = statics_from(text).solution.position
        out[name] = r, np.asarray(solve_modes(model, r, count=4).frequency)
    np.testing.assert_allclose(out["table"][0], out["constant"][0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(out["table"][1], out["constant"][1], rtol=1e-10)
