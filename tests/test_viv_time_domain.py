"""The frequency-domain VIV prediction (`vivjax.predict_viv`, docs/viv.md) against an
independent power balance and against time-domain runs of the same riser with the
mode-tuned response lift model (`components = "modes"`, docs/lift_models.md), with the
same Ce table and the same damping (docs/viv.md "Against the time domain").

The riser is the pinned-pinned string of tests/test_mode_selection.py (16 segments,
L = 20 m, D = 0.05 m, m = 5 kg/m, Ca = 1, no gravity, CD = 0, synthetic Ce) with 0.5 %
structural damping in every mode. Damping counted in each domain, once: the frequency
domain counts the fluid force in phase with the velocity from Ce (excitation and
hydrodynamic damping) and the modal ratio zeta; the time domain the same Ce through the
lift model's components and the modal damping matrix of ratio zeta about the static
state (riser.damping.modal), with the same wet modal masses; the Morison drag is off in
both (CD = 0).
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq

from vivjax._solvers.modes import with_lift_modes, with_structural_damping
from vivjax._solvers.simulate import initial_state, solve_dynamics
from vivjax.viv._predict import predict_viv

from support import model_from, straight

L, D, RHO, M, N, ZETA = 20.0, 0.05, 1000.0, 5.0, 16, 0.005
M_ADDED = RHO * np.pi * D**2 / 4
TENSION = (2 * L * 0.5) ** 2 * (M + M_ADDED)
EA = TENSION / 0.009
L0 = L / (1 + TENSION / EA)
F_HAT_1 = 0.17  # mode 1 at the centre of the synthetic band; mode 2 at 0.338, above it
# time domain: peak A/D and lock-in against the frequency domain
AMP_RTOL = 0.10
VARIANCE_SHARE = 0.9
FREQ_RTOL = 0.02
# the lift's amplitude estimate lags the motion: from rest the amplitude overshoots (to 1.7
# at 15 s) and rings down; by 50 s it stays within 3 % of its mean
T_END, T_MEASURE = 80.0, 50.0


def string(current: str, segments=N) -> str:
    return f"""
[environment]
water_depth = 100.0
water_density = {RHO}
gravity = 0.0
{current}
[riser]
length = {L0!r}
segments = {segments}
outer_diameter = {D}
mass_per_length = {M * L / L0!r}
axial_stiffness = {EA!r}
bending_stiffness = 1.0
damping = {{modal = {ZETA}}}
[riser.bottom]
position = [0.0, 0.0, -30.0]
[riser.top]
position = [0.0, 0.0, -10.0]
[hydrodynamics]
drag_normal = 0.0
added_mass_normal = 1.0
lift = 0.3
strouhal = 0.2
[hydrodynamics.lift_model]
model = "response"
components = "modes"
modes = 3
phases = "random"
seed = 3
"""


def uniform(speed):
    return f"""[environment.current]
profile = "uniform"
surface_speed = {float(speed)!r}
"""


def sheared(top, bottom):
    return f"""[environment.current]
