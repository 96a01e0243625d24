"""In-line vortex-induced vibration: an excitation force in phase with the in-line velocity
and drag amplification by the cross-flow amplitude (docs/lift_models.md, "In-line VIV").

Per segment, with the incoming flow's normal velocity U_f = (u_f)_n (the fluid's, without
the structure's: the frame of forced-oscillation maps), its direction e_D = U_f / |U_f|,
the cross-flow direction e_L = t x e_D, and the midpoint velocity v and acceleration a of
the structure:

    v_x = v . e_D,  a_x = a . e_D   (in-line),      v_y = v . e_L,  a_y = a . e_L   (cross-flow)

Two estimators (four states each, :func:`estimator_rates`) run on (v_x, a_x) and (v_y, a_y):
two-stage low passes of v^2 and a^2 with rate 2 r each,

    p1' = 2 r (v^2 - p1),  p2' = 2 r (p1 - p2),  q1' = 2 r (a^2 - q1),  q2' = 2 r (q1 - q2)

    V = sqrt(2 p2),  omega = sqrt((q2 + eps omega_0^2) / (p2 + eps)),  A = V / omega,
    eps = (delta omega_0 D)^2,  delta = 1e-3,  f_hat = omega D / (2 pi |U_f|)

For harmonic motion of amplitude A at omega these converge to A, omega and V = omega A
(the ripple at 2 omega attenuated by (omega tau)^2); for a sum of harmonics A is the
amplitude of the velocity-variance-equivalent harmonic at the frequency weighted by
velocity variance times omega^2. Velocity and acceleration, not the displacement, carry
no mean: the in-line displacement has the mean drag offset, which moves whenever the flow
does, and a leaky integral of v_x keeps each such move for a filter time as spurious
amplitude at low frequency. The rates and the frequencies at rest:

- in-line: r = 1 / tau_IL, tau_IL = n_c D / (2 St |U_f|) (n_c cycles of twice the
  Strouhal frequency, the frequency of the fluctuating drag), omega_0 = 2 pi (2 St) |U_f| / D;
- cross-flow: tau_CF = n_c D / (St |U_f|) (n_c Strouhal periods), omega_0 = 2 pi St |U_f| / D.

At |U_f| = 0 the filters freeze (r = 0).

Excitation (``excite``), with q_f = (1/2) rho D l |U_f|^2:

    F_IL = q_f Ce_IL(A_IL/D, f_hat_IL) v_x / sqrt(V_IL^2 + eps_IL) e_D

in phase with the in-line velocity at whatever frequency the in-line motion has (its own
natural frequency in pure in-line VIV, twice the cross-flow frequency where the
fluctuating drag of the cross-flow shedding drives it); f_hat_IL is that frequency's. For
harmonic in-line motion the force is q_f Ce_IL cos(omega t) against v_x = V cos(omega t), so
a cycle's mean power is q_f Ce_IL V / 2. Ce_IL is the excitation in excess of the damping
that the Morison drag of the relative velocity already gives the in-line motion (its
linear part rho CD D l |U_f| v_x; docs/theory.md, "In-line VIV").

Drag amplification (``drag_amplification``): the normal drag coefficient times
G(A_CF/D), ``"vandiver"`` G = 1 + 1.043 (2 A_rms/D)^0.65 with A_rms = A_CF / sqrt(2)
(Vandiver, OTC 4490, 1983), ``"blevins"`` G = 1 + 2.1 A_CF/D (Blevins, *Flow-Induced
Vibration*, 1990).

State per segment (:data:`N_INLINE_STATES`): the in-line estimator (p1, p2, q1, q2), then
the cross-flow one. Carried in ``State.inline`` (None without this model).
"""

from __future__ import annotations

import math
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float
from numpy.typing import NDArray

from vivjax._physics.coefficients import CoefficientTable

__all__ = [
    "DRAG_AMPLIFICATION",
    "N_INLINE_STATES",
    "REGULARISATION",
    "InlineVIV",
    "dnv_inline_amplitude",
    "drag_amplification_factor",
    "estimate",
    "estimator_rates",
    "inline_excitation_table",
]

#: states of one estimator per segment: p1, p2, q1, q2
N_ESTIMATOR_STATES = 4
#: state variables per segment: the in-line estimator, then the cross-flow estimator
N_INLINE_STATES = 2 * N_ESTIMATOR_STATES
#: delta: the velocity amplitude, in units of omega_0 D, below which omega tends to omega_0
REGULARISATION = 1e-3
#: drag amplification laws G(A/D)
DRAG_AMPLIFICATION = ("none", "vandiver", "blevins")


