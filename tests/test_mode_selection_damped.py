"""Mode selection of the mode-tuned response lift model (``lift_model.components =
"modes"``) with structural damping (``riser.damping.modal``) and Morison drag (CD > 0) on
the tensioned string of tests/test_mode_selection.py: mode 2 locks and its peak A/D is that
of an independent power balance over a cycle of the mode's harmonic motion, with the
excitation, the modal damping and the drag of the relative velocity in it."""

import jax
import numpy as np
import pytest
from scipy.optimize import brentq
from test_mode_selection import (
    F_HAT,
    M_ADDED,
    RHO,
    D,
    L,
    M,
    N,
    mode_shapes,
    string,
    string_frequency,
    uniform,
)

from vivjax._solvers.modes import with_lift_modes, with_structural_damping
from vivjax._solvers.simulate import initial_state, solve_dynamics

from support import model_from, straight

CD, ZETA = 0.5, 0.02
T_END, T_MEASURE = 60.0, 35.0
VARIANCE_SHARE = 0.9
AMP_RTOL = 0.05
BLEND = 0.05  # a_b of the blend weight w = exp(-(a / a_b)^2)


def damped_string(speed) -> str:
    text = string(uniform(speed), "random")
    text = text.replace("drag_normal = 0.0", f"drag_normal = {CD}")
    return text.replace(
        "bending_stiffness = 1.0\n", f"bending_stiffness = 1.0\ndamping = {{modal = {ZETA}}}\n"
    )


def cycle_mean(fn, samples=4096):
    """Mean of fn(cos(theta)) over a cycle (the trapezoidal rule, exact to round-off for
    a smooth periodic integrand)."""
    theta = 2 * np.pi * np.arange(samples) / samples
    return np.mean(fn(np.cos(theta)))


def damped_balance_amplitude(excitation, f_hat, speed, omega, zeta=ZETA, cd=CD):
    """Peak A/D of mode 2 of the string where the cycle-mean power of its harmonic motion
    y = A phi sin(omega t) vanishes (NumPy; l = L / N the segment length):

    - excitation, at the segment midpoints (phi_j the mean of the end nodes' sine, a_j =
      A |phi_j| / D, V_j = omega A |phi_j|): sum_j l (1 - w_j) (1/4) rho D U^2 Ce(a_j,
      f_hat) V_j, w_j = exp(-(a_j / a_b)^2) (the force q_f Ce v / V in phase with the
      velocity, q_f = rho D U^2 / 2);
    - modal damping, the force -2 zeta omega M* y_dot of the mode on the node masses
      m_i = (M + M_a) l: zeta omega^3 A^2 sum_i m_i phi_i^2 (phi_i the sine at node i);
    - drag of the relative velocity (U, -v_j), v_j = V_j cos(theta): its cross-flow part
      -(1/2) rho CD D |u_r| v_j, mean power (1/2) rho CD D l <sqrt(U^2 + v_j^2) v_j^2>
      over the cycle (exact quadrature; for V_j << U it is rho CD D U V_j^2 / 4 per
      length, the linearised drag damping). The in-line motion the drag drives is left
      out (its velocity is at twice the frequency and small: A_IL / A_CF about 0.1)."""
    seg = L / N
    node = mode_shapes(2)[1]
    phi = np.abs(0.5 * (node[1:] + node[:-1]))
    modal_mass = np.sum((M + M_ADDED) * seg * node**2)

    def power(a_peak):
        a = a_peak * phi
        v = omega * a * D
        ce = np.asarray(excitation(0.0 * a, amplitude_ratio=a, frequency_ratio=f_hat + 0.0 * a))
        q_f = 0.5 * RHO * D * speed**2
        excite = np.sum(seg * (1 - np.exp(-((a / BLEND) ** 2))) * 0.5 * q_f * ce * v)

        def drag_power(vj):
            return cycle_mean(lambda c: np.sqrt(speed**2 + (vj * c) ** 2) * (vj * c) ** 2)

        drag = sum(0.5 * RHO * cd * D * seg * drag_power(vj) for vj in v)
        damping = zeta * omega**3 * (a_peak * D) ** 2 * modal_mass
        return excite - drag - damping

    return brentq(power, 0.05, 1.4)


def test_balance_without_damping_is_the_undamped_one():
    """The balance with CD = 0 and zeta = 0 is test_mode_selection's (the excitation
    alone), and each damping lowers the amplitude."""
    from test_mode_selection import power_balance_amplitude

    f2 = string_frequency(2)
    speed = f2 * D / F_HAT
    _, model, _ = model_from(damped_string(speed))
    exc, omega = model.lift_model.excitation, 2 * np.pi * f2
    bare = damped_balance_amplitude(exc, F_HAT, speed, omega, zeta=0.0, cd=0.0)
    assert bare == pytest.approx(power_balance_amplitude(exc, F_HAT), rel=1e-9)
    damped = damped_balance_amplitude(exc, F_HAT, speed, omega)
    assert damped < damped_balance_amplitude(exc, F_HAT, speed, omega, zeta=0.0) < bare
    assert damped < damped_balance_amplitude(exc, F_HAT, speed, omega, cd=0.0) < bare


@pytest.mark.slow
def test_locked_mode_with_damping_and_drag_at_its_power_balance():
    """Mode 2 at f_hat = 0.18 with modal damping 2 % and CD = 0.5 (the balance 30 % below
    the undamped one): it holds the cross-flow variance, its peak A/D is the balance's."""
    speed = string_frequency(2) * D / F_HAT
    text = damped_string(speed)
    _, model, _ = model_from(text)
    r0 = straight(text)
    model = with_lift_modes(with_structural_damping(model, r0), r0)
    ts = np.linspace(T_MEASURE, T_END, int(round((T_END - T_MEASURE) * 20)) + 1)
    sol = jax.jit(
        lambda y: solve_dynamics(model, y, 0.0, T_END, ts, max_steps=100_000, throw=False)
    )(initial_state(model, r0))
    f2 = float(model.lift_model.frequencies[1])
    expected = damped_balance_amplitude(
        model.lift_model.excitation, f2 * D / speed, speed, 2 * np.pi * f2
    )
    shapes = mode_shapes()
    y = np.asarray(sol.ys.position[:, :, 1])
    y = y - y.mean(axis=0)
    modal = y @ shapes.T / np.sum(shapes**2, axis=1)
    share = modal.var(axis=0) * np.sum(shapes**2, axis=1) / np.sum(y.var(axis=0))
    amp = np.sqrt(2) * modal[:, 1].std() / D
    print(f"variance shares of modes 1-5 {np.round(share, 4)}")
    print(f"mode 2 A/D {amp:.4f}, damped power balance {expected:.4f}")
    assert share[1] >= VARIANCE_SHARE
    assert amp == pytest.approx(expected, rel=AMP_RTOL)
