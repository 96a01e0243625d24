"""Vortex-induced lift and fluctuating drag models, one hydrodynamic state per segment.

Each model owns a per-segment state array (segments, n_vars) integrated with the structure.
The dynamics calls, per step: :meth:`AbstractLiftModel.force` (forces on each segment from
the state and the local flow), then, once the structural accelerations are known,
:meth:`AbstractLiftModel.state_rate` (so a wake oscillator can be driven by the structure's
acceleration without an implicit solve).

The per-segment flow seen by a model is a :class:`SegmentFlow`: the unit tangent t, the
relative normal velocity u_n = (u_f - v)_n at the midpoint, its magnitude, the lift
direction (the unit binormal t x u_n / |u_n|), the interpolated coefficients (RMS lift CL,
RMS fluctuating drag CD', Strouhal number St) and the wetted length.

Models
- :class:`NoLift`.
- :class:`StrouhalLift` (the seed's model): phase phi advancing at d phi/dt = 2 pi St |u_n| / D;
  lift 0.5 rho D l |u_n|^2 sqrt(2) CL sin(phi) along the binormal, fluctuating drag
  0.5 rho D l |u_n|^2 sqrt(2) CD' sin(2 phi) along u_n (CL and CD' are RMS values, so a
  sinusoid has amplitude sqrt(2) times them).
- :class:`WakeOscillatorLift`, :class:`SynchronisationLift`.
- :class:`ResponseLift`: an excitation force Ce(A/D, f D / U) in phase with the cross-flow
  velocity, blended with the Strouhal lift at small amplitude; A/D and f D / U from the
  estimator of :mod:`vivjax._physics.response`, carried in the state.
- :class:`RecordLift`: a measured lift-coefficient time series cl(t), periodic over the
  record, applied as 0.5 rho D l |u_n|^2 cl(t + tau_j) along the binormal; the state is
  the record time t + tau_j.
"""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from vivjax._physics.coefficients import AbstractCoefficient
from vivjax._physics.response import (
    N_ESTIMATOR_STATES,
    REGULARISATION,
    estimate,
    estimator_rates,
    filter_rate,
)


class SegmentFlow(eqx.Module):
    """Per-segment flow quantities at the midpoints (shapes (segments,) or (segments, 3))."""

    tangent: Float[Array, "segments 3"]
    normal_velocity: Float[Array, "segments 3"]
    normal_speed: Float[Array, " segments"]
    lift_direction: Float[Array, "segments 3"]
    drag_direction: Float[Array, "segments 3"]
    diameter: Float[Array, " segments"]
    wetted_length: Float[Array, " segments"]
    water_density: Float[Array, ""]
    lift: Float[Array, " segments"]
    fluctuating_drag: Float[Array, " segments"]
    strouhal: Float[Array, " segments"]
    structure_velocity: Float[Array, "segments 3"]


class AbstractLiftModel(eqx.Module):
    """A lift model with ``n_states`` variables per segment.

    A model whose state equations are stiff sets ``has_stiff_part`` and returns from
    :meth:`stiff_part` the per-segment matrix J that the constant-step solvers take
    implicitly (see :func:`lift_predictor`)."""

    n_states: eqx.AbstractClassVar[int]
    has_stiff_part: ClassVar[bool] = False
    #: whether the model estimates the response (:meth:`response_axes`)
    supplies_response: ClassVar[bool] = False

    def stiff_part(self, state, flow: SegmentFlow) -> Float[Array, "segments n n"] | None:
        """J (segments, n, n), the linear part of d(state)/dt = g(state) to integrate
        implicitly, with its coefficients frozen at ``state``; None when there is none."""
        return None

    def initial_state(self, n_segments: int) -> Float[Array, "segments n"]:
        raise NotImplementedError

    def response_axes(self, state, diameter, speed, strouhal) -> dict[str, Array]:
        """``dict(amplitude_ratio=A/D, frequency_ratio=f_hat)`` per segment, of a model
        that estimates the response (``supplies_response``)."""
        raise NotImplementedError

    def force(self, state, flow: SegmentFlow) -> Float[Array, "segments 3"]:
        raise NotImplementedError

    def state_rate(
        self, state, flow: SegmentFlow, structure_acceleration
    ) -> Float[Array, "segments n"]:
        raise NotImplementedError


