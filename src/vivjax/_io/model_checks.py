"""The model config's rules between keys (:func:`cross_checks`: ends above the seabed,
motions, zones on nodes and apart, current tables, wave theories, a riser not stretched
beyond its linear-elastic range, the number of saved states, the probabilities of the
VIV profiles) and the valid but unusual settings a user should hear about
(:func:`config_warnings`). Each broken rule is one line naming the key, the value and what
is allowed.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from vivjax._physics.irregular_waves import SPECTRA as IRREGULAR_THEORIES

__all__ = [
    "MAX_OUTPUTS",
    "MAX_STRETCH_STRAIN",
    "PROBABILITY_SUM_TOLERANCE",
    "STRETCH_WARNING_STRAIN",
    "ZONE_NODE_TOLERANCE",
    "config_warnings",
    "cross_checks",
    "zone_label",
]

#: the axial strain above which a riser shorter than the distance between its ends is
#: reported (a pretensioned line is stretched less than this).
STRETCH_WARNING_STRAIN = 1.0e-3

#: the axial strain above which a riser shorter than the distance between its ends is
#: refused: the section is linear elastic (constant EA), and at 1 % a steel pipe has long
#: yielded (X65: 450 MPa / 207 GPa = 0.22 %) and a fibre rope is far from linear, so the
#: model gives no result there.
MAX_STRETCH_STRAIN = 1.0e-2

#: the most saved states of a run (simulation.duration / simulation.output_interval): ten
#: million states of a riser of 100 nodes are already 24 GB per stored quantity.
MAX_OUTPUTS = 10_000_000

#: the tolerance of a zone boundary on a node, as a fraction of the segment length
ZONE_NODE_TOLERANCE = 1.0e-6

#: the probabilities of [[viv.profiles]] must sum to 1 within this
PROBABILITY_SUM_TOLERANCE = 1e-6


def cross_checks(cfg: dict, add: Callable[[str], object]) -> None:
    """Rules between keys; each broken rule is one line passed to ``add``."""
    env, riser = cfg["environment"], cfg["riser"]
    if riser["inner_diameter"] >= riser["outer_diameter"]:
        add(
            f"riser.inner_diameter = {riser['inner_diameter']!r}: must be less than "
            f"riser.outer_diameter = {riser['outer_diameter']!r}"
        )
    sb = env["seabed"]
    rise = np.tan(np.radians(sb["slope_deg"]))
    heading = np.radians(sb["slope_direction_deg"])

    def seabed_at(p):
        return -env["water_depth"] + rise * (p[0] * np.cos(heading) + p[1] * np.sin(heading))

    if sb["model"] == "soil" and sb["soil"]["shear_strength"] is None:
        add(
            "environment.seabed.soil.shear_strength: required when environment.seabed.model "
            "= 'soil'"
        )
    tol = 1e-9 * max(env["water_depth"], 1.0)
    for end in ("bottom", "top"):
        e = riser[end]
        seabed = seabed_at(e["position"])
        if e["position"][2] < seabed - tol:
            where = (
                "z = -environment.water_depth"
                if sb["slope_deg"] == 0
                else "the sloping seabed's z below it"
            )
            add(
                f"riser.{end}.position = {e['position']}: z = {e['position'][2]:g} is below the "
                f"seabed at {where} = {seabed:g}"
            )
        if e["condition"] == "clamped":
            if e["direction"] is None:
                add(f"riser.{end}.direction: required when condition = 'clamped'")
            elif np.linalg.norm(e["direction"]) == 0:
                add(f"riser.{end}.direction = {e['direction']}: must not be zero")
        m = e["motion"]
        harmonic = m["amplitude"] is not None or m["period"] is not None
        if harmonic and m["table"] is not None:
            add(f"riser.{end}.motion: give either amplitude and period or table")
        incomplete = m["amplitude"] is None or m["period"] is None
        if harmonic and incomplete and m["raos"] is None:
            add(f"riser.{end}.motion: harmonic motion needs amplitude and period")
        vessel = m["raos"] is not None
        if vessel and (harmonic or m["table"] is not None):
            add(f"riser.{end}.motion: give one of amplitude and period, table or raos")
        if not vessel:
            for key in ("heading_deg", "hang_off", "offset"):
                if m[key] is not None:
                    add(f"riser.{end}.motion.{key}: only for vessel motion (with raos)")
        if vessel and end == "bottom":
            add("riser.bottom.motion.raos: vessel motion is for the top end only")
        if vessel and cfg["environment"]["waves"]["theory"] == "none":
            add(
                f"riser.{end}.motion.raos: vessel motion needs a sea: set "
                "environment.waves.theory (airy, stokes2, jonswap, pierson_moskowitz)"
            )
        if (harmonic or m["table"] is not None or vessel) and e["condition"] == "free":
            add(f"riser.{end}.motion: a free end cannot have prescribed motion")
    bottom, top = np.asarray(riser["bottom"]["position"]), np.asarray(riser["top"]["position"])
    free_end = "free" in (riser["bottom"]["condition"], riser["top"]["condition"])
    if not free_end and np.linalg.norm(top - bottom) <= 1e-9 * riser["length"]:
        add(
            f"riser.top.position = {riser['top']['position']}: the same point as "
            "riser.bottom.position; the ends of a riser must be apart"
        )
    below = [
        e
        for e in ("bottom", "top")
        if riser[e]["position"][2] < seabed_at(riser[e]["position"]) - tol
    ]
    strain = None if below else _chord_strain(riser)  # an end refused above: one line
    # the limit itself is allowed: a length written as chord / 1.01 rounds to just above it
    if strain is not None and strain > MAX_STRETCH_STRAIN * (1.0 + 1e-9):
        add(
            f"riser.length = {riser['length']:g}: shorter than the distance between "
            "riser.bottom.position and riser.top.position "
            f"({riser['length'] * (1.0 + strain):g} m), an axial strain of at least "
            f"{strain:.3g} ({_percent(strain)} %); allowed at most {MAX_STRETCH_STRAIN:g} "
            f"({100 * MAX_STRETCH_STRAIN:g} %), the range of the linear-elastic section"
        )
    n = riser["segments"]
    for group in ("point_loads", "supports"):
        for i, item in enumerate(riser[group]):
            node = item["node"]
            if isinstance(node, int) and not 0 <= node <= n:
                add(f"riser.{group}.{i}.node = {node}: must be between 0 and riser.segments = {n}")
    _zone_checks(riser, add)
    _viv_profile_checks(cfg["viv"]["profiles"], add)
    cur = env["current"]
    if cur["profile"] == "table":
        missing = [k for k in ("depths", "speeds") if cur[k] is None]
        for k in missing:
            add(f"environment.current.{k}: required when profile = 'table'")
        if not missing:
            d = np.asarray(cur["depths"])
            if len(cur["speeds"]) != d.size or (
                cur["headings_deg"] is not None and len(cur["headings_deg"]) != d.size
            ):
                add(
                    "environment.current.speeds: must have as many entries as "
                    f"environment.current.depths ({d.size})"
                )
            if np.any(np.diff(d) <= 0):
                add(f"environment.current.depths = {cur['depths']}: must be strictly increasing")
            if np.any(d < 0):
                add(
                    f"environment.current.depths = {cur['depths']}: depths are >= 0 below the "
                    "surface"
                )
    lift = cfg["hydrodynamics"]["lift_model"]
    if lift["model"] == "record" and lift["record"] is None:
        add("hydrodynamics.lift_model.record: required when model = 'record'")
    _wave_checks(env["waves"], add)
    sim = cfg["simulation"]
    if sim["output_interval"] > sim["duration"]:
        add(
            f"simulation.output_interval = {sim['output_interval']!r}: must not exceed "
            f"simulation.duration = {sim['duration']!r}"
        )
    elif (outputs := sim["duration"] / sim["output_interval"]) > MAX_OUTPUTS:
        add(
            f"simulation.duration = {sim['duration']!r}: {outputs:.3g} saved states at "
            f"simulation.output_interval = {sim['output_interval']!r}; allowed at most "
            f"{MAX_OUTPUTS} (a longer output_interval or a shorter duration)"
        )


def _viv_profile_checks(profiles: list, add) -> None:
    """[[viv.profiles]]: scale or depths and speeds, probabilities summing to 1."""
    for i, p in enumerate(profiles):
        label = f"viv.profiles.{i}"
        table = p["depths"] is not None or p["speeds"] is not None
        if (p["scale"] is not None) == table:
            add(f"{label}: give either scale or depths and speeds")
            continue
        if not table:
            continue
        if p["depths"] is None or p["speeds"] is None:
            add(f"{label}: give both depths and speeds")
            continue
        d = np.asarray(p["depths"], dtype=float)
        if len(p["speeds"]) != d.size or d.size == 0:
            add(f"{label}.speeds: must have as many entries as {label}.depths ({d.size})")
        elif np.any(np.diff(d) <= 0) or d[0] < 0:
            add(f"{label}.depths = {p['depths']}: must be >= 0 and strictly increasing")
    if profiles:
        total = math.fsum(p["probability"] for p in profiles)
        if abs(total - 1.0) > PROBABILITY_SUM_TOLERANCE:
            add(
                f"viv.profiles.probability: the probabilities of the {len(profiles)} "
                f"profile(s) sum to {total:.10g}; they must sum to 1 within "
                f"{PROBABILITY_SUM_TOLERANCE:g}"
            )


def zone_label(zones: list, i: int) -> str:
    """``riser.zones.<i>``, with the zone's name where it has one."""
    name = zones[i]["name"]
    return f"riser.zones.{i}" + (f" ({name!r})" if name else "")