def estimator_rates(state, velocity, acceleration, rate) -> Float[Array, "segments 4"]:
    """d(p1, p2, q1, q2)/dt for the velocity v (m/s), acceleration a (m/s2) and filter
    rate r (1/s) per segment (module docstring)."""
    p1, p2, q1, q2 = (state[:, k] for k in range(N_ESTIMATOR_STATES))
    two_r = 2.0 * rate
    return jnp.stack(
        [
            two_r * (velocity**2 - p1),
            two_r * (p1 - p2),
            two_r * (acceleration**2 - q1),
            two_r * (q1 - q2),
        ],
        axis=-1,
    )


def _safe_sqrt(x):
    pos = x > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, x, 1.0)), 0.0)


def estimate(state, diameter, omega0) -> tuple[Array, Array, Array]:
    """(A/D, omega (rad/s), V = sqrt(2 <v^2>) (m/s)) per segment from the estimator state
    and the frequency at rest omega_0; no NaN value or gradient at rest (A = V = 0,
    omega = omega_0; at omega_0 = 0 too)."""
    p2, q2 = jnp.maximum(state[:, 1], 0.0), jnp.maximum(state[:, 3], 0.0)
    eps = (REGULARISATION * omega0 * diameter) ** 2
    still = eps <= 0
    omega = jnp.sqrt(
        (q2 + eps * omega0**2 + jnp.where(still, 1.0, 0.0))
        / (p2 + eps + jnp.where(still, 1.0, 0.0))
    )
    omega = jnp.where(still, jnp.where(p2 > 0, omega, 0.0), omega)
    velocity_amplitude = _safe_sqrt(2.0 * p2)
    moving = omega > 0
    amplitude = jnp.where(moving, velocity_amplitude / jnp.where(moving, omega, 1.0), 0.0)
    return amplitude / diameter, omega, velocity_amplitude


def drag_amplification_factor(law: str, amplitude_ratio) -> Array:
    """G(A/D) = CD / CD0 for the cross-flow amplitude ratio A/D (A the amplitude of the
    harmonic-equivalent motion, sqrt(2) times the RMS): ``"vandiver"``
    1 + 1.043 (sqrt(2) A/D)^0.65, ``"blevins"`` 1 + 2.1 A/D, ``"none"`` 1. The power
    law's derivative is taken 0 at A = 0 (double-where), finite for every A > 0."""
    a = jnp.asarray(amplitude_ratio)
    if law == "none":
        return jnp.ones_like(a)
    if law == "blevins":
        return 1.0 + 2.1 * a
    if law == "vandiver":
        x = math.sqrt(2.0) * a
        pos = x > 0
        return 1.0 + 1.043 * jnp.where(pos, jnp.where(pos, x, 1.0) ** 0.65, 0.0)
    raise ValueError(f"drag_amplification = {law!r}: allowed are {', '.join(DRAG_AMPLIFICATION)}")


