"""``predict_viv``: the frequency-domain VIV prediction of a model at its static state.

:func:`build_problem` evaluates everything that the static state and the modes fix (the
current along the riser, the cross-flow part of each candidate mode, the modal masses, the
bending stress of each mode per metre of amplitude) as concrete arrays; the balance,
competition and damage of :func:`vivjax.viv._response.viv_response` are pure jax functions
of them and of the coefficients, so ``jax.grad`` reaches the Ce and Ca entries, the
structural damping ratio and the current scale (at fixed static shape and mode shapes).
Equations and conventions: docs/viv.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from vivjax._physics.builtin_tables import excitation_table
from vivjax._physics.coefficients import CoefficientTable
from vivjax._physics.hydrodynamics import flow_inclination, normal_part, segment_flow
from vivjax._physics.waves import NoWaves
from vivjax._precision import require_x64
from vivjax._solvers.modes import Modes, _modes_model, solve_modes
from vivjax.post._fatigue_config import FatigueConfig
from vivjax.viv._balance import Coefficients, ModeShapes, Segments
from vivjax.viv._response import COMPETITION, VIVProblem, viv_response

#: modal structural damping ratio used when neither the caller nor the config gives one
DEFAULT_DAMPING_RATIO = 0.005
#: a mode is cross-flow when this share of its modal mass moves cross-flow
CROSS_FLOW_SHARE = 0.4
#: the directions of a prediction: cross-flow (lift) and in-line (the flow's)
DIRECTIONS = ("cross_flow", "in_line")
#: SHEAR7-style time sharing: modes with a power ratio of at least this share the time
DEFAULT_CUTOFF = 0.7


def _unit(v, fallback):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(n > 1e-12, v / np.where(n > 1e-12, n, 1.0), fallback)


def _axis_grid(table, axis: str, what: str):
    if not isinstance(table, CoefficientTable) or axis not in table.axes:
        raise ValueError(f"{what} must be a table with the axis {axis!r}")
    return np.asarray(table.grids[table.axes.index(axis)])


def excitation_band(excitation) -> tuple[float, float]:
    """(f_lo, f_hi): the range of Ce's frequency grid where Ce(0, f_hat) > 0."""
    grid = _axis_grid(excitation, "frequency_ratio", "the excitation Ce")
    _axis_grid(excitation, "amplitude_ratio", "the excitation Ce")
    ce0 = np.asarray(
        excitation(np.zeros_like(grid), amplitude_ratio=np.zeros_like(grid), frequency_ratio=grid)
    )
    if not np.any(ce0 > 0):
        return (math.nan, math.nan)
    return float(grid[ce0 > 0].min()), float(grid[ce0 > 0].max())


def model_excitation(model) -> CoefficientTable:
    """Ce of the model's response lift model, or the built-in ``"synthetic"`` table."""
    ce = getattr(model.lift_model, "excitation", None)
    return ce if ce is not None else excitation_table("synthetic")


def _full_current_time(model) -> float:
    ramp = getattr(model.environment.current, "ramp", None)
    return float(np.max(np.asarray(ramp))) if ramp is not None else 0.0


def _segment_flow(model, r):
    """Per-segment U, cross-flow direction, inclination at full current (no waves), the
    wet fraction and at-rest Ca of the modes (t = 0), and the in-line direction."""
    still = eqx.tree_at(lambda m: m.environment.waves, model, NoWaves())
    zero = jnp.zeros_like(r)
    flow, extras = segment_flow(still, _full_current_time(model), r, zero)
    _, extras0 = segment_flow(model, 0.0, r, zero)
    t = np.asarray(flow.tangent)
    u = np.asarray(flow.normal_speed)
    un = np.asarray(flow.normal_velocity)
    ref = un[np.argmax(u)] if u.max() > 0 else np.array([1.0, 0.0, 0.0])
    fb = _unit(np.cross(t, normal_part(jnp.asarray(t), jnp.asarray(ref))), np.array([0, 1, 0]))
    e = np.where((u > 0)[:, None], np.asarray(flow.lift_direction), np.asarray(fb))
    # in-line: the flow's direction; in still water the normal part of the fastest one's
    e_still = _unit(np.asarray(normal_part(jnp.asarray(t), jnp.asarray(ref))), np.array([1, 0, 0]))
    e_il = np.where((u > 0)[:, None], np.asarray(flow.drag_direction), e_still)
    incl = np.asarray(
        flow_inclination(flow.normal_speed, jnp.linalg.norm(extras["tangential_velocity"], axis=-1))
    )
    return (
        u,
        _unit(e, np.array([0.0, 1.0, 0.0])),
        incl,
        np.asarray(extras0["wet"]),
        np.asarray(extras0["added_mass_normal"]),
        _unit(e_il, np.array([1.0, 0.0, 0.0])),
    )


