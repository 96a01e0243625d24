"""Stresses around the pipe section: axial, biaxial bending, Lame hoop and radial, von Mises.

What lives here:

- :func:`pipe_section`: the stress cross-section of a pipe, thinned at the outer surface by
  a corrosion allowance;
- :func:`axial_stress`, :func:`circumference_angles`, :func:`bending_stress`,
  :func:`longitudinal_stress` (axial + bending, with a stress concentration factor on its
  dynamic part), :func:`lame_stresses`, :func:`von_mises_stress` and :func:`pipe_stresses`
  (all of them at once);
- :func:`joint_bending`: the biaxial curvature and bending moment at each joint of a riser
  from its node positions, in a section frame (e1, e2) per joint.

Sign conventions. Tension and tensile stress are positive. The section frame at a joint is
(e1, e2, t) right-handed, t the joint tangent; a point of the wall sits at
c (cos theta e1 + sin theta e2), theta measured from e1 towards e2. A bending moment is a
vector M = M1 e1 + M2 e2 (right-hand rule), the longitudinal stress it makes at that point
is sigma = p . (t x M) / I (Euler-Bernoulli), that is

    sigma_b(theta) = (c / I) (M1 sin theta - M2 cos theta) = (|M| c / I) cos(theta - theta0),
    theta0 = atan2(M1, -M2),

largest in tension on the outside of the bend. All functions are jax.numpy, work in the
dtype of their inputs (float64 with ``jax_enable_x64``), broadcast over leading axes (time,
joint) and are differentiable. SI units: m, N, N m, Pa.

This module imports only jax, NumPy (the wall check) and :mod:`vivjax._physics.structure`
(``cross``, ``safe_norm``).
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from vivjax._physics.structure import cross, safe_norm


class PipeSection(NamedTuple):
    """Radii (m) of the wall that carries stress; ``outer_radius`` already corroded."""

    outer_radius: float
    inner_radius: float

    @property
    def wall_thickness(self) -> float:
        """t = r_o - r_i (m)."""
        return self.outer_radius - self.inner_radius

    @property
    def area(self) -> float:
        """A = pi (r_o^2 - r_i^2) (m^2)."""
        return jnp.pi * (self.outer_radius**2 - self.inner_radius**2)

    @property
    def second_moment(self) -> float:
        """I = pi (r_o^4 - r_i^4) / 4 (m^4)."""
        return 0.25 * jnp.pi * (self.outer_radius**4 - self.inner_radius**4)


class WallChangesError(ValueError):
    """The stresses around the section need one pipe wall for the whole riser."""


def uniform_pipe_wall(section) -> tuple[float, float]:
    """(D_o, D_i) of the pipe wall of a model's ``Section``: its ``wall_diameter`` (not a
    buoyancy zone's hydrodynamic diameter) and ``inner_diameter``, the same on every
    segment; :class:`WallChangesError` (one line) where a zone changes them."""
    od, idm = np.broadcast_arrays(
        np.asarray(section.wall_diameter, float), np.asarray(section.inner_diameter, float)
    )
    if np.ptp(od) > 1e-12 * od.max() or np.ptp(idm) > 1e-12 * max(idm.max(), 1.0):
        raise WallChangesError(
            f"the pipe wall changes along the riser (outer diameter {od.min():g} to "
            f"{od.max():g} m, inner {idm.min():g} to {idm.max():g} m); the stresses around "
            "the section need one wall for the whole riser (zones may change the "
            "hydrodynamic diameter, masses, contents and coefficients)"
        )
    return float(od.flat[0]), float(idm.flat[0])


def joint_pipe_walls(section, pairs) -> tuple[np.ndarray, np.ndarray]:
    """(D_o, D_i) per joint (J,) of a model's ``Section`` for the joints' segment ``pairs``
    (J, 2): the pipe wall (``wall_diameter``, ``inner_diameter``; not a buoyancy zone's
    hydrodynamic diameter) of the joint's two segments, and where a zone boundary gives
    them different walls, the one with the smaller steel area pi (D_o^2 - D_i^2) / 4: the
    larger axial and bending stress of the two sides of the weld."""
    pairs = np.asarray(pairs, dtype=int)
    n = np.asarray(section.length).size
    od = np.broadcast_to(np.asarray(section.wall_diameter, float), (n,))
    idm = np.broadcast_to(np.asarray(section.inner_diameter, float), (n,))
    area = od**2 - idm**2
    side = np.where(area[pairs[:, 1]] < area[pairs[:, 0]], pairs[:, 1], pairs[:, 0])
    return od[side].copy(), idm[side].copy()


def pipe_section(outer_diameter, wall_thickness, corrosion_allowance=0.0) -> PipeSection:
    """The section for stresses: r_o = D_o / 2 - t_corr, r_i = D_o / 2 - t.

    The corrosion allowance t_corr thins the wall at its outer surface, as riser codes do
    for the stress check (e.g. DNV-OS-F201, where the thickness for stresses is the nominal
    one less the corrosion allowance); the inner radius stays nominal. Axial, bending,
    hoop and radial stresses are all computed on this thinned wall.
    """
    ro = 0.5 * outer_diameter - corrosion_allowance
    ri = 0.5 * outer_diameter - wall_thickness
    try:
        bad = not (0.0 <= float(ri) < float(ro))
    except (TypeError, jax.errors.ConcretizationTypeError):  # traced: checked by the caller
        bad = False
    if bad:
        raise ValueError(
            f"pipe_section: need 0 <= inner radius < outer radius, got r_i = {ri}, "
            f"r_o = {ro} (D_o = {outer_diameter}, t = {wall_thickness}, "
            f"t_corr = {corrosion_allowance})"
        )
    return PipeSection(ro, ri)


def axial_stress(wall_tension, section: PipeSection) -> Array:
    """sigma_a = T_w / A_wall (Pa): the wall tension, which carries the end-cap pressure load."""
    return jnp.asarray(wall_tension) / section.area


def circumference_angles(n_points: int = 16) -> Array:
    """theta_k = 2 pi k / n (rad), k = 0 .. n - 1, from e1 towards e2."""
    if n_points < 8:
        raise ValueError(f"circumference_angles: n_points = {n_points}, need at least 8")
    return 2.0 * jnp.pi * jnp.arange(n_points, dtype=float) / n_points


def _fibre_radius(section: PipeSection, fibre: str):
    if fibre == "outer":
        return section.outer_radius
    if fibre == "inner":
        return section.inner_radius
    raise ValueError(f"fibre = {fibre!r}: choose 'outer' or 'inner'")


@partial(jax.jit, static_argnames=("n_points", "fibre"))
def bending_stress(moment, section: PipeSection, n_points: int = 16, fibre: str = "outer") -> Array:
    """sigma_b(theta) = (c / I) (M1 sin theta - M2 cos theta) (Pa), shape (..., n_points).

    ``moment`` (..., 2) holds (M1, M2) in N m, the components of the bending moment vector on
    the section frame (e1, e2); c is the outer (or inner) radius. Euler-Bernoulli beam
    bending, sigma = p . (t x M) / I for a point p of the wall (module docstring).
    """
    moment = jnp.asarray(moment)
    theta = circumference_angles(n_points)
    c = _fibre_radius(section, fibre)
    m1, m2 = moment[..., 0:1], moment[..., 1:2]
    return (c / section.second_moment) * (m1 * jnp.sin(theta) - m2 * jnp.cos(theta))


@partial(jax.jit, static_argnames=("n_points", "fibre", "scf", "time_axis"))
def longitudinal_stress(
    wall_tension,
    moment,
    section: PipeSection,
    n_points: int = 16,
    fibre: str = "outer",
    scf: float = 1.0,
    time_axis: int = 0,
) -> Array:
    """sigma_L = sigma_mean + SCF (sigma - sigma_mean), sigma = T_w / A + sigma_b(theta) (Pa).

    Shape (..., n_points). The stress concentration factor multiplies the dynamic part of
    the axial + bending stress, its fluctuation about the mean over ``time_axis``; the mean
    itself is kept. Stress ranges, and so rainflow counts and fatigue damage, are SCF times
    the nominal ones. With ``scf == 1`` no mean is taken and the inputs need no time axis.
    """
    sigma = axial_stress(wall_tension, section)[..., None] + bending_stress(
        moment, section, n_points, fibre
    )
    if scf == 1.0:
        return sigma
    axis = time_axis if time_axis >= 0 else time_axis - 1
    mean = jnp.mean(sigma, axis=axis, keepdims=True)
    return mean + scf * (sigma - mean)


def lame_stresses(p_internal, p_external, section: PipeSection, radius) -> tuple[Array, Array]:
    """Hoop and radial stress (Pa) at ``radius`` of a thick-walled cylinder (Lame).

        sigma_theta = A + B / r^2,   sigma_r = A - B / r^2,
        A = (p_i r_i^2 - p_o r_o^2) / (r_o^2 - r_i^2),
        B = (p_i - p_o) r_i^2 r_o^2 / (r_o^2 - r_i^2)

    (Timoshenko and Goodier, *Theory of Elasticity*, 3rd ed., sec. 28), so sigma_r = -p_i at
    r_i and -p_o at r_o. Pressures in Pa (absolute or both gauge: only their difference and
    the external one matter), broadcast with each other. Returns (hoop, radial).
    """
    ri2, ro2 = section.inner_radius**2, section.outer_radius**2
    p_i, p_o = jnp.asarray(p_internal), jnp.asarray(p_external)
    a = (p_i * ri2 - p_o * ro2) / (ro2 - ri2)
    b = (p_i - p_o) * ri2 * ro2 / (ro2 - ri2)
    r2 = radius**2
    return a + b / r2, a - b / r2


def von_mises_stress(longitudinal, hoop, radial) -> Array:
    """sigma_vm = sqrt(((s_L - s_h)^2 + (s_h - s_r)^2 + (s_r - s_L)^2) / 2) (Pa).

    The three stresses are taken as principal: shear from torsion and transverse shear is
    not included.
    """
    sl, sh, sr = longitudinal, hoop, radial
    return jnp.sqrt(0.5 * ((sl - sh) ** 2 + (sh - sr) ** 2 + (sr - sl) ** 2))


@partial(jax.jit, static_argnames=("n_points", "scf", "time_axis"))
def pipe_stresses(
    wall_tension,
    moment,
    section: PipeSection,
    p_internal=0.0,
    p_external=0.0,
    n_points: int = 16,
    scf: float = 1.0,
    time_axis: int = 0,
) -> dict:
    """All stresses (Pa) at ``n_points`` around the outer and inner surface of the wall.

    ``wall_tension`` (...), ``moment`` (..., 2) in the section frame, pressures broadcast
    with ``wall_tension``. Keys, each (..., n_points) except ``theta`` (n_points,) and
    ``axial`` (...):

    - ``axial``: T_w / A; ``bending_outer``, ``bending_inner``: sigma_b(theta);
    - ``hoop_outer``, ``hoop_inner``, ``radial_outer``, ``radial_inner``: Lame;
    - ``von_mises_outer``, ``von_mises_inner``: from the nominal axial + bending, hoop and
      radial stresses (no SCF);
    - ``fatigue_outer``, ``fatigue_inner``: :func:`longitudinal_stress` with the SCF, the
      history to count for fatigue.
    """
    theta = circumference_angles(n_points)
    out = dict(theta=theta, axial=axial_stress(wall_tension, section))
    p_i = jnp.asarray(p_internal)[..., None]
    p_o = jnp.asarray(p_external)[..., None]
    for fibre in ("outer", "inner"):
        sb = bending_stress(moment, section, n_points, fibre)
        sl = out["axial"][..., None] + sb
        hoop, radial = lame_stresses(p_i, p_o, section, _fibre_radius(section, fibre))
        hoop, radial = jnp.broadcast_to(hoop, sl.shape), jnp.broadcast_to(radial, sl.shape)
        out[f"bending_{fibre}"] = sb
        out[f"hoop_{fibre}"] = hoop
        out[f"radial_{fibre}"] = radial
        out[f"von_mises_{fibre}"] = von_mises_stress(sl, hoop, radial)
        out[f"fatigue_{fibre}"] = longitudinal_stress(
            wall_tension, moment, section, n_points, fibre, scf, time_axis
        )
    return out


class JointBending(NamedTuple):
    """Bending at the joints 1 .. N - 1 of a riser, each array (..., N - 1, ...)."""

    tangent: jnp.ndarray  # (..., J, 3) unit joint tangent t (bisector of t1 and t2)
    e1: jnp.ndarray  # (..., J, 3) section axis e1
    e2: jnp.ndarray  # (..., J, 3) section axis e2 = t x e1
    curvature_vector: jnp.ndarray  # (..., J, 3) kappa_b / l_j (1/m), global axes
    curvature: jnp.ndarray  # (..., J) |kappa_b| / l_j (1/m)
    curvature_section: jnp.ndarray  # (..., J, 2) curvature vector on (e1, e2) (1/m)
    moment: jnp.ndarray | None  # (..., J, 2) EI kappa_b / l_j on (e1, e2) (N m)


def _unit(v):
    return v / jnp.where(safe_norm(v) > 0, safe_norm(v), 1.0)[..., None]


def _transport(v, a, b):
    """Rotate ``v`` by the smallest rotation that takes unit vector ``a`` to unit vector ``b``
    (Rodrigues with w = a x b, c = a . b):  R v = v + w x v + w x (w x v) / (1 + c).
    Smooth in a and b everywhere except a = -b; R a = b and R keeps lengths and angles."""
    w = cross(a, b)
    c = jnp.sum(a * b, axis=-1)[..., None]
    return v + cross(w, v) + cross(w, cross(w, v)) / (1.0 + c)


def _bisector_tangents(r):
    d = r[..., 1:, :] - r[..., :-1, :]
    t = _unit(d)
    return d, t[..., :-1, :], t[..., 1:, :]


def _reference_axis(tj, reference, fallback):
    """e1 from a global direction: the part of ``reference`` normal to ``tj``, normalised,
    or of ``fallback`` where that part is shorter than 1e-8."""

    def normal_part(v):
        v = jnp.asarray(v, dtype=tj.dtype)
        return v - jnp.sum(v * tj, axis=-1)[..., None] * tj

    ref, fb = normal_part(reference), normal_part(fallback)
    use_ref = safe_norm(ref) > 1e-8
    return _unit(jnp.where(use_ref[..., None], ref, fb))


@partial(jax.jit, static_argnames=("reference", "fallback"))
def joint_bending(
    r,
    segment_length,
    bending_stiffness=None,
    reference=(0.0, 0.0, 1.0),
    fallback=(1.0, 0.0, 0.0),
    static=None,
) -> JointBending:
    """Biaxial curvature and moment at each joint from node positions ``r`` (..., N + 1, 3).

    Nodes are numbered from the bottom; joint i (1 <= i <= N - 1) is node i, between
    segments i - 1 and i with unit tangents t1 and t2. The curvature binormal of discrete
    elastic rods (Bergou et al. 2008)

        kappa_b = 2 (t1 x t2) / (1 + t1 . t2),   kappa = |kappa_b| / l_i,

    with l_i = (s_{i-1} + s_i) / 2 the mean of the two adjacent unstretched segment lengths
    s (``segment_length``, a scalar or (N,), e.g. ``length / segments``), so
    kappa = 2 tan(phi / 2) / l_i for a turn phi. This is the formula of
    :func:`vivjax._physics.structure.curvature_binormal` on its interior joints, computed
    from positions alone (no model, no clamp joints). The moment vector is
    EI_i kappa_b / l_i (N m; ``bending_stiffness`` EI, a scalar or (N,)), with
    EI_i = l_i / (s_{i-1} / (2 EI_{i-1}) + s_i / (2 EI_i)), the two half segments in series
    as in :func:`vivjax._physics.structure.joint_stiffness` (EI itself for a uniform riser);
    it is None when EI is not given.

    Section frame, t = (t1 + t2) / |t1 + t2| the joint tangent and e2 = t x e1:

    - with ``static`` (N + 1, 3), the node positions of a reference shape (normally the
      static equilibrium), the frame is fixed to the pipe wall: e1 is the reference
      shape's e1 (built from ``reference`` as below) carried to the current tangent by the
      smallest rotation that takes the reference tangent t_s to t (parallel transport,
      R v = v + w x v + w x (w x v) / (1 + t_s . t), w = t_s x t). The model has no torsion,
      so a point at angle theta stays the same point of the wall however the joint sways;
      this is the frame to count fatigue in;
    - without it, e1 is the part of ``reference`` (global +z) normal to t, normalised, and
      the part of ``fallback`` (+x) where that is shorter than 1e-8 (a vertical joint).
      That frame turns with the direction of each joint's tilt: on a near-vertical joint a
      point at angle theta moves around the wall as the pipe sways.

    kappa_b is normal to both tangents and so lies in the (e1, e2) plane.
    """
    r = jnp.asarray(r)
    d, t1, t2 = _bisector_tangents(r)
    kb = 2.0 * cross(t1, t2) / (1.0 + jnp.sum(t1 * t2, axis=-1))[..., None]
    n_seg = d.shape[-2]
    l0 = jnp.broadcast_to(jnp.asarray(segment_length, dtype=r.dtype), (n_seg,))
    lj = 0.5 * (l0[:-1] + l0[1:])
    kvec = kb / lj[:, None]
    tj = _unit(t1 + t2)
    if static is None:
        e1 = _reference_axis(tj, reference, fallback)
    else:
        _, s1, s2 = _bisector_tangents(jnp.asarray(static, dtype=r.dtype))
        ts = _unit(s1 + s2)
        e1 = _unit(_transport(_reference_axis(ts, reference, fallback), ts, tj))
    e2 = cross(tj, e1)
    ksec = jnp.stack([jnp.sum(kvec * e1, axis=-1), jnp.sum(kvec * e2, axis=-1)], axis=-1)
    moment = None
    if bending_stiffness is not None:
        ei = jnp.broadcast_to(jnp.asarray(bending_stiffness, dtype=r.dtype), (n_seg,))
        ei_joint = lj / (0.5 * l0[:-1] / ei[:-1] + 0.5 * l0[1:] / ei[1:])
        moment = ei_joint[:, None] * ksec
    return JointBending(tj, e1, e2, kvec, safe_norm(kvec), ksec, moment)
