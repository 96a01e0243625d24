"""The riser's section per segment from the validated ``riser`` table and its zones.

Section properties of a hollow circular pipe (unless overridden in the config):
A_w = pi/4 (D_o^2 - D_i^2), I = pi/64 (D_o^4 - D_i^4), m = rho_s A_w, EA = E A_w, EI = E I.

Zones (``[[riser.zones]]``) fill the per-segment arrays over their arc-length ranges with
their own section and contents (:func:`segment_properties`); the segments outside every
zone keep the riser's own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SegmentProperties", "joint_mean", "node_index", "segment_properties", "zones_give"]


def node_index(spec, n_segments: int) -> int:
    """The node of a config's ``node`` key: ``"top"`` (N), ``"bottom"`` (0) or an index."""
    if spec == "top":
        return n_segments
    if spec == "bottom":
        return 0
    return int(spec)


@dataclass(frozen=True)
class SegmentProperties:
    """Per-segment section properties of a riser with its zones (NumPy arrays (segments,)):
    outer (hydrodynamic) and pipe diameters, inner diameter, Young's modulus, structural
    mass per length, EA, EI, contents density, and ``zone`` (-1 outside every zone, else
    the index in ``riser.zones``)."""

    hydrodynamic_diameter: np.ndarray
    outer_diameter: np.ndarray
    inner_diameter: np.ndarray
    youngs_modulus: np.ndarray
    mass_per_length: np.ndarray
    axial_stiffness: np.ndarray
    bending_stiffness: np.ndarray
    contents_density: np.ndarray
    zone: np.ndarray


def _pipe(od, idm, e, rho, m_s=None, ea=None, ei=None):
    """Mass per length, EA and EI of a hollow circular pipe, the given ones kept."""
    wall = 0.25 * np.pi * (od**2 - idm**2)
    inertia = np.pi / 64.0 * (od**4 - idm**4)
    return (
        rho * wall if m_s is None else m_s,
        e * wall if ea is None else ea,
        e * inertia if ei is None else ei,
    )


def segment_properties(riser: dict) -> SegmentProperties:
    """The per-segment properties of the validated ``riser`` table and its zones.

    A zone's outer and inner diameter, Young's modulus, wall density and contents default to
    the riser's. Its mass per length (EA, EI) is the zone's key where given; else the
    riser's own value where the zone keeps the inputs it is derived from (outer and inner
    diameter and density; for EA and EI the diameters and Young's modulus), else computed
    from the zone's pipe. The hydrodynamic diameter defaults to the zone's outer diameter.
    """
    n = riser["segments"]
    l0 = riser["length"] / n
    od, idm, e, rho = (
        riser[k] for k in ("outer_diameter", "inner_diameter", "youngs_modulus", "density")
    )
    m_s, ea, ei = _pipe(
        od,
        idm,
        e,
        rho,
        riser["mass_per_length"],
        riser["axial_stiffness"],
        riser["bending_stiffness"],
    )
    ones = np.ones(n)
    props = {
        "hydrodynamic_diameter": od * ones,
        "outer_diameter": od * ones,
        "inner_diameter": idm * ones,
        "youngs_modulus": e * ones,
        "mass_per_length": m_s * ones,
        "axial_stiffness": ea * ones,
        "bending_stiffness": ei * ones,
        "contents_density": riser["internal_fluid"]["density"] * ones,
    }
    zone = np.full(n, -1)
    for k, z in enumerate(riser["zones"]):
        first, last = round(z["start"] / l0), round(z["end"] / l0)

        def own(key, base, z=z):
            return base if z[key] is None else z[key]

        z_od, z_id = own("outer_diameter", od), own("inner_diameter", idm)
        z_e, z_rho = own("youngs_modulus", e), own("density", rho)
        geometry = z["outer_diameter"] is not None or z["inner_diameter"] is not None
        mass_kept = not geometry and z["density"] is None
        stiff_kept = not geometry and z["youngs_modulus"] is None
        z_m, z_ea, z_ei = _pipe(
            z_od,
            z_id,
            z_e,
            z_rho,
            z["mass_per_length"] if z["mass_per_length"] is not None or not mass_kept else m_s,
            z["axial_stiffness"] if z["axial_stiffness"] is not None or not stiff_kept else ea,
            z["bending_stiffness"] if z["bending_stiffness"] is not None or not stiff_kept else ei,
        )
        values = {
            "hydrodynamic_diameter": own("hydrodynamic_diameter", z_od),
            "outer_diameter": z_od,
            "inner_diameter": z_id,
            "youngs_modulus": z_e,
            "mass_per_length": z_m,
            "axial_stiffness": z_ea,
            "bending_stiffness": z_ei,
            "contents_density": own("contents_density", riser["internal_fluid"]["density"]),
        }
        for key, value in values.items():
            props[key][first:last] = value
        zone[first:last] = k
    return SegmentProperties(**props, zone=zone)


def zones_give(riser: dict, key: str) -> bool:
    """Whether a zone gives ``key``: the model then stores that property per segment (the
    structure follows the keys given, not their values)."""
    return any(z[key] is not None for z in riser["zones"])


def joint_mean(per_segment: np.ndarray, bottom_clamped: bool, top_clamped: bool) -> np.ndarray:
    """The mean of the two segments at each joint (a clamped end: its end segment)."""
    inner = 0.5 * (per_segment[1:] + per_segment[:-1])
    parts = [per_segment[:1]] if bottom_clamped else []
    parts += [inner] + ([per_segment[-1:]] if top_clamped else [])
    return np.concatenate(parts)