class NoLift(AbstractLiftModel):
    """No lift and no fluctuating drag."""

    n_states: ClassVar[int] = 0

    def initial_state(self, n_segments) -> Array:
        return jnp.zeros((n_segments, 0))

    def force(self, state, flow) -> Array:
        return jnp.zeros_like(flow.tangent)

    def state_rate(self, state, flow, structure_acceleration) -> Array:
        return jnp.zeros_like(state)


def _dynamic_pressure_area(flow: SegmentFlow) -> Float[Array, " segments"]:
    """0.5 rho D l |u_n|^2 (N), the scale of every lift-type force."""
    return 0.5 * flow.water_density * flow.diameter * flow.wetted_length * flow.normal_speed**2


def _shedding_force(
    flow: SegmentFlow, phi: Float[Array, " segments"]
) -> Float[Array, "segments 3"]:
    """The Strouhal lift and fluctuating drag at the shedding phase phi:
    0.5 rho D l |u_n|^2 sqrt(2) (CL sin(phi) e_L + CD' sin(2 phi) e_D)."""
    q = _dynamic_pressure_area(flow) * jnp.sqrt(2.0)
    lift = (q * flow.lift * jnp.sin(phi))[:, None] * flow.lift_direction
    fluct = (q * flow.fluctuating_drag * jnp.sin(2.0 * phi))[:, None] * flow.drag_direction
    return lift + fluct


def _incoming_pressure_area(
    flow: SegmentFlow, speed: Float[Array, " segments"]
) -> Float[Array, " segments"]:
    """0.5 rho D l U^2 (N) with the incoming-flow normal speed U."""
    return 0.5 * flow.water_density * flow.diameter * flow.wetted_length * speed**2


def _velocity_floor(
    flow: SegmentFlow, speed: Float[Array, " segments"]
) -> Float[Array, " segments"]:
    """(delta omega_St D)^2, the regularisation of the velocity normalisation of the
    excitation, with delta = REGULARISATION; 1 where it vanishes (no flow)."""
    omega_st = 2.0 * jnp.pi * flow.strouhal * speed / flow.diameter
    floor = (REGULARISATION * omega_st * flow.diameter) ** 2
    return floor + jnp.where(floor > 0, 0.0, 1.0)


class StrouhalLift(AbstractLiftModel):
    """Lift at the local Strouhal frequency, one shedding phase per segment.

    ``initial_phase`` (segments,) rad comes from an explicit PRNG seed (see
    :func:`initial_phases`).
    """

    initial_phase: Float[Array, " segments"]
    n_states: ClassVar[int] = 1

    def initial_state(self, n_segments) -> Array:
        return self.initial_phase[:, None]

    def force(self, state, flow) -> Array:
        return _shedding_force(flow, state[:, 0])

    def state_rate(self, state, flow, structure_acceleration) -> Array:
        rate = 2.0 * jnp.pi * flow.strouhal * flow.normal_speed / flow.diameter
        return rate[:, None]


def initial_phases(n_segments: int, seed: int, phases: str) -> Float[Array, " segments"]:
    """Initial shedding phases from an explicit seed.

    ``"random"``: independent, uniform on [0, 2 pi) per segment; ``"correlated"``: one
    random phase shared by all segments (a fully correlated start, as a rigid cylinder).
    """
    key = jax.random.PRNGKey(seed)
    if phases == "random":
        return jax.random.uniform(key, (n_segments,), maxval=2.0 * jnp.pi)
    if phases == "correlated":
        return jnp.full((n_segments,), jax.random.uniform(key, (), maxval=2.0 * jnp.pi))
    raise ValueError(f"phases = {phases!r}: allowed are 'random' and 'correlated'")


def _cross_flow(flow: SegmentFlow, vector):
    """Component of a per-segment vector along the lift direction."""
    return jnp.sum(vector * flow.lift_direction, axis=-1)


