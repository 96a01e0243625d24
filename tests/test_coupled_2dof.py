"""A spring-mounted rigid cylinder free cross-flow and in-line (one segment on elastic
supports), the in-line natural frequency twice the cross-flow one: cross-flow VIV from the
response lift model, in-line VIV from ``[hydrodynamics.inline]``. The drag fluctuates at
twice the cross-flow frequency (the Strouhal lift's fluctuating drag, CD' sin(2 phi), and
the drag of the relative velocity, whose magnitude varies with v_CF^2), so the in-line
motion is at twice the cross-flow frequency: the dual-resonance response of free 2-DOF
cylinders at f_n,IL = 2 f_n,CF (Dahl, Hover, Triantafyllou & Oakley, J. Fluid Mech. 2010)."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._solvers.simulate import initial_state, solve_dynamics

from cases import spring_cylinder
from support import model_from, straight

RHO, D, ST, MU, XI, CD = 1000.0, 0.1, 0.2, 2.5, 0.01, 1.2
FN_CF, FN_IL = 1.0, 2.0  # Hz
M_TOTAL = MU * RHO * D**2  # structure + potential added mass (CM = 1), kg/m
M_ADDED = RHO * np.pi * D**2 / 4
K_CF, K_IL = ((2 * np.pi * f) ** 2 * M_TOTAL for f in (FN_CF, FN_IL))
C_CF, C_IL = (2 * XI * np.sqrt(k * M_TOTAL) for k in (K_CF, K_IL))
U = 5.5 * FN_CF * D  # cross-flow reduced velocity 5.5, in-line U / (f_n,IL D) = 2.75
T_END, T_MEASURE = 60.0, 30.0
FREQ_RTOL = 0.03


def cylinder() -> str:
    """The cylinder along y in a current along x: in-line is x, cross-flow z."""
    return spring_cylinder(
        RHO,
        D,
        M_TOTAL - M_ADDED,
        U,
        (K_IL / 2, 0.0, K_CF / 2),
        (C_IL / 2, 0.0, C_CF / 2),
        f"""[hydrodynamics]
drag_normal = {CD}
added_mass_normal = 1.0
strouhal = {ST}
lift = 0.3
fluctuating_drag = 0.1
[hydrodynamics.lift_model]
model = "response"
phases = "correlated"
[hydrodynamics.inline]
model = "response"
""",
    )


def peak_frequency(t, x):
    """Frequency of the largest peak of the Hann-windowed, 16 times zero-padded spectrum
    of x (mean removed), refined by a parabola through the peak's three bins (log power)."""
    x = (x - x.mean()) * np.hanning(x.size)
    n = 16 * x.size
    p = np.abs(np.fft.rfft(x, n)) ** 2
    f = np.fft.rfftfreq(n, t[1] - t[0])
    k = int(np.argmax(p[1:])) + 1
    a, b, c = np.log(p[k - 1 : k + 2])
    return f[k] + 0.5 * (a - c) / (a - 2 * b + c) * (f[1] - f[0])


@pytest.mark.slow
def test_inline_response_is_at_twice_the_cross_flow_frequency():
    text = cylinder()
    _, model, _ = model_from(text)
    fixed = model.boundary.fixed.at[:, 1].set(True)  # free in x (in-line) and z (cross-flow)
    model = eqx.tree_at(lambda m: m.boundary.fixed, model, fixed)
    y0 = initial_state(model, straight(text))
    ts = jnp.linspace(T_MEASURE, T_END, int((T_END - T_MEASURE) * 50) + 1)
    sol = eqx.filter_jit(solve_dynamics)(
        model, y0, 0.0, T_END, ts, rtol=1e-7, atol=1e-10, max_steps=400_000
    )
    t = np.asarray(ts)
    x = np.asarray(sol.ys.position[:, 0, 0])
    z = np.asarray(sol.ys.position[:, 0, 2])
    f_cf, f_il = peak_frequency(t, z), peak_frequency(t, x)
    a_cf = np.sqrt(2) * np.std(z) / D
    a_il = np.sqrt(2) * np.std(x - x.mean()) / D
    print(f"cross-flow f {f_cf:.4f} Hz A/D {a_cf:.4f}; in-line f {f_il:.4f} Hz A/D {a_il:.4f}")
    assert a_cf > 0.1  # locked in cross-flow
    assert f_il == pytest.approx(2 * f_cf, rel=FREQ_RTOL)
