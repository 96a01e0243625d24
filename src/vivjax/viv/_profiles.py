"""The frequency-domain VIV prediction over many current profiles, and its long-term damage.

:func:`predict_viv_profiles` evaluates :func:`vivjax.viv._predict.predict_viv` for P current
profiles at one static state and one set of wet modes: the profiles change the normal
current speed U(s) along the riser (and the flow's inclination), not the static shape,
the mode shapes or the cross-flow direction (the profiles flow towards the model's
current heading). The candidate modes are the union of every profile's candidates; each
profile's own candidates are its ``active`` modes, the others held at zero amplitude, so
each profile's result is that of ``predict_viv`` on the model with that current. The
response of all profiles is one compiled, vmapped program.

Long-term damage (Miner's sum over the profiles, each acting for the fraction p_i of the
time; the probabilities sum to 1):

    D_LT(s, theta) = sum_i p_i d_i(s, theta)        (1/year)
    life = 1 / (DFF max_{s, theta} D_LT)            (years)

with the critical location the joint and angle of the largest D_LT. Equations:
docs/viv.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from vivjax._physics.current import AbstractCurrent, DepthProfileCurrent
from vivjax._physics.hydrodynamics import flow_inclination, segment_flow
from vivjax._physics.waves import NoWaves
from vivjax._precision import require_x64
from vivjax.viv._predict import (
    DEFAULT_CUTOFF,
    DEFAULT_DAMPING_RATIO,
    _critical,
    _damped_problem,
    _damping_ratio,
    _full_current_time,
    _settings,
)
from vivjax.viv._response import viv_response

#: the probabilities of the profiles must sum to 1 within this
PROBABILITY_TOLERANCE = 1e-6


class ScaledCurrent(AbstractCurrent):
    """``scale`` times the velocity of ``base`` (a current profile scaled in speed)."""

    base: AbstractCurrent
    scale: jax.Array

    @property
    def ramp(self) -> object | None:
        """The start-up ramp of ``base`` (None without one)."""
        return getattr(self.base, "ramp", None)

    def velocity(self, t, x) -> jax.Array:
        return self.scale * self.base.velocity(t, x)


@dataclass
class VIVProfiles:
    """The prediction for P current profiles (NumPy arrays).

    Per profile: ``probability`` (P,), ``speed`` (P, S) m/s, ``active`` (P, K) the
    candidate modes of each profile, ``response`` the dict of
    :func:`vivjax.viv._response.viv_response` with a leading profile axis, ``dominant``
    (P,) the candidate of largest power input (-1 without response), ``critical_life``,
    ``critical_arc_length``, ``critical_theta`` (P,). Combined: ``damage_per_year`` (J, P)
    the probability-weighted sum of the profiles' damage rates, ``critical`` (arc_length,
    theta, damage_per_year, life) of it; both None without a fatigue config.
    """

    problem: object
    coefficients: object
    probability: np.ndarray
    names: list
    modes: np.ndarray
    frequency_rest: np.ndarray
    cross_flow_share: np.ndarray
    arc_segments: np.ndarray
    arc_joints: np.ndarray
    theta: np.ndarray
    speed: np.ndarray
    active: np.ndarray
    response: dict
    dominant: np.ndarray
    critical_life: np.ndarray | None
    critical_arc_length: np.ndarray | None
    critical_theta: np.ndarray | None
    damage_per_year: np.ndarray | None
    critical: dict | None
    band: tuple[float, float]
    excitation_source: str = ""
    settings: dict = field(default_factory=dict)


def check_probabilities(probability) -> np.ndarray:
    """The probabilities as an array; ValueError (one line) unless they are >= 0 and sum
    to 1 within :data:`PROBABILITY_TOLERANCE`."""
    p = np.asarray(probability, dtype=float).reshape(-1)
    if p.size == 0 or not np.all(np.isfinite(p)) or np.any(p < 0):
        raise ValueError(f"probabilities = {p.tolist()}: need one finite value >= 0 per profile")
    total = math.fsum(p.tolist())
    if abs(total - 1.0) > PROBABILITY_TOLERANCE:
        raise ValueError(
            f"probabilities sum to {total:.10g}: they must sum to 1 within "
            f"{PROBABILITY_TOLERANCE:g}"
        )
    return p


def stack_currents(currents) -> AbstractCurrent:
    """One current pytree with a leading profile axis from a list of currents of the same
    kind; :class:`DepthProfileCurrent` tables of different lengths are padded (the last
    level repeated 1 m further down: the same profile, constant beyond its end)."""
    currents = list(currents)
    if all(isinstance(c, DepthProfileCurrent) for c in currents):
        n = max(int(np.asarray(c.depths).size) for c in currents)

        def pad(c):
            d, sp, h = (np.asarray(x, dtype=float) for x in (c.depths, c.speeds, c.headings))
            k = n - d.size
            extra = d[-1] + np.arange(1, k + 1, dtype=float)
            return DepthProfileCurrent(
                depths=jnp.asarray(np.concatenate([d, extra])),
                speeds=jnp.asarray(np.concatenate([sp, np.full(k, sp[-1])])),
                headings=jnp.asarray(np.concatenate([h, np.full(k, h[-1])])),
                ramp=jnp.asarray(c.ramp, dtype=float),
            )

        currents = [pad(c) for c in currents]
    return jax.tree_util.tree_map(lambda *x: jnp.stack([jnp.asarray(v) for v in x]), *currents)


def _flow_one(model, t, r, current):
    m = eqx.tree_at(lambda m: m.environment.current, model, current)
    flow, extras = segment_flow(m, t, r, jnp.zeros_like(r))
    incl = flow_inclination(
        flow.normal_speed, jnp.linalg.norm(extras["tangential_velocity"], axis=-1)
    )
    return flow.normal_speed, incl


@eqx.filter_jit
def _scaled_flows(model, t, r, base, scales):
    return jax.vmap(lambda s: _flow_one(model, t, r, ScaledCurrent(base, s)))(scales)


@eqx.filter_jit
def _current_flows(model, t, r, currents):
    return eqx.filter_vmap(lambda c: _flow_one(model, t, r, c))(currents)


def profile_flows(model, r_static, currents: AbstractCurrent) -> tuple[np.ndarray, np.ndarray]:
    """Normal speed U (P, S) m/s and inclination (P, S) deg of each segment at full
    current (waves left out) for the stacked ``currents``, as ``predict_viv`` evaluates
    them for one current (one vmapped program)."""
    still = eqx.tree_at(lambda m: m.environment.waves, model, NoWaves())
    t = jnp.asarray(_full_current_time(model), dtype=float)
    r = jnp.asarray(r_static)
    if isinstance(currents, ScaledCurrent):  # the base is shared, the scales are mapped
        u, incl = _scaled_flows(still, t, r, currents.base, currents.scale)
    else:
        u, incl = _current_flows(still, t, r, currents)
    return np.asarray(u), np.asarray(incl)


def _response_all(problem, coef, speeds, inclinations, active):
    def one(u, incl, on):
        seg = eqx.tree_at(lambda s: (s.speed, s.inclination_deg), problem.segments, (u, incl))
        return viv_response(eqx.tree_at(lambda p: p.segments, problem, seg), coef, on)

    return jax.vmap(one)(speeds, inclinations, active)


#: the vmapped response of every profile (one compiled program per problem shape)
response_all = jax.jit(_response_all)


def _chunked_response(problem, coef, speeds, incl, active, chunk: int) -> dict:
    """:data:`response_all` over the profiles in chunks of ``chunk`` (NumPy arrays)."""
    n = speeds.shape[0]
    chunk = max(1, min(int(chunk), n))
    parts = []
    for start in range(0, n, chunk):
        idx = np.minimum(np.arange(start, start + chunk), n - 1)  # the last chunk padded
        out = response_all(
            problem,
            coef,
            jnp.asarray(speeds[idx]),
            jnp.asarray(incl[idx]),
            jnp.asarray(active[idx]),
        )
        keep = min(chunk, n - start)
        parts.append({k: np.asarray(v)[:keep] for k, v in out.items()})
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def predict_viv_profiles(
    model,
    r_static,
    profiles,
    probability,
    *,
    names=None,
    modes=None,
    excitation=None,
    structural_damping_ratio: float = DEFAULT_DAMPING_RATIO,
    fatigue=None,
    competition: str = "dominant",
    cutoff: float = DEFAULT_CUTOFF,
    ca_iterations: int | None = None,
    chunk_profiles: int = 64,
) -> VIVProfiles:
    """:func:`~vivjax.viv._predict.predict_viv` of ``model`` about ``r_static`` for P
    current profiles, and the long-term damage with the profiles' ``probability`` (P,).

    ``profiles``: a 1-D array of factors on the speed of the model's current, or a list of
    currents (:class:`~vivjax._physics.current.AbstractCurrent` of one kind, flowing
    towards the model's current heading). The static state ``r_static``, the ``modes``
    (default: :func:`vivjax.solve_modes` at ``r_static``) and the at-rest added mass are
    shared by every profile. The profiles are evaluated ``chunk_profiles`` at a time by
    one compiled program (the last chunk padded), which bounds the memory of the
    (profiles, modes, joints, points) stress and damage arrays. Other arguments as
    ``predict_viv``.
    """
    require_x64()
    p = check_probabilities(probability)
    if isinstance(profiles, list | tuple) and profiles and isinstance(profiles[0], AbstractCurrent):
        currents = stack_currents(profiles)
        n = len(profiles)
    else:
        scale = np.asarray(profiles, dtype=float).reshape(-1)
        if not np.all(np.isfinite(scale)) or np.any(scale < 0):
            raise ValueError(f"profile scales = {scale.tolist()}: must be finite and >= 0")
        currents = ScaledCurrent(model.environment.current, jnp.asarray(scale))
        n = scale.size
    if n != p.size:
        raise ValueError(f"{n} profiles but {p.size} probabilities: give one per profile")
    zeta = _damping_ratio(structural_damping_ratio)
    speeds, incl = profile_flows(model, r_static, currents)
    problem, coef, info = _damped_problem(
        model,
        r_static,
        zeta,
        modes=modes,
        excitation=excitation,
        fatigue=fatigue,
        competition=competition,
        cutoff=cutoff,
        ca_iterations=ca_iterations,
        profile_speeds=speeds,
    )
    active = info.pop("active")
    res = _chunked_response(problem, coef, speeds, incl, active, chunk_profiles)
    live = res["amplitude"] > 0
    dominant = np.where(
        live.any(axis=-1),
        np.argmax(np.where(live, res["power_in"], -np.inf), axis=-1) if live.size else -1,
        -1,
    ).astype(int)
    crit_life = crit_arc = crit_theta = combined = critical = None
    if "damage_per_year" in res:
        dpy = res["damage_per_year"]  # (P, J, points)
        flat = dpy.reshape(n, -1)
        worst = flat.max(axis=-1, initial=0.0)
        j, q = np.unravel_index(np.argmax(flat, axis=-1), dpy.shape[1:])
        with np.errstate(divide="ignore"):
            crit_life = np.where(worst > 0, 1.0 / (problem.dff * worst), np.inf)
        crit_arc = info["arc_joints"][j]
        crit_theta = info["theta"][q]
        combined = np.tensordot(p, dpy, axes=1)
        critical = _critical(combined, info, problem.dff)
    speed = info.pop("speed")
    del speed  # the config's own current; the profiles' are ``speeds``
    info.pop("direction")  # cross-flow only
    return VIVProfiles(
        problem=problem,
        coefficients=coef,
        probability=p,
        names=list(names) if names is not None else [f"profile {i}" for i in range(n)],
        speed=speeds,
        active=active,
        response=res,
        dominant=dominant,
        critical_life=crit_life,
        critical_arc_length=crit_arc,
        critical_theta=crit_theta,
        damage_per_year=combined,
        critical=critical,
        settings=_settings(zeta, competition, cutoff, problem.ca_iterations),
        **info,
    )