class WakeOscillatorLift(AbstractLiftModel):
    """Van der Pol wake oscillator with acceleration coupling, one per segment.

    Facchinetti, de Langre and Biolley (J. Fluids Struct. 19, 2004), in dimensional time
    with Omega_f = 2 pi St U / D and U = |u_n| the local relative normal speed:

        q'' + eps Omega_f (q^2 - 1) q' + Omega_f^2 q = (A / D) y''

    where y'' is the structure's acceleration along the lift direction at the segment
    midpoint. The lift is (1/2) rho D l U^2 (CL0 / 2) q along the lift direction. Fluid
    damping (the paper's gamma / mu term) comes from the Morison drag of the relative
    velocity. The lift and fluctuating-drag tables are not used by this model; St is.
    State per segment: (q, dq/dt); q starts at 2 sin(phase0), dq/dt at 0.
    """

    a: Float[Array, ""]
    epsilon: Float[Array, ""]
    cl0: Float[Array, ""]
    initial_phase: Float[Array, " segments"]
    n_states: ClassVar[int] = 2
    has_stiff_part: ClassVar[bool] = True

    def initial_state(self, n_segments) -> Array:
        q0 = 2.0 * jnp.sin(self.initial_phase)
        return jnp.stack([q0, jnp.zeros_like(q0)], axis=-1)

    def force(self, state, flow) -> Array:
        q = state[:, 0]
        mag = _dynamic_pressure_area(flow) * 0.5 * self.cl0 * q
        return mag[:, None] * flow.lift_direction

    def state_rate(self, state, flow, structure_acceleration) -> Array:
        q, p = state[:, 0], state[:, 1]
        omega = 2.0 * jnp.pi * flow.strouhal * flow.normal_speed / flow.diameter
        ydd = _cross_flow(flow, structure_acceleration)
        pdot = self.a / flow.diameter * ydd - self.epsilon * omega * (q**2 - 1.0) * p
        pdot = pdot - omega**2 * q
        return jnp.stack([p, pdot], axis=-1)

    def stiff_part(self, state, flow) -> Array:
        """[[0, 1], [-Omega_f^2, -c]] with c = eps Omega_f (q^2 - 1): the wake's own
        oscillator and its van der Pol damping, which grows as q^2 and bounds an explicit
        step to c h < 2. det(I - h J) = 1 + h c + h^2 Omega_f^2 > 0 for any h when eps < 2
        (c >= -eps Omega_f), and J is smooth in the state, so the update keeps exact
        gradients."""
        q = state[:, 0]
        omega = 2.0 * jnp.pi * flow.strouhal * flow.normal_speed / flow.diameter
        c = self.epsilon * omega * (q**2 - 1.0)
        zero = jnp.zeros_like(q)
        return jnp.stack(
            [jnp.stack([zero, zero + 1.0], axis=-1), jnp.stack([-(omega**2), -c], axis=-1)], axis=-2
        )


class SynchronisationLift(AbstractLiftModel):
    """Time-domain synchronisation model of Thorsen, Saevik and Larsen (J. Fluids Struct.
    49, 2014), one shedding phase per segment, as summarised in
    docs/references.md#thorsen-synchronisation:

        lift = (1/2) rho D l |u_n|^2 CL cos(phi) along the lift direction
        d phi / dt = 2 pi f_hat |u_n| / D,   f_hat = cF + dF sin(phi_y - phi)

    phi_y is the instantaneous phase of the cross-flow velocity y' of the segment, from
    y' = Y cos(phi_y) and y'' = -Y omega_hat sin(phi_y) at the current shedding frequency
    omega_hat = 2 pi cF |u_n| / D: phi_y = atan2(-y'' / omega_hat, y'). At rest (y' = y'' = 0)
    the pull vanishes (phi_y is taken equal to phi). Constants cF, dF, CL as in MoorDyn v2
    (0.18, 0.08, 0.7 by default; config keys cf, df, cl).
    """

    cf: Float[Array, ""]
    df: Float[Array, ""]
    cl: Float[Array, ""]
    initial_phase: Float[Array, " segments"]
    n_states: ClassVar[int] = 1

    def initial_state(self, n_segments) -> Array:
        return self.initial_phase[:, None]

    def force(self, state, flow) -> Array:
        mag = _dynamic_pressure_area(flow) * self.cl * jnp.cos(state[:, 0])
        return mag[:, None] * flow.lift_direction

    def state_rate(self, state, flow, structure_acceleration) -> Array:
        phi = state[:, 0]
        scale = 2.0 * jnp.pi * flow.normal_speed / flow.diameter
        omega_hat = jnp.maximum(scale * self.cf, 1e-12)
        yd = _cross_flow(flow, flow.structure_velocity)
        ydd = _cross_flow(flow, structure_acceleration)
        s, c = -ydd / omega_hat, yd
        moving = s * s + c * c > 0
        phi_y = jnp.arctan2(jnp.where(moving, s, 0.0), jnp.where(moving, c, 1.0))
        pull = jnp.where(moving, jnp.sin(phi_y - phi), 0.0)
        return (scale * (self.cf + self.df * pull))[:, None]


