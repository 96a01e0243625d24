"""The response of all candidate modes, mode competition, stresses and damage (pure jax).

:func:`viv_response` takes a :class:`VIVProblem` (concrete arrays from the static state and
the modes, built by :func:`vivjax.viv._predict.build_problem`) and the
:class:`~vivjax.viv._balance.Coefficients` it is differentiated in, and returns every
quantity of the prediction as jax arrays; :func:`log10_critical_life` is the scalar to
differentiate. Mode competition (docs/viv.md):

- ``"dominant"``: the mode with the largest power input P_in,n = sum over its excitation
  zone of p_Ce l (at its own amplitude) responds alone;
- ``"time_sharing"``: every responding mode with a power ratio P_in,n / max_k P_in,k of at
  least ``cutoff`` responds alone for a fraction of the time tau_n = P_in,n / sum P_in
  over those modes, at its single-mode amplitude (the time-sharing rule of SHEAR7, J. K.
  Vandiver, SHEAR7 theory manual); damage rates add as sum tau_n d_n, mean squares as
  sum tau_n x_n^2.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from vivjax.post._fatigue import SECONDS_PER_YEAR, SNCurve
from vivjax.viv._balance import Coefficients, ModeShapes, Segments, powers, solve_amplitude
from vivjax.viv._damage import rayleigh_damage_rate

COMPETITION = ("dominant", "time_sharing")


class VIVProblem(eqx.Module):
    """Everything fixed by the static state and the modes.

    ``stress_unit`` (modes, joints, points): nominal bending stress amplitude (Pa) at the
    outer fibre per metre of modal amplitude; ``curvature_unit`` (modes, joints): curvature
    amplitude (1/m) per metre. Settings are static: the S-N ``curve`` (None: no damage),
    ``thickness`` of its correction (m), ``dff``, ``scf``, ``competition``, ``cutoff``,
    ``ca_iterations``, ``fhat_still`` (f_hat used where U = 0), ``a_max_ratio`` (top of the
    Ce amplitude grid) and ``bisection_steps``.
    """

    segments: Segments
    shapes: ModeShapes
    stress_unit: Float[Array, "modes joints points"]
    curvature_unit: Float[Array, "modes joints"]
    curve: SNCurve | None = eqx.field(static=True)
    thickness: float = eqx.field(static=True)
    dff: float = eqx.field(static=True)
    scf: float = eqx.field(static=True)
    competition: str = eqx.field(static=True)
    cutoff: float = eqx.field(static=True)
    ca_iterations: int = eqx.field(static=True)
    fhat_still: float = eqx.field(static=True)
    a_max_ratio: float = eqx.field(static=True)
    bisection_steps: int = eqx.field(static=True, default=64)


def _mode_solutions(problem: VIVProblem, coef: Coefficients, active=None):
    seg, sh = problem.segments, problem.shapes
    settings = (problem.ca_iterations, problem.fhat_still)
    if active is None:
        active = jnp.ones(sh.omega0.shape, dtype=bool)

    def one(phi, phi2, stiffness, omega0, on):
        amp, status = solve_amplitude(
            seg,
            phi,
            phi2,
            stiffness,
            omega0,
            coef,
            problem.a_max_ratio,
            settings,
            problem.bisection_steps,
        )
        amp = jnp.where(on, amp, 0.0)
        status = jnp.where(on, status, 0)
        p = powers(seg, phi, phi2, stiffness, omega0, coef, amp, settings)
        return amp, status, p

    return jax.vmap(one)(sh.phi, sh.phi2, sh.stiffness, sh.omega0, active)


def time_fractions(amplitude, power_in, competition: str, cutoff: float) -> Array:
    """tau_n of the competition rule (module docstring); all zero without a response."""
    live = amplitude > 0
    p = jnp.where(live, power_in, 0.0)
    top = jnp.max(p)
    any_live = top > 0
    if competition == "dominant":
        pick = jnp.argmax(jnp.where(live, power_in, -jnp.inf))
        return jnp.where(any_live, jax.nn.one_hot(pick, p.shape[0], dtype=p.dtype), 0.0)
    if competition == "time_sharing":
        ratio = p / jnp.where(any_live, top, 1.0)
        share = jnp.where(live & (ratio >= cutoff), p, 0.0)
        return share / jnp.where(any_live, jnp.sum(share), 1.0)
    raise ValueError(f"competition = {competition!r}: choose one of {COMPETITION}")


def viv_response(problem: VIVProblem, coef: Coefficients, active=None) -> dict:
    """Amplitudes, frequencies, powers, time fractions, RMS A/D, curvature, stress and
    damage of every candidate mode and of the competition rule (jax arrays).

    ``active`` (K,) bool: the modes that may respond (default all); the others are held at
    zero amplitude, as if they were not candidates (used by the sweeps over current
    profiles, whose modes are the union of every profile's candidates).

    Keys: ``amplitude`` (K,) m; ``status`` (K,) 0 none, 1 solved, 2 capped; ``omega`` (K,)
    rad/s at the amplitude; ``ad`` (K, S) amplitude A/D; ``zone`` (K, S); ``fhat`` (K, S);
    ``power_in``, ``power_out`` (K,) W (fluid damping and structural);
    ``power_in_segment`` (K, S) W; ``power_ratio``,
    ``time_fraction`` (K,); ``rms_ad`` (S,); ``rms_curvature`` (J,) 1/m; ``stress_rms``
    (J, P) Pa with the SCF; ``damage_rate`` (K, J, P) and ``damage_per_year`` (J, P) 1/year
    (with an S-N curve).
    """
    if problem.shapes.omega0.shape[0] == 0:
        return _no_modes(problem)
    amp, status, p = _mode_solutions(problem, coef, active)
    power_in = jnp.sum(p["excitation"], axis=-1)
    damping = jnp.sum(p["excitation"] - p["fluid"], axis=-1) + p["structural"]
    tau = time_fractions(amp, power_in, problem.competition, problem.cutoff)
    top = jnp.max(jnp.where(amp > 0, power_in, 0.0))
    ratio = jnp.where(amp > 0, power_in, 0.0) / jnp.where(top > 0, top, 1.0)
    ad = p["ad"]
    sigma = problem.scf * problem.stress_unit * amp[:, None, None] / jnp.sqrt(2.0)
    curv = problem.curvature_unit * amp[:, None] / jnp.sqrt(2.0)

    def rms(x, axes):
        ms = jnp.sum(tau.reshape((-1,) + (1,) * axes) * x**2, axis=0)
        return jnp.where(ms > 0, jnp.sqrt(jnp.where(ms > 0, ms, 1.0)), 0.0)

    out = dict(
        amplitude=amp,
        status=status,
        omega=p["omega"],
        ad=ad,
        zone=p["zone"],
        fhat=p["fhat"],
        power_in=power_in,
        power_in_segment=p["excitation"],
        power_out=damping,
        power_ratio=ratio,
        time_fraction=tau,
        rms_ad=rms(ad / jnp.sqrt(2.0), 1),
        rms_curvature=rms(curv, 1),
        stress_rms=rms(sigma, 2),
    )
    if problem.curve is not None:
        f = p["omega"] / (2.0 * jnp.pi)
        rate = rayleigh_damage_rate(sigma, f[:, None, None], problem.curve, problem.thickness)
        out["damage_rate"] = rate * SECONDS_PER_YEAR
        out["damage_per_year"] = jnp.sum(tau[:, None, None] * out["damage_rate"], axis=0)
    return out


def _no_modes(problem: VIVProblem) -> dict:
    """The response without candidate modes: nothing moves, no damage."""
    seg = problem.segments.speed.shape[0]
    nj, n_points = problem.stress_unit.shape[1:]
    zero = jnp.zeros(0)
    out = dict(
        amplitude=zero,
        status=jnp.zeros(0, dtype=int),
        omega=zero,
        ad=jnp.zeros((0, seg)),
        zone=jnp.zeros((0, seg), dtype=bool),
        fhat=jnp.zeros((0, seg)),
        power_in=zero,
        power_in_segment=jnp.zeros((0, seg)),
        power_out=zero,
        power_ratio=zero,
        time_fraction=zero,
        rms_ad=jnp.zeros(seg),
        rms_curvature=jnp.zeros(nj),
        stress_rms=jnp.zeros((nj, n_points)),
    )
    if problem.curve is not None:
        out["damage_rate"] = jnp.zeros((0, nj, n_points))
        out["damage_per_year"] = jnp.zeros((nj, n_points))
    return out


def log10_critical_life(problem: VIVProblem, coef: Coefficients) -> Array:
    """log10 of the life (years) at the critical point, -log10(DFF max d), the largest
    damage per year d over the joints and points (inf without damage)."""
    d = jnp.max(viv_response(problem, coef)["damage_per_year"])
    return -jnp.log10(problem.dff * d)
