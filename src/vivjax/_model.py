"""The riser model as pytrees: section, boundary conditions, loads, fluid and the whole model.

Everything numeric is a JAX array leaf, so a model can be vmapped over any numeric field
(``eqx.tree_at`` swaps one in, ``jax.vmap`` batches it). Anything that changes shapes or
control flow (segment count, which ends are clamped, the tension-only switch, the lift
model) is a static field, and so are two switches that leave out forces the config sets
to zero (``section.damped``, ``fluid.flowing``; :func:`with_switches` sets them). The
calibratable hydrodynamic coefficients live in their own sub-module :class:`Hydrodynamics`,
so that ``eqx.partition`` can send gradients only there.

Numbering (docs/theory.md, "Discretisation"): N segments, N + 1 nodes from the bottom end
(node 0) to the top end (node N); segment j joins nodes j and j + 1; joint i is node i for
1 <= i <= N - 1, and a clamped end adds a joint at that end against the clamp direction.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float

from vivjax._physics.coefficients import AbstractCoefficient
from vivjax._physics.current import AbstractCurrent
from vivjax._physics.inline import InlineVIV
from vivjax._physics.lift import AbstractLiftModel
from vivjax._physics.motion import AbstractMotion
from vivjax._physics.waves import AbstractWaves


class Section(eqx.Module):
    """Per-segment section and material properties (all arrays of shape (segments,)).

    ``mass_per_length`` is the structure alone; the contents are in :class:`InternalFluid`.
    ``outer_diameter`` is the diameter the water sees (drag, added mass, buoyancy, external
    pressure); ``pipe_diameter``, where given, is the outer diameter of the pipe wall when
    it differs (a zone of buoyancy modules, config ``riser.zones``), used for the wall area
    and the bending fibre of the stresses; None: the wall's outer diameter is
    ``outer_diameter``.
    ``axial_damping`` C (N s) gives the axial damping force C d(strain)/dt;
    ``bending_damping`` c_b (N m s, per joint) gives the moment c_b d(kappa_b)/dt.
    ``damped`` (static) switches the damping forces on; the builder sets it false when
    both damping ratios are zero, so the right-hand side skips them. Switch it on
    (:func:`with_switches`) before giving an undamped model non-zero damping coefficients;
    :func:`check_switches` catches the omission where the values are concrete.
    """

    length: Float[Array, " segments"]
    outer_diameter: Float[Array, " segments"]
    inner_diameter: Float[Array, " segments"]
    mass_per_length: Float[Array, " segments"]
    axial_stiffness: Float[Array, " segments"]
    bending_stiffness: Float[Array, " segments"]
    youngs_modulus: Float[Array, " segments"]
    axial_damping: Float[Array, " segments"]
    bending_damping: Float[Array, " joints"]
    pipe_diameter: Float[Array, " segments"] | None = None
    tension_only: bool = eqx.field(static=True, default=False)
    damped: bool = eqx.field(static=True, default=True)

    @property
    def outer_area(self) -> Float[Array, " segments"]:
        return 0.25 * jnp.pi * self.outer_diameter**2

    @property
    def inner_area(self) -> Float[Array, " segments"]:
        return 0.25 * jnp.pi * self.inner_diameter**2

    @property
    def wall_diameter(self) -> Float[Array, " segments"]:
        """Outer diameter of the pipe wall (m): ``pipe_diameter``, else ``outer_diameter``."""
        return self.outer_diameter if self.pipe_diameter is None else self.pipe_diameter

    @property
    def wall_area(self) -> Float[Array, " segments"]:
        if self.pipe_diameter is None:
            return self.outer_area - self.inner_area
        return 0.25 * jnp.pi * self.pipe_diameter**2 - self.inner_area


class InternalFluid(eqx.Module):
    """Conveyed fluid: density (kg/m3), volume flow rate (m3/s, bottom to top) and the
    internal pressure at the two ends (Pa), linear in arc length between them.

    ``density`` is a scalar, or one value per segment (segments,) where zones of the
    riser hold other contents (config ``riser.zones``).

    ``flowing`` (static) switches the internal-flow forces on; the builder sets it false
    when the flow rate is zero, so the right-hand side skips them (forces that vanish but
    whose derivatives would still be taken: with them skipped, the batched reverse pass
    takes about 0.91 of its time at 100 segments). Switch it on (:func:`with_switches`) before
    giving a model built without flow a non-zero ``flow_rate``; :func:`check_switches`
    catches the omission where the values are concrete.
    """

    density: Float[Array, ""] | Float[Array, " segments"]
    flow_rate: Float[Array, ""]
    pressure_bottom: Float[Array, ""]
    pressure_top: Float[Array, ""]
    flowing: bool = eqx.field(static=True, default=True)


class Boundary(eqx.Module):
    """Constraints and elastic supports.

    ``fixed[i, k]`` marks node i, axis k as prescribed: its position is
    ``anchor[i, k]`` plus the end motion for the end nodes. A node is prescribed in all
    three axes or in none (``fixed[i]`` all equal): the node-wise mass solve
    (:class:`vivjax._physics.node_mass.NodeMass`) does not couple free and prescribed axes of one
    node. Clamped ends add a rotational
    spring between the end segment and ``clamp_direction`` (the unit tangent leaving the
    end, pointing into the riser). Elastic supports are linear springs and dampers per axis
    from node i to the fixed point ``support_anchor[i]``.
    """

    fixed: Bool[Array, "nodes 3"]
    anchor: Float[Array, "nodes 3"]
    bottom_motion: AbstractMotion
    top_motion: AbstractMotion
    bottom_clamp_direction: Float[Array, 3]
    top_clamp_direction: Float[Array, 3]
    support_stiffness: Float[Array, "nodes 3"]
    support_damping: Float[Array, "nodes 3"]
    support_anchor: Float[Array, "nodes 3"]
    point_loads: Float[Array, "nodes 3"]
    bottom_clamped: bool = eqx.field(static=True, default=False)
    top_clamped: bool = eqx.field(static=True, default=False)

    def __check_init__(self):
        try:
            fixed = np.asarray(self.fixed)
        except (TypeError, jax.errors.TracerArrayConversionError):
            return  # traced (built under a transform): checked where it was concrete
        if fixed.ndim == 2 and not (fixed.all(axis=1) | ~fixed.any(axis=1)).all():
            rows = np.flatnonzero(fixed.any(axis=1) & ~fixed.all(axis=1)).tolist()
            raise ValueError(
                f"Boundary.fixed: nodes {rows} are prescribed in some axes only; a node is "
                "prescribed in all three axes or in none (use an elastic support with a "
                "large stiffness on one axis instead)"
            )


class Soil(eqx.Module):
    """Non-linear vertical soil of the hyperbolic model of Randolph and Quiggin (2009)
    (docs/seabed.md): undrained shear strength s_u(z) = ``shear_strength`` +
    ``strength_gradient`` z (Pa, z the penetration), bearing factor
    N_c = ``bearing_a`` (z/D)^``bearing_b``, normalised maximum stiffness K_max
    (``max_stiffness``), suction ratio f_suc (``suction_ratio``), suction decay distance
    lambda_suc (``suction_decay``, diameters) and re-penetration offset lambda_rep
    (``repenetration_offset``, a fraction of the largest uplift)."""

    shear_strength: Float[Array, ""]
    strength_gradient: Float[Array, ""]
    max_stiffness: Float[Array, ""]
    bearing_a: Float[Array, ""]
    bearing_b: Float[Array, ""]
    suction_ratio: Float[Array, ""]
    suction_decay: Float[Array, ""]
    repenetration_offset: Float[Array, ""]


class Seabed(eqx.Module):
    """Seabed plane through (0, 0, -water_depth) with upward unit ``normal`` (None: flat,
    the normal +z): a normal spring-damper per unit contact length (or the non-linear
    ``soil``, None: linear) and a regularised Coulomb friction, smooth below
    ``friction_velocity`` (m/s), with coefficient ``friction`` (lateral, and axial unless
    ``friction_axial`` is given). The None fields are the pytree's structure: the forces
    skip what they switch off (docs/seabed.md). With a soil, ``stiffness`` is the bound
    :func:`vivjax._physics.seabed.soil_stiffness_bound` (for the step bounds only)."""

    stiffness: Float[Array, ""]
    damping: Float[Array, ""]
    friction: Float[Array, ""]
    friction_velocity: Float[Array, ""]
    friction_axial: Float[Array, ""] | None = None
    normal: Float[Array, " 3"] | None = None
    soil: Soil | None = None


class Environment(eqx.Module):
    """Water, gravity, current, waves and seabed. ``water_density = 0`` is a riser in air."""

    water_depth: Float[Array, ""]
    water_density: Float[Array, ""]
    kinematic_viscosity: Float[Array, ""]
    gravity: Float[Array, ""]
    current: AbstractCurrent
    waves: AbstractWaves
    seabed: Seabed


class Hydrodynamics(eqx.Module):
    """The calibratable hydrodynamic coefficients: each a constant or a table of Re.

    Drag and added mass act normal to a segment except ``drag_tangential``.
    ``lift`` is the RMS lift coefficient, ``fluctuating_drag`` the RMS fluctuating drag
    coefficient; ``strouhal`` the Strouhal number. ``roughness`` (k/D) and
    ``turbulence_intensity`` are passed to tables that have those axes, as is each
    segment's inclination (the angle of the segment axis from normal to the relative flow,
    0 degrees in normal flow, 90 along the axis). ``drag_factor`` multiplies the normal
    drag (1, or the finite-length reduction factor of DNV-RP-C205 as digitised in the MSS
    toolbox, docs/references.md#finite-length-drag-factor; config ``aspect_ratio``).
    """

    drag_normal: AbstractCoefficient
    drag_tangential: AbstractCoefficient
    added_mass_normal: AbstractCoefficient
    lift: AbstractCoefficient
    fluctuating_drag: AbstractCoefficient
    strouhal: AbstractCoefficient
    roughness: Float[Array, ""]
    turbulence_intensity: Float[Array, ""]
    drag_factor: Float[Array, ""]


class StructuralDamping(eqx.Module):
    """Structural damping given per mode or as Rayleigh coefficients (config
    ``riser.damping``): ``modal`` zeta applied to every mode, ``alpha`` (1/s) and ``beta``
    (s) of C = alpha M + beta K, both about the static state.

    ``matrix`` is the dense damping matrix (N s/m) over the node DOFs flattened node by
    node (3 (N + 1) square), zero on the prescribed DOFs, which
    :func:`vivjax._solvers.modes.with_structural_damping` assembles from the stiffness and
    mass at the static state (:mod:`vivjax._physics.damping`); None until then, and the
    dynamics refuse a model whose matrix is missing. ``modal``, ``alpha`` and ``beta``
    stay as leaves for the step bounds (:func:`vivjax._solvers.verlet.damping_rate_bound`);
    the forces use the matrix only.
    """

    modal: Float[Array, ""]
    alpha: Float[Array, ""]
    beta: Float[Array, ""]
    matrix: Float[Array, "dofs dofs"] | None = None


class Model(eqx.Module):
    """A complete riser model: a pytree whose numeric leaves can be vmapped or differentiated.

    ``structural_damping`` is None without modal or Rayleigh damping (the right-hand side
    then skips it: the switch is the pytree's structure, static like ``section.damped``).
    ``lift_excitation`` (segments,), where given, multiplies the lift model's force on each
    segment: 0 on the segments of a zone without excitation (config ``riser.zones``,
    ``lift_model = "none"``: strakes), 1 elsewhere; None: every segment is excited. It
    multiplies the in-line excitation of ``inline`` too.
    ``inline`` is the in-line VIV model (:class:`vivjax._physics.inline.InlineVIV`, config
    ``hydrodynamics.inline``) with its states in ``State.inline``; None: no in-line
    excitation and no drag amplification.
    """

    section: Section
    fluid: InternalFluid
    boundary: Boundary
    environment: Environment
    hydrodynamics: Hydrodynamics
    lift_model: AbstractLiftModel
    structural_damping: StructuralDamping | None = None
    lift_excitation: Float[Array, " segments"] | None = None
    inline: InlineVIV | None = None

    @property
    def n_segments(self) -> int:
        return self.section.length.shape[0]

    @property
    def n_nodes(self) -> int:
        return self.n_segments + 1

    @property
    def arc_length(self) -> Float[Array, " nodes"]:
        """Unstretched arc length of each node from node 0 (m)."""
        return jnp.concatenate([jnp.zeros(1), jnp.cumsum(self.section.length)])


def _concrete(x):
    """``x`` as a NumPy array, or None when it is traced (under jit, vmap or grad)."""
    try:
        return np.asarray(x)
    except (TypeError, jax.errors.TracerArrayConversionError):
        return None


def check_switches(model: Model) -> None:
    """Raise ``ValueError`` when a static switch that skips forces contradicts the values:
    ``section.damped`` false with non-zero damping coefficients, or ``fluid.flowing``
    false with a non-zero flow rate (a model built without them, then changed with
    ``eqx.tree_at``). Traced values (a model built or changed under a transform) cannot
    be checked here: there the switches are the caller's responsibility."""
    sec, fl = model.section, model.fluid
    switches = (
        (
            "section.damped",
            sec.damped,
            "damped",
            "damping",
            {
                "section.axial_damping": (sec.axial_damping, "N s"),
                "section.bending_damping": (sec.bending_damping, "N m s"),
            },
        ),
        (
            "fluid.flowing",
            fl.flowing,
            "flowing",
            "internal-flow",
            {"fluid.flow_rate": (fl.flow_rate, "m3/s")},
        ),
    )
    for switch, on, keyword, forces, fields in switches:
        for name, (x, unit) in fields.items():
            value = None if on else _concrete(x)
            if value is not None and np.any(value != 0):
                largest = " (largest entry)" if value.ndim else ""
                raise ValueError(
                    f"{name} = {float(np.max(np.abs(value))):.6g} {unit}{largest} in a model "
                    f"built with {switch} false, which skips the {forces} forces: switch "
                    f"them on with vivjax._model.with_switches(model, {keyword}=True), or "
                    "keep the value at zero"
                )


def with_switches(
    model: Model,
    *,
    damped: bool | None = None,
    flowing: bool | None = None,
    structural_damping: bool | None = None,
) -> Model:
    """``model`` with the static force switches ``section.damped`` and ``fluid.flowing``
    set (None keeps one as it is). Static fields are not pytree leaves, so
    ``eqx.tree_at`` cannot set them; this rebuilds the two sub-modules instead.
    ``structural_damping=True`` gives a model without modal or Rayleigh damping a zero
    :class:`StructuralDamping` (its matrix still to be assembled), so that it has the
    structure of models with it."""
    section, fluid = model.section, model.fluid
    if damped is not None:
        section = dataclasses.replace(section, damped=bool(damped))
    if flowing is not None:
        fluid = dataclasses.replace(fluid, flowing=bool(flowing))
    model = eqx.tree_at(lambda m: (m.section, m.fluid), model, (section, fluid))
    if structural_damping and model.structural_damping is None:
        zero = jnp.zeros((), dtype=model.section.length.dtype)
        model = dataclasses.replace(
            model, structural_damping=StructuralDamping(modal=zero, alpha=zero, beta=zero)
        )
    return model