@dataclass
class VIVPrediction:
    """A prediction (NumPy arrays) with the problem and coefficients it came from.

    ``modes`` the index of each candidate in the :class:`~vivjax._solvers.modes.Modes` it was
    picked from; ``response`` the dict of :func:`vivjax.viv._response.viv_response`;
    ``dominant`` the candidate (position in ``modes``) of largest power input, None without
    a response; ``critical`` (arc_length m, theta rad, life years, damage_per_year) or None;
    ``cross_flow_share`` the share of each candidate's modal mass that moves in
    ``direction`` (``"cross_flow"`` or ``"in_line"``); ``inline`` the in-line prediction
    (None: cross-flow only), with which ``critical`` is that of the summed damage.
    """

    problem: VIVProblem
    coefficients: Coefficients
    modes: np.ndarray
    frequency_rest: np.ndarray
    cross_flow_share: np.ndarray
    arc_segments: np.ndarray
    arc_joints: np.ndarray
    theta: np.ndarray
    speed: np.ndarray
    response: dict
    dominant: int | None
    critical: dict | None
    band: tuple[float, float]
    excitation_source: str = ""
    settings: dict = field(default_factory=dict)
    direction: str = "cross_flow"
    inline: VIVPrediction | None = None

    @property
    def damage_per_year(self) -> np.ndarray | None:
        """(J, P) 1/year: the cross-flow damage, plus the in-line one with ``inline``
        (None without a fatigue config)."""
        d = self.response.get("damage_per_year")
        if d is None or self.inline is None:
            return d
        return d + self.inline.response["damage_per_year"]

    def log10_critical_life(
        self, coefficients: Coefficients | None = None, inline_coefficients=None
    ) -> jax.Array:
        """log10 of the life (years) at the critical point for ``coefficients`` (default:
        those of the prediction), a jax scalar to differentiate: ``jax.grad`` of it with
        respect to a :class:`~vivjax.viv._balance.Coefficients` gives d log10(life) / d every
        Ce and Ca entry, the damping ratio and the current scale, at this prediction's
        static state and mode shapes (:func:`vivjax.viv._response.log10_critical_life`).
        With an in-line prediction, of the summed damage, ``inline_coefficients`` those of
        the in-line part (default: the prediction's)."""
        from vivjax.viv._response import log10_critical_life, viv_response

        coef = self.coefficients if coefficients is None else coefficients
        if self.inline is None:
            return log10_critical_life(self.problem, coef)
        il = self.inline.coefficients if inline_coefficients is None else inline_coefficients
        d = (
            viv_response(self.problem, coef)["damage_per_year"]
            + viv_response(self.inline.problem, il)["damage_per_year"]
        )
        return -jnp.log10(self.problem.dff * jnp.max(d))


def _joint_unit_bending(model, r, shapes, n_points, section):
    """Bending stress amplitude (K, J, P) Pa and curvature amplitude (K, J) 1/m per metre
    of the node displacements ``shapes`` (K, nodes, 3), by central differences of the
    wall-fixed joint moments of ``vivjax post`` (linear in the amplitude to round-off),
    and the joints' arc lengths."""
    from vivjax.post._hot_spots import hot_spot_bending
    from vivjax.post._stresses import bending_stress

    eps = 1e-4 * float(np.mean(np.asarray(model.section.length)))
    r = np.asarray(r)
    pair = np.concatenate([r + eps * shapes, r - eps * shapes])
    unit_ei = eqx.tree_at(
        lambda m: m.section.bending_stiffness, model, jnp.ones_like(model.section.bending_stiffness)
    )
    moment, arc, _ = hot_spot_bending(model, pair, r)
    kappa, _, _ = hot_spot_bending(unit_ei, pair, r)
    k = shapes.shape[0]
    dm = (moment[:k] - moment[k:]) / (2 * eps)
    dk = (kappa[:k] - kappa[k:]) / (2 * eps)
    stress = np.abs(np.asarray(bending_stress(dm, section, n_points)))
    return stress, np.linalg.norm(dk, axis=-1), arc