def _zone_checks(riser: dict, add) -> None:
    """Zones: start < end, inside the riser, on nodes, not overlapping; the zone's inner
    diameter below its outer diameter."""
    zones, length, n = riser["zones"], riser["length"], riser["segments"]
    l0 = length / n
    tol = ZONE_NODE_TOLERANCE * l0
    placed = []
    for i, z in enumerate(zones):
        label = zone_label(zones, i)
        if z["end"] <= z["start"]:
            add(f"{label}.end = {z['end']:g} m: must be greater than start = {z['start']:g} m")
            continue
        outside = [k for k in ("start", "end") if z[k] > length + tol]
        for k in outside:
            add(
                f"{label}.{k} = {z[k]:g} m: outside the riser, whose arc length runs from 0 "
                f"to riser.length = {length:g} m"
            )
        off = False
        for k in ("start", "end"):
            if k in outside:
                continue
            x = z[k] / l0
            if abs(x - round(x)) * l0 > tol:
                j = math.floor(x)
                add(
                    f"{label}.{k} = {z[k]:g} m: inside segment {j}, between the nodes at "
                    f"{j * l0:g} m (node {j}) and {(j + 1) * l0:g} m (node {j + 1}); zone "
                    f"ends must be on nodes (multiples of riser.length / riser.segments = "
                    f"{l0:g} m)"
                )
                off = True
        od = z["outer_diameter"] if z["outer_diameter"] is not None else riser["outer_diameter"]
        idm = z["inner_diameter"] if z["inner_diameter"] is not None else riser["inner_diameter"]
        if idm >= od:
            add(
                f"{label}.inner_diameter = {idm!r}: must be less than the zone's "
                f"outer_diameter = {od!r}"
            )
        if not outside and not off:
            placed.append((z["start"], z["end"], i))
    placed.sort()
    for (s0, e0, i0), (s1, _, i1) in zip(placed, placed[1:], strict=False):
        if s1 < e0 - tol:
            add(
                f"{zone_label(zones, i1)}.start = {s1:g} m: overlaps "
                f"{zone_label(zones, i0)} ({s0:g} m to {e0:g} m); zones must not overlap"
            )