profile = "table"
depths = [10.0, 30.0]
speeds = [{float(top)!r}, {float(bottom)!r}]
"""


def lumped_frequency(n, segments=N):
    """Natural frequency (Hz) of mode n of the lumped string: node masses
    (M L + Ca M_a L0) / N (the added mass on the unstretched length, as the model's node
    masses), springs T N / L: omega_n = 2 N sqrt(T / (L m_n)) sin(n pi / (2 N)),
    m_n = (M L + M_a L0) / N."""
    m_node = (M * L + M_ADDED * L0) / segments
    return (
        2
        * np.sqrt(TENSION * segments / (L * m_node))
        * np.sin(n * np.pi / (2 * segments))
        / (2 * np.pi)
    )


U_UNIFORM = lumped_frequency(1) * D / F_HAT_1


def mode_shapes(n_modes=5, segments=N):
    s = np.linspace(0.0, 1.0, segments + 1)
    return np.array([np.sin(n * np.pi * s) for n in range(1, n_modes + 1)])


def numpy_balance(excitation, n, speed):
    """Peak A/D of mode n of the lumped string from its power balance, in NumPy: per
    segment (midpoint shape phi_j, the mean of the sine at its end nodes, the unstretched
    length L0 / N as the prediction counts it; the time domain's force acts on the
    stretched length, 0.9 % longer),
    the Ce force in phase with the velocity puts in (1/4) rho D U^2 Ce(A |phi_j| / D,
    f_hat) omega A |phi_j| per metre; the structural damper takes
    zeta omega^3 A^2 M_n, M_n = sum_i m_node sin^2(n pi i / N) over the nodes. Returned:
    the A/D at the largest midpoint amplitude, A max |phi_j| / D."""
    shape = mode_shapes(n)[n - 1]
    phi = np.abs(0.5 * (shape[1:] + shape[:-1]))
    f = lumped_frequency(n)
    omega, f_hat, seg = 2 * np.pi * f, f * D / speed, L0 / N
    m_n = (M * L + M_ADDED * L0) / N * np.sum(shape**2)

    def g(amp):
        a = amp * phi / D
        ce = np.asarray(excitation(0.0 * a, amplitude_ratio=a, frequency_ratio=f_hat + 0.0 * a))
        fluid = np.sum(0.25 * RHO * D * speed**2 * ce * omega * amp * phi * seg)
        return (fluid - ZETA * omega**3 * amp**2 * m_n) / amp

    # A/D at the largest midpoint amplitude, the prediction's A (docs/viv.md)
    return brentq(g, 1e-3 * D, 1.4 * D, xtol=1e-14) * phi.max() / D


def frequency_domain(text):
    _, model, _ = model_from(text)
    return model, predict_viv(model, straight(text), structural_damping_ratio=ZETA)


def time_domain(text, t_end, t_measure):
    """Cross-flow displacements (times, nodes) over [t_measure, t_end] at 20 Hz, from a
    start at rest on the straight (static) string."""
    _, model, _ = model_from(text)
    r0 = straight(text)
    model = with_structural_damping(with_lift_modes(model, r0), r0)
    ts = jnp.linspace(t_measure, t_end, int(round((t_end - t_measure) * 20)) + 1)
    sol = eqx.filter_jit(solve_dynamics)(
        model, initial_state(model, r0), 0.0, t_end, ts, max_steps=100_000, throw=False
    )
    y = np.asarray(sol.ys.position[:, :, 1])
    return model, np.asarray(ts), y - y.mean(axis=0)


def modal_analysis(ts, y):
    """Variance shares of modes 1-5, peak A/D of each mode (sqrt 2 x its RMS), the
    frequency (Hz) of the largest-RMS node by zero up-crossings, and the RMS A/D at the
    segment midpoints."""
    shapes = mode_shapes()
    norm = np.sum(shapes**2, axis=1)
    modal = y @ shapes.T / norm
    share = modal.var(axis=0) * norm / np.sum(y.var(axis=0))
    peak = np.sqrt(2) * modal.std(axis=0) / D
    yc = y[:, np.argmax(y.std(axis=0))]
    up = np.flatnonzero(np.diff(np.sign(yc)) > 0)
    freq = (len(up) - 1) / (ts[up[-1]] - ts[up[0]])
    y_mid = 0.5 * (y[:, 1:] + y[:, :-1])
    return share, peak, freq, y_mid.std(axis=0) / D


@pytest.mark.slow
def test_uniform_prediction_is_the_power_balance_of_the_one_mode_in_the_band():
    """Mode 1 at f_hat = 0.17, mode 2 at 0.338 (above the band, 0.08 to 0.30): one
    candidate, whose frequency is the lumped string's and whose A/D is the root of the
    NumPy balance; the prediction's powers in and out are equal there."""
    model, pred = frequency_domain(string(uniform(U_UNIFORM)))
    res = pred.response
    expected = numpy_balance(model.lift_model.excitation, 1, U_UNIFORM)
    print("candidates", pred.modes, "f", pred.frequency_rest, "lumped", lumped_frequency(1))
    print(f"peak A/D {res['amplitude'][0] / D:.6f}, NumPy balance {expected:.6f}")
    assert len(pred.modes) == 1 and pred.dominant == 0 and res["status"][0] == 1
    # the string's closed form leaves out EI (EI (pi / L)^2 / T = 1.8e-5)
    assert pred.frequency_rest[0] == pytest.approx(lumped_frequency(1), rel=2e-5)
    assert res["amplitude"][0] / D == pytest.approx(expected, rel=1e-6)
    assert res["power_in"][0] > 0
    assert res["power_out"][0] == pytest.approx(res["power_in"][0], rel=1e-6)