class ResponseLift(AbstractLiftModel):
    """Response-dependent lift: excitation in phase with the cross-flow velocity, blended
    with the Strouhal lift at small amplitude (docs/lift_models.md, "response").

    With q = (1/2) rho D l U^2 and e_L from the relative flow (as StrouhalLift), q_f, e_f
    and v_y = v . e_f from the incoming flow's normal velocity U_f (the fluid's, without
    the structure's: the frame of forced-vibration Ce maps, :meth:`incoming`), (A/D,
    f_hat = f D / U_f, V) the estimate of :func:`vivjax._physics.response.estimate`
    (V = sqrt(2 <v_y^2>)) and the blend weight w = exp(-((A/D) / a_b)^2):

        F = w q sqrt(2) (CL sin(phi) e_L + CD' sin(2 phi) e_D)
            + (1 - w) q_f Ce(A/D, f_hat) v_y / sqrt(V^2 + (delta omega_St D)^2) e_f

    d phi / dt = 2 pi St U / D as :class:`StrouhalLift`; at A/D = 0 (w = 1) the force is
    exactly the Strouhal lift, so a cylinder at rest is set vibrating. delta = 1e-3
    (:data:`vivjax._physics.response.REGULARISATION`) keeps the velocity normalisation
    finite at rest. State per segment: (phi, y, p1, p2, q1, q2). The estimator's A/D and
    f_hat are also passed to the drag and added-mass tables (:meth:`response_axes`).
    """

    excitation: AbstractCoefficient
    filter_cycles: Float[Array, ""]
    blend_amplitude: Float[Array, ""]
    initial_phase: Float[Array, " segments"]
    n_states: ClassVar[int] = 1 + N_ESTIMATOR_STATES
    supplies_response: ClassVar[bool] = True

    def initial_state(self, n_segments) -> Array:
        zeros = jnp.zeros((n_segments, N_ESTIMATOR_STATES), dtype=self.initial_phase.dtype)
        return jnp.concatenate([self.initial_phase[:, None], zeros], axis=-1)

    def response_axes(self, state, diameter, speed, strouhal) -> dict[str, Array]:
        """``dict(amplitude_ratio=A/D, frequency_ratio=f_hat)`` per segment; at rest
        (``state`` None) A/D = 0 and f_hat = St."""
        if state is None:
            return dict(amplitude_ratio=jnp.zeros_like(speed), frequency_ratio=strouhal)
        a, f_hat, _ = estimate(state[:, 1:], diameter, speed, strouhal)
        return dict(amplitude_ratio=a, frequency_ratio=f_hat)

    @staticmethod
    def incoming(flow: SegmentFlow) -> tuple[Array, Array, Array]:
        """Normal speed U and lift direction of the incoming flow (the fluid's velocity
        without the structure's), the frame in which forced-vibration Ce maps are defined;
        and the midpoint's cross-flow velocity v_y in that frame."""
        t, v = flow.tangent, flow.structure_velocity
        un = flow.normal_velocity + v - jnp.sum(v * t, axis=-1, keepdims=True) * t
        sq = jnp.sum(un * un, axis=-1)
        nz = sq > 0
        speed = jnp.where(nz, jnp.sqrt(jnp.where(nz, sq, 1.0)), 0.0)
        inv = jnp.where(nz, 1.0 / jnp.where(nz, speed, 1.0), 0.0)
        lift_dir = jnp.cross(t, un * inv[:, None])
        return speed, lift_dir, jnp.sum(v * lift_dir, axis=-1)

    def force(self, state, flow) -> Array:
        phi = state[:, 0]
        speed, lift_dir, vy = self.incoming(flow)
        a, f_hat, v_amp = estimate(state[:, 1:], flow.diameter, speed, flow.strouhal)
        w = jnp.exp(-((a / self.blend_amplitude) ** 2))
        # Re-independent: queried below the Re grid, i.e. at its first point (clamped)
        ce = self.excitation(jnp.zeros_like(a), amplitude_ratio=a, frequency_ratio=f_hat)
        unit = vy / jnp.sqrt(v_amp**2 + _velocity_floor(flow, speed))
        excite = ((1.0 - w) * _incoming_pressure_area(flow, speed) * ce * unit)[:, None] * lift_dir
        return w[:, None] * _shedding_force(flow, phi) + excite

    def state_rate(self, state, flow, structure_acceleration) -> Array:
        phase_rate = 2.0 * jnp.pi * flow.strouhal * flow.normal_speed / flow.diameter
        speed, _, vy = self.incoming(flow)
        rate = filter_rate(self.filter_cycles, flow.diameter, speed, flow.strouhal)
        est = estimator_rates(state[:, 1:], vy, rate)
        return jnp.concatenate([phase_rate[:, None], est], axis=-1)