@eqx.filter_jit
def _in_band(ce, band, freq, diameter, speeds, excited):
    def one(u):
        moving = u > 0
        fhat = jnp.where(moving, freq[:, None] * diameter / jnp.where(moving, u, 1.0), jnp.inf)
        inside = moving & (fhat >= band[0]) & (fhat <= band[1]) & (excited > 0)
        q = jnp.where(inside, fhat, band[0])
        zero = jnp.zeros(q.shape)
        ce0 = ce(zero, amplitude_ratio=zero, frequency_ratio=q)
        u_max = jnp.max(u)
        f_cap = jnp.where(u_max > 0, band[1] * u_max / jnp.min(diameter), 0.0)
        return (freq > 0) & (freq <= f_cap) & jnp.any(inside & (ce0 > 0), axis=-1)

    return jax.vmap(one)(speeds)


def candidate_bands(ce, band, freq, diameter, speeds, excited=None) -> np.ndarray:
    """(P, K) bool: mode k is in the excitation band of speed profile p: f_k <=
    f_hi U_max / D_min and somewhere f_hat = f_k D / U(s) lies in [f_lo, f_hi] with
    Ce(0, f_hat) > 0 (on a segment the flow can excite). ``speeds`` (P, S) m/s."""
    speeds = np.atleast_2d(np.asarray(speeds, dtype=float))
    if not np.isfinite(band[1]) or freq.size == 0:
        return np.zeros((speeds.shape[0], freq.size), dtype=bool)
    exc = np.ones(speeds.shape[1]) if excited is None else np.asarray(excited, dtype=float)
    out = _in_band(
        ce,
        jnp.asarray(band, dtype=float),
        jnp.asarray(freq, dtype=float),
        jnp.asarray(diameter, dtype=float),
        jnp.asarray(speeds),
        jnp.asarray(exc),
    )
    return np.asarray(out)