def _wave_checks(waves: dict, add) -> None:
    """The keys each wave theory needs and the keys it does not take."""
    theory = waves["theory"]
    irregular_keys = ("significant_height", "peak_period", "gamma", "spreading_exponent")
    if theory in ("airy", "stokes2") and waves["height"] <= 0:
        add(f"environment.waves.height = {waves['height']!r}: must be > 0 for theory = {theory!r}")
    if theory in IRREGULAR_THEORIES:
        for key in ("significant_height", "peak_period"):
            if waves[key] is None:
                add(f"environment.waves.{key}: required when theory = {theory!r}")
        if waves["height"] != 0.0:
            add(
                f"environment.waves.height = {waves['height']!r}: not used by theory = "
                f"{theory!r}; give significant_height (and peak_period) instead"
            )
        if theory == "pierson_moskowitz" and waves["gamma"] not in (None, 1.0):
            add(
                f"environment.waves.gamma = {waves['gamma']!r}: pierson_moskowitz has gamma = 1; "
                "use theory = 'jonswap' for another gamma"
            )
    elif theory != "none":
        for key in irregular_keys:
            if waves[key] is not None:
                add(
                    f"environment.waves.{key} = {waves[key]!r}: only for theory = 'jonswap' or "
                    f"'pierson_moskowitz', not {theory!r}"
                )


def _percent(x: float) -> str:
    return f"{100 * x:.3g}" if x < 10 else f"{100 * x:.0f}"


def _chord_strain(riser: dict) -> float | None:
    """The least axial strain of a riser held at both ends, chord / length - 1 (None with a
    free end)."""
    ends = [riser[e] for e in ("bottom", "top")]
    if any(e["condition"] == "free" for e in ends):
        return None
    chord = float(np.linalg.norm(np.subtract(ends[1]["position"], ends[0]["position"])))
    return chord / riser["length"] - 1.0


def config_warnings(cfg: dict) -> list[str]:
    """Valid but unusual settings a user should hear about, one line each."""
    riser = cfg["riser"]
    lines = []
    strain = _chord_strain(riser)
    if strain is not None and strain > STRETCH_WARNING_STRAIN:
        chord = riser["length"] * (1.0 + strain)
        lines.append(
            f"riser.length = {riser['length']:g} m is shorter than the distance between "
            f"its ends ({chord:g} m): the riser is stretched to an axial strain of at "
            f"least {strain:.3g}"
        )
    return lines