class ModalResponseLift(AbstractLiftModel):
    """The response lift model with one excitation per response component
    (``lift_model.components = "modes"``; docs/lift_models.md, "response", and
    docs/theory.md, "Mode-tuned components").

    Per segment, K band-pass resonators tuned at the angular frequencies omega_k
    (``frequencies`` in Hz, the riser's wet cross-flow natural frequencies at the static
    state, :func:`vivjax._solvers.modes.with_lift_modes`) split the cross-flow velocity v_y
    (of the incoming-flow frame, :meth:`ResponseLift.incoming`) into components:

        u_k' = w_k,    w_k' = 2 r (v_y - w_k) - omega_k^2 u_k,    r = 1 / tau

    (tau = n_c D / (St U) as the estimator of :mod:`vivjax._physics.response`): w_k is v_y
    through H_k(s) = 2 r s / (s^2 + 2 r s + omega_k^2), unit gain and zero phase at omega_k,
    and u_k its time integral. The component's velocity amplitude and amplitude are
    V_k = sqrt(w_k^2 + omega_k^2 u_k^2) and A_k = V_k / omega_k (exact for a harmonic at
    omega_k); its reduced frequency f_hat_k = omega_k D / (2 pi U). With the total
    A = sqrt(sum_k A_k^2) and the blend weight w = exp(-((A/D) / a_b)^2):

        F = w q sqrt(2) (CL sin(phi) e_L + CD' sin(2 phi) e_D)
            + (1 - w) q_f sum_k Ce(A_k/D, f_hat_k) w_k / sqrt(V_k^2 + (delta omega_St D)^2) e_f

    State per segment: (phi, u_1, w_1, ..., u_K, w_K). Each component starts at
    A_k = ``seed_displacement`` with the random phase ``seed_phase`` (segments, K), which
    breaks the symmetry of a start with correlated shedding phases.
    """

    excitation: AbstractCoefficient
    filter_cycles: Float[Array, ""]
    blend_amplitude: Float[Array, ""]
    initial_phase: Float[Array, " segments"]
    frequencies: Float[Array, " components"]
    seed_phase: Float[Array, "segments components"]
    seed_displacement: Float[Array, " segments"]
    supplies_response: ClassVar[bool] = True

    @property
    def n_components(self) -> int:
        return self.frequencies.shape[0]

    #: 1 + 2 K (a property: K is the length of ``frequencies``)
    n_states: ClassVar[property] = property(lambda self: 1 + 2 * self.frequencies.shape[0])

    def initial_state(self, n_segments) -> Array:
        freq = self.frequencies
        if not isinstance(freq, jax.core.Tracer) and bool(jnp.any(jnp.isnan(freq))):
            from vivjax._errors import UserError

            raise UserError(
                "hydrodynamics.lift_model.components = 'modes': the component frequencies "
                "come from the modes at the static state; call "
                "vivjax.with_lift_modes(model, r_static) before the dynamics, or give "
                "hydrodynamics.lift_model.frequencies"
            )
        omega = 2.0 * jnp.pi * freq
        a = self.seed_displacement[:, None]
        u = a * jnp.sin(self.seed_phase)
        w = a * omega * jnp.cos(self.seed_phase)
        comp = jnp.stack([u, w], axis=-1).reshape(n_segments, -1)
        return jnp.concatenate([self.initial_phase[:, None], comp], axis=-1)

    def components(
        self, state, diameter, speed, strouhal
    ) -> tuple[Array, Array, Array, Array, Array, Array, Array]:
        """Per segment and component (segments, K): u_k, w_k, V_k, A_k / D, f_hat_k; and
        per segment the total A / D and the RMS frequency f_hat (at rest St)."""
        n = state.shape[0]
        comp = state[:, 1:].reshape(n, -1, 2)
        u, w = comp[..., 0], comp[..., 1]
        omega = 2.0 * jnp.pi * self.frequencies
        v2 = w * w + (omega * u) ** 2
        a2 = v2 / omega**2
        pos = v2 > 0
        v_amp = jnp.where(pos, jnp.sqrt(jnp.where(pos, v2, 1.0)), 0.0)
        a_k = v_amp / omega / diameter[:, None]
        flowing = speed > 0
        uu = jnp.where(flowing, speed, 1.0)
        f_hat_k = jnp.where(
            flowing[:, None],
            omega * diameter[:, None] / (2.0 * jnp.pi * uu[:, None]),
            strouhal[:, None],
        )
        sa2 = jnp.sum(a2, axis=-1)
        tot = sa2 > 0
        a_tot = jnp.where(tot, jnp.sqrt(jnp.where(tot, sa2, 1.0)), 0.0) / diameter
        eps = (REGULARISATION * diameter) ** 2
        omega_st = 2.0 * jnp.pi * strouhal * uu / diameter
        omega_rms = jnp.sqrt((jnp.sum(v2, axis=-1) + eps * omega_st**2) / (sa2 + eps))
        f_hat = jnp.where(flowing, omega_rms * diameter / (2.0 * jnp.pi * uu), strouhal)
        return u, w, v_amp, a_k, f_hat_k, a_tot, f_hat

    def response_axes(self, state, diameter, speed, strouhal) -> dict[str, Array]:
        """``dict(amplitude_ratio=A/D, frequency_ratio=f_hat)`` per segment: the total
        amplitude sqrt(sum A_k^2) / D and the variance-weighted RMS frequency
        f_hat^2 = sum A_k^2 f_hat_k^2 / sum A_k^2; at rest A/D = 0 and f_hat = St."""
        if state is None:
            return dict(amplitude_ratio=jnp.zeros_like(speed), frequency_ratio=strouhal)
        *_, a, f_hat = self.components(state, diameter, speed, strouhal)
        return dict(amplitude_ratio=a, frequency_ratio=f_hat)

    def force(self, state, flow) -> Array:
        phi = state[:, 0]
        speed, lift_dir, _ = ResponseLift.incoming(flow)
        _, w_k, v_k, a_k, f_hat_k, a, _ = self.components(
            state, flow.diameter, speed, flow.strouhal
        )
        w = jnp.exp(-((a / self.blend_amplitude) ** 2))
        # Re-independent: queried below the Re grid, i.e. at its first point (clamped)
        ce = self.excitation(jnp.zeros_like(a_k), amplitude_ratio=a_k, frequency_ratio=f_hat_k)
        norm = jnp.sqrt(v_k**2 + _velocity_floor(flow, speed)[:, None])
        coef = jnp.sum(ce * w_k / norm, axis=-1)
        excite = ((1.0 - w) * _incoming_pressure_area(flow, speed) * coef)[:, None] * lift_dir
        return w[:, None] * _shedding_force(flow, phi) + excite

    def state_rate(self, state, flow, structure_acceleration) -> Array:
        n = state.shape[0]
        phase_rate = 2.0 * jnp.pi * flow.strouhal * flow.normal_speed / flow.diameter
        speed, _, vy = ResponseLift.incoming(flow)
        rate = filter_rate(self.filter_cycles, flow.diameter, speed, flow.strouhal)
        comp = state[:, 1:].reshape(n, -1, 2)
        u, w = comp[..., 0], comp[..., 1]
        omega = 2.0 * jnp.pi * self.frequencies
        wdot = 2.0 * rate[:, None] * (vy[:, None] - w) - omega**2 * u
        rates = jnp.stack([w, wdot], axis=-1).reshape(n, -1)
        return jnp.concatenate([phase_rate[:, None], rates], axis=-1)