def build_problem(
    model,
    r_static,
    *,
    modes: Modes | None = None,
    excitation=None,
    fatigue: FatigueConfig | None = None,
    competition: str = "dominant",
    cutoff: float = DEFAULT_CUTOFF,
    ca_iterations: int | None = None,
    profile_speeds=None,
    direction: str = "cross_flow",
) -> tuple[VIVProblem, Coefficients, dict]:
    """(VIVProblem, Coefficients without damping, info dict) of the candidate modes.

    ``direction`` ``"cross_flow"`` (the lift direction t x e_D) or ``"in_line"`` (the flow's
    direction e_D): the modes whose modal mass moves at least 40 % that way, their shapes
    projected on it, with ``excitation`` the Ce or the in-line Ce_IL table.

    ``profile_speeds`` (P, S): normal current speeds of several profiles (same heading as
    the model's current); the modes are then the union of every profile's candidates and
    ``info["active"]`` (P, K) says which are candidates of which profile (default: the
    model's own current, one profile)."""
    from vivjax.post._stresses import pipe_section, uniform_pipe_wall

    if competition not in COMPETITION:
        raise ValueError(f"competition = {competition!r}: choose one of {COMPETITION}")
    ce = model_excitation(model) if excitation is None else excitation
    band = excitation_band(ce)
    a_grid = _axis_grid(ce, "amplitude_ratio", "the excitation Ce")
    f_grid = _axis_grid(ce, "frequency_ratio", "the excitation Ce")
    r = jnp.asarray(r_static)
    sec = model.section
    d = np.asarray(sec.outer_diameter)
    if direction not in DIRECTIONS:
        raise ValueError(f"direction = {direction!r}: choose one of {DIRECTIONS}")
    u, e_cf, incl, wet, ca0, e_il = _segment_flow(model, r)
    e = e_cf if direction == "cross_flow" else e_il
    lift_excitation = getattr(model, "lift_excitation", None)
    excited = None if lift_excitation is None else (np.asarray(lift_excitation) > 0) * 1.0
    speeds = u[None] if profile_speeds is None else np.atleast_2d(np.asarray(profile_speeds))
    if modes is None:
        u_top = speeds.max()
        f_cap = band[1] * u_top / d.min() if u_top > 0 and np.isfinite(band[1]) else 0.0
        modes = solve_modes(_modes_model(model), r, count=3 * model.n_nodes) if f_cap > 0 else None
    l0 = np.asarray(sec.length)
    mass = (
        np.asarray(sec.mass_per_length)
        + np.asarray(model.fluid.density) * np.asarray(sec.inner_area)
    ) * l0
    added_unit = float(model.environment.water_density) * np.asarray(sec.outer_area) * l0 * wet
    seg = Segments(
        speed=jnp.asarray(u),
        diameter=jnp.asarray(d),
        length=jnp.asarray(l0 * wet),
        mass=jnp.asarray(mass),
        added_mass_unit=jnp.asarray(added_unit),
        ca_rest=jnp.asarray(ca0),
        inclination_deg=jnp.asarray(incl),
        water_density=model.environment.water_density,
        viscosity=model.environment.kinematic_viscosity,
        roughness=model.hydrodynamics.roughness,
        turbulence_intensity=model.hydrodynamics.turbulence_intensity,
        excited=None if excited is None else jnp.asarray(excited),
    )
    ca = model.hydrodynamics.added_mass_normal
    if ca_iterations is None:
        axes = getattr(ca, "axes", ())
        ca_iterations = 10 if ("amplitude_ratio" in axes or "frequency_ratio" in axes) else 1

    od, idm = uniform_pipe_wall(sec)  # the pipe wall, not a buoyancy module's diameter
    wall = 0.5 * (od - idm)
    corrosion = fatigue.corrosion_allowance if fatigue is not None else 0.0
    n_points = fatigue.n_points if fatigue is not None else 16
    section = pipe_section(od, wall, corrosion)

    picked: list[int] = []
    share_list: list[float] = []
    phis: list[np.ndarray] = []
    phi2s: list[np.ndarray] = []
    node_shapes: list[np.ndarray] = []
    in_band = np.zeros((speeds.shape[0], 0), dtype=bool)
    if modes is not None and len(modes.frequency):
        shapes = np.asarray(modes.shape)
        freq = np.asarray(modes.frequency)
        seg_mass = mass + ca0 * added_unit
        in_band = candidate_bands(ce, band, freq, d, speeds, excited)
        for k in range(len(freq)):
            if not in_band[:, k].any():
                continue
            s = shapes[k]
            left, right = np.sum(s[:-1] * e, axis=-1), np.sum(s[1:] * e, axis=-1)
            cf = 0.5 * np.sum(seg_mass * (left**2 + right**2))
            tot = 0.5 * np.sum(seg_mass * (np.sum(s[:-1] ** 2, -1) + np.sum(s[1:] ** 2, -1)))
            share = cf / tot if tot > 0 else 0.0
            mid = np.abs(0.5 * (left + right))
            if share < CROSS_FLOW_SHARE or mid.max() <= 0:
                continue
            # one of a pair of equal frequencies (a symmetric riser's two planes): the more
            # cross-flow one
            twin = [j for j, p in enumerate(picked) if abs(freq[p] / freq[k] - 1) < 1e-6]
            if twin:
                if share <= share_list[twin[0]]:
                    continue
                for lst in (picked, share_list, phis, phi2s, node_shapes):
                    lst.pop(twin[0])
            scale = 1.0 / mid.max()
            e_node = _unit(np.concatenate([e[:1], e[:-1] + e[1:], e[-1:]]), e[0])
            node_shape = np.sum(s * e_node, axis=-1)[:, None] * e_node * scale
            node_shapes.append(node_shape)
            picked.append(k)
            share_list.append(share)
            phis.append(mid * scale)
            phi2s.append(0.5 * (left**2 + right**2) * scale**2)
    k_n = len(picked)
    if k_n:
        stress, curv, arc = _joint_unit_bending(
            model, r, np.asarray(node_shapes), n_points, section
        )
    else:
        from vivjax._physics.structure import joint_arc_length

        arc = np.asarray(joint_arc_length(model))
        stress, curv = np.zeros((0, arc.size, n_points)), np.zeros((0, arc.size))
    nj = arc.size
    freq0 = np.asarray(modes.frequency)[picked] if k_n and modes is not None else np.zeros(0)
    omega0 = 2 * np.pi * freq0
    phi = np.asarray(phis).reshape(k_n, -1) if k_n else np.zeros((0, d.size))
    phi2 = np.asarray(phi2s).reshape(k_n, -1) if k_n else np.zeros((0, d.size))
    m_rest = np.sum((mass + ca0 * added_unit) * phi2, axis=-1)
    mode_shapes = ModeShapes(
        omega0=jnp.asarray(omega0),
        phi=jnp.asarray(phi),
        phi2=jnp.asarray(phi2),
        stiffness=jnp.asarray(omega0**2 * m_rest),
    )
    curve = fatigue.curve if fatigue is not None else None
    thickness = fatigue.thickness if fatigue is not None and fatigue.thickness else wall
    problem = VIVProblem(
        segments=seg,
        shapes=mode_shapes,
        stress_unit=jnp.asarray(np.asarray(stress).reshape(k_n, nj, n_points)),
        curvature_unit=jnp.asarray(np.asarray(curv).reshape(k_n, nj)),
        curve=curve,
        thickness=float(thickness),
        dff=fatigue.design_fatigue_factor if fatigue is not None else 1.0,
        scf=fatigue.scf if fatigue is not None else 1.0,
        competition=competition,
        cutoff=float(cutoff),
        ca_iterations=int(ca_iterations),
        fhat_still=float(f_grid[-1]),
        a_max_ratio=float(a_grid[-1]),
    )
    coef = Coefficients(
        excitation=ce,
        added_mass=ca,
        damping_ratio=jnp.asarray(DEFAULT_DAMPING_RATIO),
        speed_scale=jnp.asarray(1.0),
    )
    from vivjax.post._stresses import circumference_angles

    info = dict(
        modes=np.asarray(picked, dtype=int),
        frequency_rest=freq0,
        cross_flow_share=np.asarray(share_list),
        arc_joints=arc,
        arc_segments=0.5 * (np.asarray(model.arc_length)[1:] + np.asarray(model.arc_length)[:-1]),
        theta=np.asarray(circumference_angles(n_points)),
        speed=u,
        active=in_band[:, np.asarray(picked, dtype=int)],
        band=band,
        excitation_source=getattr(ce, "source", ""),
        direction=direction,
    )
    return problem, coef, info