@pytest.mark.slow
def test_uniform_time_domain_locks_on_the_predicted_mode_at_its_amplitude():
    """The time-domain run of the same string (started at rest, random shedding phases,
    measured over 50 to 80 s, 15 cycles after the growth and its overshoot) locks on mode 1
    (>= 90 % of the cross-flow variance, its wet frequency within 2 %) at the predicted peak
    A/D within 10 %
    (the lift's blend to the Strouhal force near the nodes and the leakage between the
    component filters are the differences the time domain adds)."""
    text = string(uniform(U_UNIFORM))
    _, pred = frequency_domain(text)
    _, ts, y = time_domain(text, t_end=T_END, t_measure=T_MEASURE)
    share, _, freq, rms = modal_analysis(ts, y)
    peak = np.sqrt(2) * rms.max()  # at the midpoints, as the prediction's A
    predicted = pred.response["amplitude"][pred.dominant] / D
    print("variance shares of modes 1-5", np.round(share, 4))
    print(f"f {freq:.4f} Hz, mode 1 {lumped_frequency(1):.4f} Hz")
    print(f"peak A/D time domain {peak:.4f}, frequency domain {predicted:.4f}")
    assert pred.modes[pred.dominant] == 0  # the lowest mode of solve_modes
    assert share[0] >= VARIANCE_SHARE
    assert freq == pytest.approx(lumped_frequency(1), rel=FREQ_RTOL)
    assert peak == pytest.approx(predicted, rel=AMP_RTOL)


def midpoint_peak(n, segments=N):
    """max |phi_j| at the segment midpoints of sin(n pi s) on the string."""
    shape = mode_shapes(n, segments)[n - 1]
    return float(np.max(np.abs(0.5 * (shape[1:] + shape[:-1]))))


@pytest.mark.slow
def test_sheared_current_same_dominant_mode_and_its_amplitude():
    """Linear shear, f_hat of mode 2 from 0.15 at the top to 0.30 at the bottom (modes 1
    and 3 are in the band over parts of the riser too): the prediction's dominant mode
    (largest power input) is mode 2 and the time domain locks on it (the largest variance
    share, its frequency within 2 %). Its modal peak A/D agrees within the uniform case's
    10 %: both domains balance the same Ce power over the same segments for the mode's
    shape and frequency (the excitation zone at the top against the damping below), and the
    mode-tuned lift reads each component's Ce at its own amplitude, so the smaller
    response of mode 1 that the time domain carries alongside does not enter mode 2's
    balance except through the blend weight near the nodes. The RMS A/D profiles differ
    where that second mode fills mode 2's node (docs/viv.md "Against the time domain")."""
    f2 = lumped_frequency(2)
    text = string(sheared(f2 * D / 0.15, f2 * D / 0.30))
    _, pred = frequency_domain(text)
    _, ts, y = time_domain(text, t_end=T_END, t_measure=T_MEASURE)
    share, modal_peak, freq, _ = modal_analysis(ts, y)
    k = pred.dominant
    f_pred = float(pred.response["omega"][k]) / (2 * np.pi)
    predicted = float(pred.response["amplitude"][k]) / D
    measured = float(modal_peak[1]) * midpoint_peak(2)
    print("candidates (Hz)", pred.frequency_rest, "power in", pred.response["power_in"])
    print("variance shares of modes 1-5", np.round(share, 4))
    print(f"f: time domain {freq:.4f} Hz, frequency domain {f_pred:.4f} Hz")
    print(f"mode 2 peak A/D: time domain {measured:.4f}, frequency domain {predicted:.4f}")
    assert f_pred == pytest.approx(f2, rel=1e-3)  # the dominant candidate is mode 2
    assert int(np.argmax(share)) == 1
    assert freq == pytest.approx(f_pred, rel=FREQ_RTOL)
    assert measured == pytest.approx(predicted, rel=AMP_RTOL)