def component_seed_phases(
    n_segments: int, n_components: int, seed: int
) -> Float[Array, "segments components"]:
    """Random phases (segments, K) on [0, 2 pi) of the initial components of
    :class:`ModalResponseLift`, from the PRNG key ``seed`` folded with 1 (independent of
    the shedding phases of :func:`initial_phases`)."""
    key = jax.random.fold_in(jax.random.PRNGKey(seed), 1)
    return jax.random.uniform(
        key, (n_segments, n_components), dtype=jnp.float64, maxval=2.0 * jnp.pi
    )


class RecordLift(AbstractLiftModel):
    """A measured lift-coefficient record cl(t) applied at every segment (docs/lift_models.md,
    "record"):

        F_j = (1/2) rho D l |u_n|^2 cl_p(t + tau_j) e_L

    cl_p is the record linearly interpolated in time and periodic with the record's period
    T = N (t_N - t_1) / (N - 1) (N samples; the step from the last sample back to the
    first is one mean sample step, over which cl_p goes linearly from cl_N to cl_1), with
    the record's time counted from its first sample. ``force`` does not receive the time,
    so the state per segment is the record time s_j = t + tau_j: rate 1, initial value
    tau_j (``shift``, in [0, T); see :func:`record_shifts`).
    """

    times: Float[Array, " samples"]
    cl: Float[Array, " samples"]
    shift: Float[Array, " segments"]
    n_states: ClassVar[int] = 1

    @property
    def period(self) -> Float[Array, ""]:
        """T = N (t_N - t_1) / (N - 1) (s)."""
        n = self.times.shape[0]
        return (self.times[-1] - self.times[0]) * n / (n - 1)

    def coefficient(self, s) -> Array:
        """cl_p(s) at record times s (s since the first sample), periodic with T."""
        period = self.period
        t = jnp.concatenate([self.times - self.times[0], period[None]])
        cl = jnp.concatenate([self.cl, self.cl[:1]])
        return jnp.interp(jnp.mod(s, period), t, cl)

    def initial_state(self, n_segments) -> Array:
        return self.shift[:, None]

    def force(self, state, flow) -> Array:
        mag = _dynamic_pressure_area(flow) * self.coefficient(state[:, 0])
        return mag[:, None] * flow.lift_direction

    def state_rate(self, state, flow, structure_acceleration) -> Array:
        return jnp.ones_like(state)