def _damping_ratio(structural_damping_ratio: float) -> float:
    """The structural damping ratio as a float; ``ValueError`` unless finite and >= 0."""
    zeta = float(structural_damping_ratio)
    if not (math.isfinite(zeta) and zeta >= 0):
        raise ValueError(f"structural_damping_ratio = {zeta!r}: must be finite and >= 0")
    return zeta


def _damped_problem(
    model, r_static, zeta: float, **options
) -> tuple[VIVProblem, Coefficients, dict]:
    """:func:`build_problem` (``options`` its keyword arguments) with the modal damping
    ratio ``zeta`` of every mode placed in the coefficients."""
    problem, coef, info = build_problem(model, r_static, **options)
    coef = eqx.tree_at(lambda c: c.damping_ratio, coef, jnp.asarray(zeta))
    return problem, coef, info


def _settings(zeta: float, competition: str, cutoff: float, ca_iterations: int) -> dict:
    """The ``settings`` of a prediction: damping ratio, competition, cut-off, Ca iterations."""
    return dict(
        structural_damping_ratio=zeta,
        competition=competition,
        cutoff=float(cutoff),
        ca_iterations=ca_iterations,
    )


def _critical(dpy, info, dff) -> dict:
    """The joint and angle of the largest damage per year ``dpy`` (J, P), its life."""
    j, p = np.unravel_index(int(np.argmax(dpy)), dpy.shape)
    worst = float(dpy[j, p])
    return dict(
        arc_length=float(info["arc_joints"][j]),
        theta=float(info["theta"][p]),
        damage_per_year=worst,
        life=1.0 / (dff * worst) if worst > 0 else math.inf,
    )