class InlineVIV(eqx.Module):
    """In-line VIV excitation and drag amplification (module docstring).

    ``excitation`` is the Ce_IL table (axes reynolds (one point), amplitude_ratio,
    frequency_ratio), None when ``excite`` is off (drag amplification only);
    ``filter_cycles`` n_c."""

    excitation: CoefficientTable | None
    filter_cycles: Float[Array, ""]
    excite: bool = eqx.field(static=True, default=True)
    drag_amplification: str = eqx.field(static=True, default="none")
    n_states: ClassVar[int] = N_INLINE_STATES

    def initial_state(self, n_segments: int) -> Float[Array, "segments 8"]:
        """All estimator states zero: at rest (A/D = 0)."""
        return jnp.zeros((n_segments, N_INLINE_STATES), dtype=self.filter_cycles.dtype)

    @staticmethod
    def incoming(flow) -> tuple[Array, Array, Array]:
        """(|U_f|, e_D, e_L) per segment from a :class:`vivjax._physics.lift.SegmentFlow`:
        the incoming flow's normal speed, its direction and the cross-flow direction."""
        t, v = flow.tangent, flow.structure_velocity
        un = flow.normal_velocity + v - jnp.sum(v * t, axis=-1, keepdims=True) * t
        speed = _safe_sqrt(jnp.sum(un * un, axis=-1))
        inv = jnp.where(speed > 0, 1.0 / jnp.where(speed > 0, speed, 1.0), 0.0)
        e_d = un * inv[:, None]
        return speed, e_d, jnp.cross(t, e_d)

    @staticmethod
    def _omega0(flow, speed):
        """Frequencies at rest (rad/s): in-line 2 pi (2 St) U / D, cross-flow 2 pi St U / D."""
        cross = 2.0 * jnp.pi * flow.strouhal * speed / flow.diameter
        return 2.0 * cross, cross

    def estimates(self, state, flow) -> dict[str, Array]:
        """dict(inline_amplitude_ratio, inline_frequency_ratio (f D / U),
        inline_velocity_amplitude (m/s), cross_amplitude_ratio) per segment; ``state``
        None: at rest (A/D = 0, f_hat_IL = 2 St)."""
        speed, _, _ = self.incoming(flow)
        d = flow.diameter
        if state is None:
            zero = jnp.zeros_like(speed)
            return dict(
                inline_amplitude_ratio=zero,
                inline_frequency_ratio=2.0 * flow.strouhal + zero,
                inline_velocity_amplitude=zero,
                cross_amplitude_ratio=zero,
            )
        w_il, w_cf = self._omega0(flow, speed)
        a_il, omega_il, v_il = estimate(state[:, :N_ESTIMATOR_STATES], d, w_il)
        a_cf, _, _ = estimate(state[:, N_ESTIMATOR_STATES:], d, w_cf)
        flowing = speed > 0
        f_hat = jnp.where(
            flowing,
            omega_il * d / (2.0 * jnp.pi * jnp.where(flowing, speed, 1.0)),
            2.0 * flow.strouhal,
        )
        return dict(
            inline_amplitude_ratio=a_il,
            inline_frequency_ratio=f_hat,
            inline_velocity_amplitude=v_il,
            cross_amplitude_ratio=a_cf,
        )

    def drag_factor(self, state, flow) -> Float[Array, " segments"]:
        """G(A_CF/D) per segment (1 at rest and without amplification)."""
        if self.drag_amplification == "none":
            return jnp.ones_like(flow.normal_speed)
        a_cf = self.estimates(state, flow)["cross_amplitude_ratio"]
        return drag_amplification_factor(self.drag_amplification, a_cf)

    def force(self, state, flow) -> Float[Array, "segments 3"]:
        """F_IL per segment (N); zero at rest (``state`` None or v_x = 0) and without
        ``excite``."""
        if not self.excite or state is None:
            return jnp.zeros_like(flow.tangent)
        speed, e_d, _ = self.incoming(flow)
        vx = jnp.sum(flow.structure_velocity * e_d, axis=-1)
        est = self.estimates(state, flow)
        a, f_hat = est["inline_amplitude_ratio"], est["inline_frequency_ratio"]
        assert self.excitation is not None, "an exciting in-line model needs its Ce_IL table"
        ce = self.excitation(jnp.zeros_like(a), amplitude_ratio=a, frequency_ratio=f_hat)
        q_in = 0.5 * flow.water_density * flow.diameter * flow.wetted_length * speed**2
        omega0, _ = self._omega0(flow, speed)
        floor = (REGULARISATION * omega0 * flow.diameter) ** 2
        v_amp = est["inline_velocity_amplitude"]
        unit = vx / jnp.sqrt(v_amp**2 + floor + jnp.where(floor > 0, 0.0, 1.0))
        return (q_in * ce * unit)[:, None] * e_d

    def state_rate(self, state, flow, structure_acceleration) -> Float[Array, "segments 8"]:
        """d(state)/dt: the two estimators driven by (v_x, a_x) and (v_y, a_y), with
        ``structure_acceleration`` the midpoint accelerations (segments, 3)."""
        speed, e_d, e_l = self.incoming(flow)
        v, a = flow.structure_velocity, structure_acceleration
        rate_cf = flow.strouhal * speed / (self.filter_cycles * flow.diameter)
        return jnp.concatenate(
            [
                estimator_rates(
                    state[:, :N_ESTIMATOR_STATES],
                    jnp.sum(v * e_d, axis=-1),
                    jnp.sum(a * e_d, axis=-1),
                    2.0 * rate_cf,
                ),
                estimator_rates(
                    state[:, N_ESTIMATOR_STATES:],
                    jnp.sum(v * e_l, axis=-1),
                    jnp.sum(a * e_l, axis=-1),
                    rate_cf,
                ),
            ],
            axis=-1,
        )


# --------------------------------------------------------------------------------------
# Built-in in-line excitation table, constructed from the DNV-RP-F105 in-line response
# model (docs/references.md#dnv-f105-inline; the curve's numbers are UNVERIFIED, recalled).
# --------------------------------------------------------------------------------------