def record_shifts(n_segments: int, period, seed: int, phases: str) -> Float[Array, " segments"]:
    """Time shifts tau_j (s) of :class:`RecordLift`: ``"correlated"`` all 0 (the whole riser
    sees the record in phase); ``"random"`` independent, uniform on [0, T) per segment from
    the PRNG key ``seed``."""
    if phases == "correlated":
        return jnp.zeros((n_segments,), dtype=jnp.float64)
    if phases == "random":
        key = jax.random.PRNGKey(seed)
        return jax.random.uniform(key, (n_segments,), dtype=jnp.float64, maxval=period)
    raise ValueError(f"phases = {phases!r}: allowed are 'random' and 'correlated'")


def solve_stiff(
    jac: Float[Array, "segments 2 2"], h, b: Float[Array, "segments 2"]
) -> Float[Array, "segments 2"]:
    """x = (I - h J)^-1 b per segment, in closed form for two states (the only stiff
    lift model, the wake oscillator, has two)."""
    if b.shape[-1] != 2:
        raise NotImplementedError(
            f"a stiff part with {b.shape[-1]} states per segment: "
            "the lift update solves 2 x 2 systems only"
        )
    a = jnp.eye(2, dtype=b.dtype) - h * jac
    det = a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0]
    x0 = (a[:, 1, 1] * b[:, 0] - a[:, 0, 1] * b[:, 1]) / det
    x1 = (a[:, 0, 0] * b[:, 1] - a[:, 1, 0] * b[:, 0]) / det
    return jnp.stack([x0, x1], axis=-1)


def lift_predictor(w, g, jac, h) -> Array:
    """Predicted lift state at t + h from w, its rate g and stiff part J at t.

    Without J (None) explicit Euler, w + h g. With J linearly implicit Euler,
    w + h (I - h J)^-1 g, which stays bounded for any h when J is dissipative."""
    if jac is None:
        return w + h * g
    return w + h * solve_stiff(jac, h, g)


def lift_corrector(w, w_pred, g0, g1, jac1, h) -> Array:
    """Lift state at t + h: the trapezoidal rule with J taken implicitly.

    Without J, Heun: w + h/2 (g0 + g1). With J1 (at the predicted state w_pred, where g1
    was evaluated), the stiff part J1 w at the end of the step replaces its value at
    w_pred in g1:

        (I - h/2 J1) (w1 - w) = h/2 (g0 + g1 + J1 (w - w_pred)),

    second order like Heun (w1 - w_pred = O(h^2)) and, on the linear part, the trapezoidal
    rule: A-stable, no amplitude error on an undamped oscillator."""
    if jac1 is None:
        return w + 0.5 * h * (g0 + g1)
    b = g0 + g1 + jnp.einsum("sij,sj->si", jac1, w - w_pred)
    return w + 0.5 * h * solve_stiff(jac1, 0.5 * h, b)