def model_inline_excitation(model) -> CoefficientTable | None:
    """The Ce_IL table of the model's ``[hydrodynamics.inline]`` (None without one, or
    with ``excite`` off)."""
    inline = getattr(model, "inline", None)
    if inline is None or not inline.excite:
        return None
    return inline.excitation


def predict_viv(
    model,
    r_static,
    *,
    modes: Modes | None = None,
    excitation=None,
    structural_damping_ratio: float = DEFAULT_DAMPING_RATIO,
    fatigue: FatigueConfig | None = None,
    competition: str = "dominant",
    cutoff: float = DEFAULT_CUTOFF,
    ca_iterations: int | None = None,
    inline_excitation="model",
) -> VIVPrediction:
    """Frequency-domain VIV of ``model`` about its static state ``r_static`` (nodes, 3).

    - ``modes``: the wet modes at ``r_static`` (default: :func:`vivjax.solve_modes`, every
      mode up to f_hi U_max / D_min, f_hi the top of Ce's positive band at A/D = 0);
    - ``excitation``: the Ce(A/D, f_hat) table (default: the model's response lift model's
      ``excitation``, else the built-in ``"synthetic"``);
    - ``structural_damping_ratio``: modal ratio zeta of every mode (default 0.005);
    - ``fatigue``: the fatigue config of ``vivjax post`` (S-N curve, SCF, DFF, corrosion
      allowance, points around the section); without it no damage or life;
    - ``competition``: ``"dominant"`` or ``"time_sharing"`` (power ratio >= ``cutoff``);
    - ``ca_iterations``: fixed-point iterations of Ca(A/D, f_hat) and the frequency
      (default 10 for a Ca table with those axes, else 1);
    - ``inline_excitation``: the in-line Ce_IL(A/D, f_hat) table of an in-line prediction
      by the same rules on the in-line modes (``"model"``, the default: the model's
      ``[hydrodynamics.inline]`` table when it has one; None: cross-flow only). With it,
      ``inline`` holds the in-line prediction and ``critical`` is that of the summed
      damage (docs/viv.md, "In-line VIV").
    """
    require_x64()
    zeta = _damping_ratio(structural_damping_ratio)
    if isinstance(inline_excitation, str):
        if inline_excitation != "model":
            raise ValueError(
                f"inline_excitation = {inline_excitation!r}: a Ce_IL table, None or 'model'"
            )
        inline_excitation = model_inline_excitation(model)

    def one(direction, table, shapes):
        problem, coef, info = _damped_problem(
            model,
            r_static,
            zeta,
            modes=shapes,
            excitation=table,
            fatigue=fatigue,
            competition=competition,
            cutoff=cutoff,
            ca_iterations=ca_iterations,
            direction=direction,
        )
        res = {k: np.asarray(v) for k, v in jax.jit(viv_response)(problem, coef).items()}
        live = res["amplitude"] > 0
        dominant = int(np.argmax(np.where(live, res["power_in"], -np.inf))) if live.any() else None
        critical = (
            _critical(res["damage_per_year"], info, problem.dff)
            if "damage_per_year" in res
            else None
        )
        info.pop("active")
        return VIVPrediction(
            problem=problem,
            coefficients=coef,
            response=res,
            dominant=dominant,
            critical=critical,
            settings=_settings(zeta, competition, cutoff, problem.ca_iterations),
            **info,
        )

    if inline_excitation is not None and modes is None:
        modes = solve_modes(_modes_model(model), jnp.asarray(r_static), count=3 * model.n_nodes)
    pred = one("cross_flow", excitation, modes)
    if inline_excitation is None:
        return pred
    pred.inline = one("in_line", inline_excitation, modes)
    if pred.critical is not None:
        pred.critical = _critical(
            pred.damage_per_year,
            dict(arc_joints=pred.arc_joints, theta=pred.theta),
            pred.problem.dff,
        )
    return pred