#: maximum stability parameter K_s of the first and second instability regions
_K_MAX_FIRST, _K_MAX_SECOND = 1.2, 1.8
#: reference drag coefficient whose linear in-line damping the built-in table includes
_CD_REFERENCE = 1.2
#: floor of A0 (in D) in the table's construction
_A0_FLOOR = 0.02
_IL_AMPLITUDE = tuple(0.01 * k for k in range(51))  # A/D 0 to 0.5
_IL_FREQUENCY = tuple(0.1 + 0.01 * k for k in range(111))  # f D / U 0.1 to 1.2
_IL_SOURCE = (
    "CONSTRUCTION (vivjax built-in 'dnv_f105'), not measured data: the in-line response "
    "model of DNV-RP-F105 (2006), A/D against V_R = U / (f_n D) at stability parameter "
    "K_s = 0 with gamma_on = R_I,theta = 1 (onset 1.0, (2.8, 0.18), (4.24, 0.13), end 4.5; "
    "UNVERIFIED, recalled), turned into Ce_IL(A/D, f D / U) by a single-mode power balance: "
    "Ce = 4 pi f^2 K_max (A/D) (A0 - A/D) / max(A0, 0.02) + 4 pi 1.2 f (A/D), f = f D / U = "
    "1 / V_R, A0 = A/D of the curve at V_R, K_max = 1.2 up to V_R = 2.8, 1.8 from 4.24, "
    "linear between; the last term is the linear in-line damping of a Morison drag with "
    "CD = 1.2, which the Morison drag of the simulation takes away again"
)


def dnv_inline_amplitude(reduced_velocity, stability=0.0) -> NDArray[np.float64]:
    """A/D of the DNV-RP-F105 (2006) in-line response model against V_R = U / (f_n D) for
    the stability parameter K_s (``stability``), with gamma_on = R_I,theta = 1: piecewise
    linear through (V_onset, 0), (V_1, A_1), (V_2, A_2), (V_end, 0) with
    V_onset = 1 (K_s < 0.4), 0.6 + K_s (< 1.6), 2.2; V_end = 4.5 - 0.8 K_s (< 1), 3.7;
    A_2 = 0.13 (1 - K_s / 1.8); A_1 = max(0.18 (1 - K_s / 1.2), A_2);
    V_1 = 10 A_1 + V_onset; V_2 = V_end - 2 A_2. UNVERIFIED: recalled, not read in the
    standard (docs/references.md#dnv-f105-inline). NumPy, not differentiable."""
    k = float(stability)
    onset = 1.0 if k < 0.4 else (0.6 + k if k < 1.6 else 2.2)
    end = 4.5 - 0.8 * k if k < 1.0 else 3.7
    a2 = max(0.13 * (1.0 - k / 1.8), 0.0)
    a1 = max(0.18 * (1.0 - k / 1.2), a2)
    v1, v2 = 10.0 * a1 + onset, end - 2.0 * a2
    return np.interp(
        np.asarray(reduced_velocity, dtype=float), [onset, v1, v2, end], [0, a1, a2, 0]
    )


def _k_max(reduced_velocity: float) -> float:
    v1, v2 = 2.8, 4.24  # V_1 and V_2 of the K_s = 0 curve
    if reduced_velocity <= v1:
        return _K_MAX_FIRST
    if reduced_velocity >= v2:
        return _K_MAX_SECOND
    w = (reduced_velocity - v1) / (v2 - v1)
    return (1.0 - w) * _K_MAX_FIRST + w * _K_MAX_SECOND


def _builtin_ce(a: float, f: float) -> float:
    vr = 1.0 / f
    a0 = float(dnv_inline_amplitude(vr, 0.0))
    net = 4.0 * math.pi * f * f * _k_max(vr) * a * (a0 - a) / max(a0, _A0_FLOOR)
    return net + 4.0 * math.pi * _CD_REFERENCE * f * a


def _dnv_f105() -> CoefficientTable:
    values = [[[_builtin_ce(a, f) for f in _IL_FREQUENCY] for a in _IL_AMPLITUDE]]
    return CoefficientTable(
        ("reynolds", "amplitude_ratio", "frequency_ratio"),
        ((1.0e4,), _IL_AMPLITUDE, _IL_FREQUENCY),
        values,
        _IL_SOURCE,
        "inline_excitation",
    )


_INLINE_TABLES = {"dnv_f105": _dnv_f105}


def inline_excitation_table(name: str) -> CoefficientTable:
    """A built-in in-line excitation table Ce_IL(A/D, f D / U) (axes reynolds (one point),
    amplitude_ratio, frequency_ratio). Only ``"dnv_f105"`` exists: a construction from the
    DNV-RP-F105 in-line response curve (see its ``source``), not measured data.

    **Raises:** `ValueError` for an unknown name.
    """
    if name not in _INLINE_TABLES:
        raise ValueError(
            f"unknown built-in in-line excitation table {name!r}; built-in: "
            + ", ".join(repr(n) for n in _INLINE_TABLES)
        )
    return _INLINE_TABLES[name]()
