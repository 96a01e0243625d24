"""POST.h5, the file of ``vivjax post``: its writer :func:`write_post` and its reader
:func:`read_post` (the one place that knows its HDF5 paths).

Layout (docs/results.md, "POST.h5"); every dataset has ``units`` and ``long_name``, arc
lengths, angles and load cases are HDF5 dimension scales:

- root attributes ``vivjax_version``, ``created``, ``results`` (JSON list of the result
  files), ``fatigue_config`` (its text, "" without one), ``hot_spots`` (what they are);
- ``/load_cases``: ``case`` (index scale), ``probability``, ``window_start`` and
  ``window_end`` (s), ``samples``, ``incomplete``; attributes ``result`` and ``name``;
- ``/envelopes/<quantity>`` for each of :data:`ENVELOPES`: ``arc_length`` (m), ``min``,
  ``mean``, ``max``; ``/envelopes/ad``: ``arc_length``, ``in_line``, ``cross_flow`` (RMS
  A/D);
- with a fatigue config, ``/fatigue``: ``arc_length``, ``theta`` (rad), ``case`` scales,
  ``damage_per_year`` (1/year, per point), ``life_per_point`` and ``life`` (year),
  ``critical_theta``, the S-N and fatigue parameters (:data:`FATIGUE_NAMES`),
  ``case_damage_per_year``, ``critical_arc_length``, ``critical_angle``,
  ``critical_life``; attributes ``method``, ``sn_curve``, ``sn_environment``,
  ``sn_source``, ``surface``, ``angle``; and ``/fatigue/dirlik`` beside rainflow.
"""

from __future__ import annotations

import datetime
import json
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from vivjax._io.files import atomic_write
from vivjax._io.results import attr_text, open_hdf5, reader_with_units
from vivjax._io.results_file import put_dataset, put_scale
from vivjax._io.schema import ConfigError
from vivjax._version import __version__

#: name: (coordinate, units, long name, plot label, plot unit, plot scale)
ENVELOPES: dict[str, tuple[str, str, str, str, str, float]] = {
    "effective_tension": ("segments", "N", "effective tension", "Effective tension", "kN", 1e-3),
    "bending_moment": (
        "joints",
        "N m",
        "bending moment (magnitude)",
        "Bending moment",
        "kN m",
        1e-3,
    ),
    "curvature": ("joints", "1/m", "curvature", "Curvature", "1/m", 1.0),
    "von_mises_stress": (
        "joints",
        "Pa",
        "largest von Mises stress around the section (outer and inner surface)",
        "Max. von Mises stress",
        "MPa",
        1e-6,
    ),
    "longitudinal_stress": (
        "joints",
        "Pa",
        "largest axial + bending stress around the section at the outer surface (no SCF)",
        "Max. axial + bending stress",
        "MPa",
        1e-6,
    ),
    "hoop_stress": (
        "joints",
        "Pa",
        "Lame hoop stress at the bore (a solid section: at its surface)",
        "Hoop stress at the bore",
        "MPa",
        1e-6,
    ),
    "displacement": (
        "nodes",
        "m",
        "displacement from the static shape",
        "Displacement from statics",
        "m",
        1.0,
    ),
}

#: the long names of the arc length coordinates
COORD_NAMES = {
    "segments": "unstretched arc length of the segment midpoint from the bottom end",
    "joints": "unstretched arc length of the joint (hot spot) from the bottom end",
    "nodes": "unstretched arc length of the node from the bottom end",
}

#: fatigue datasets: name: (units, long name)
FATIGUE_NAMES = {
    "damage_per_year": ("1/year", "Miner damage per year at each point (load cases combined)"),
    "life_per_point": ("year", "fatigue life at each point, with the DFF"),
    "life": ("year", "fatigue life of the section (shortest around it), with the DFF"),
    "critical_theta": ("rad", "angle of the shortest life around the section"),
    "dff": ("1", "design fatigue factor"),
    "scf": ("1", "stress concentration factor"),
    "thickness": ("m", "thickness of the S-N thickness correction"),
    "sn_m1": ("1", "S-N slope m1"),
    "sn_log_a1": ("log10(MPa^m1)", "S-N intercept log10 a1 (S in MPa)"),
    "sn_m2": ("1", "S-N slope m2 (NaN: one slope)"),
    "sn_log_a2": ("log10(MPa^m2)", "S-N intercept log10 a2 (S in MPa; NaN: one slope)"),
    "sn_n_switch": ("cycles", "cycles at the slope change (NaN: one slope)"),
    "sn_k": ("1", "thickness exponent k"),
    "sn_t_ref": ("m", "reference thickness of the thickness correction"),
}


def write_post(path: Path, content: dict) -> None:
    """Write POST.h5 (the layout of the module docstring) atomically
    (:func:`vivjax._io.files.atomic_write`) from the content
    :func:`vivjax.post._command.post_process` gathers."""

    def write(tmp):
        with h5py.File(tmp, "w") as f:
            f.attrs["vivjax_version"] = __version__
            f.attrs["created"] = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
            f.attrs["results"] = json.dumps([str(c.path) for c in content["cases"]])
            f.attrs["fatigue_config"] = content["fatigue_text"]
            f.attrs["hot_spots"] = (
                "joints: the interior nodes 1 .. N - 1 (and a clamped end), where two "
                "segments meet; stresses at the segment ends that meet there"
            )
            cases = content["cases"]
            g = f.create_group("load_cases")
            case = put_scale(g, "case", np.arange(len(cases)), "1", "load case index")
            g.attrs["result"] = [str(c.path) for c in cases]
            g.attrs["name"] = [c.name for c in cases]
            put_dataset(
                g,
                "probability",
                [c.probability for c in cases],
                "1",
                "probability of occurrence",
                [case],
            )
            put_dataset(
                g,
                "window_start",
                [c.time[0] for c in cases],
                "s",
                "time of the first sample used",
                [case],
            )
            put_dataset(
                g,
                "window_end",
                [c.time[-1] for c in cases],
                "s",
                "time of the last sample used",
                [case],
            )
            put_dataset(
                g, "samples", [c.time.size for c in cases], "1", "number of samples used", [case]
            )
            put_dataset(
                g,
                "incomplete",
                [c.incomplete is not None for c in cases],
                "1",
                "1 where the result file is marked incomplete",
                [case],
            )

            coords = content["coords"]
            env = f.create_group("envelopes")
            for key, (coord, units, long_name, _, _, _) in ENVELOPES.items():
                q = env.create_group(key)
                q.attrs.update(units=units, long_name=long_name)
                s = put_scale(q, "arc_length", coords[coord], "m", COORD_NAMES[coord])
                for stat in ("min", "mean", "max"):
                    put_dataset(
                        q,
                        stat,
                        content["envelopes"][key][stat],
                        units,
                        f"{stat} over the window of the {long_name}",
                        [s],
                    )
            q = env.create_group("ad")
            q.attrs.update(units="1", long_name="RMS amplitude over outer diameter")
            s = put_scale(q, "arc_length", coords["nodes"], "m", COORD_NAMES["nodes"])
            put_dataset(
                q,
                "in_line",
                content["envelopes"]["ad"]["in_line"],
                "1",
                "RMS in-line displacement over the outer diameter (along the current)",
                [s],
            )
            put_dataset(
                q,
                "cross_flow",
                content["envelopes"]["ad"]["cross_flow"],
                "1",
                "RMS cross-flow displacement over the outer diameter",
                [s],
            )

            fat = content.get("fatigue")
            if fat is None:
                return
            g = f.create_group("fatigue")
            g.attrs["method"] = fat["method"]
            g.attrs["sn_curve"] = fat["out"]["sn_curve"].decode()
            g.attrs["sn_environment"] = fat["out"]["sn_environment"].decode()
            g.attrs["sn_source"] = fat["source"]
            g.attrs["surface"] = "outer"
            g.attrs["angle"] = (
                "theta from the section axis e1 (the part of +z normal to "
                "the joint tangent: the upper side of the pipe) towards "
                "e2 = tangent x e1"
            )
            s = put_scale(g, "arc_length", coords["joints"], "m", COORD_NAMES["joints"])
            th = put_scale(
                g,
                "theta",
                fat["out"]["theta"],
                "rad",
                "angle around the section from e1 towards e2",
            )
            case = put_scale(g, "case", np.arange(len(cases)), "1", "load case index")
            for key, value in fat["out"].items():
                if key in ("arc_length", "theta", "sn_curve", "sn_environment"):
                    continue
                units, long_name = FATIGUE_NAMES[key]
                dims = {2: [s, th], 1: [s]}.get(np.ndim(value), [])
                put_dataset(g, key, value, units, long_name, dims)
            put_dataset(
                g,
                "case_damage_per_year",
                fat["per_case"],
                "1/year",
                "damage per year of each load case while it acts",
                [case, s, th],
            )
            crit = fat["critical"]
            put_dataset(
                g, "critical_arc_length", crit["arc_length"], "m", "arc length of the shortest life"
            )
            put_dataset(g, "critical_angle", crit["theta"], "rad", "angle of the shortest life")
            put_dataset(
                g, "critical_life", crit["life"], "year", "shortest fatigue life, with the DFF"
            )
            if "dirlik" in fat:
                d = g.create_group("dirlik")
                d.attrs["long_name"] = "Dirlik's spectral estimate beside rainflow"
                for key in ("damage_per_year", "life_per_point", "life", "critical_theta"):
                    units, long_name = FATIGUE_NAMES[key]
                    value = fat["dirlik"][key]
                    dims = [s, th] if np.ndim(value) == 2 else [s]
                    put_dataset(d, key, value, units, f"{long_name}, Dirlik", dims)

    atomic_write(path, write)


# ----------------------------------------------------------------------------------------
# the reader


@dataclass(frozen=True)
class Envelope:
    """Minimum, mean and maximum over the window along ``arc_length`` [m], in ``units``."""

    arc_length: np.ndarray
    min: np.ndarray
    mean: np.ndarray
    max: np.ndarray
    units: str
    long_name: str


@dataclass(frozen=True)
class PostLoadCase:
    """One load case of POST.h5: its result file, probability and window [s]."""

    name: str
    result: str
    probability: float
    window_start: float
    window_end: float
    samples: int
    incomplete: bool


@dataclass(frozen=True)
class PostFatigue:
    """``/fatigue``: damage per year (1/year) and lives (year) per point (arc length x
    theta) and per section, the critical location, the S-N curve; ``parameters`` holds the
    scalars of :data:`FATIGUE_NAMES` (dff, scf, thickness, sn_...); ``dirlik`` the Dirlik
    arrays beside rainflow (``method = "both"``), else None."""

    method: str
    sn_curve: str
    sn_environment: str
    sn_source: str
    arc_length: np.ndarray
    theta: np.ndarray
    damage_per_year: np.ndarray
    life_per_point: np.ndarray
    life: np.ndarray
    critical_theta: np.ndarray
    case_damage_per_year: np.ndarray
    critical_arc_length: float
    critical_angle: float
    critical_life: float
    parameters: dict = field(default_factory=dict)
    dirlik: dict | None = None


@dataclass(frozen=True)
class PostResult:
    """A POST.h5 file of ``vivjax post`` (:func:`read_post`): its load cases, the
    envelopes (:data:`ENVELOPES` keys), the RMS A/D (``ad``: arc_length, in_line,
    cross_flow) and the fatigue results (None without a fatigue config); ``units`` maps
    every dataset's path to its ``units``."""

    path: Path
    vivjax_version: str
    created: str
    results: list
    fatigue_config: str
    load_cases: tuple
    envelopes: dict
    ad: dict
    fatigue: PostFatigue | None
    units: dict = field(default_factory=dict)


def read_post(path) -> PostResult:
    """Read a POST.h5 file of ``vivjax post``.

    **Raises:** :class:`~vivjax._io.schema.ConfigError` naming the file for one that does
    not exist, is not HDF5 or is not a POST.h5 file (no ``/envelopes``)."""
    path = Path(path)
    f = open_hdf5(path, "post-processing file")
    units: dict[str, str] = {}
    read = reader_with_units(f, units)
    with f:
        if "envelopes" not in f or "load_cases" not in f:
            raise ConfigError(f"{path}: not a file of vivjax post (no /envelopes or /load_cases)")
        a = f.attrs
        g = f["load_cases"]
        names = [attr_text(x) for x in g.attrs["name"]]
        files = [attr_text(x) for x in g.attrs["result"]]
        columns = {
            k: read(f"load_cases/{k}")
            for k in ("probability", "window_start", "window_end", "samples", "incomplete")
        }
        cases = tuple(
            PostLoadCase(
                name=names[i],
                result=files[i],
                probability=float(columns["probability"][i]),
                window_start=float(columns["window_start"][i]),
                window_end=float(columns["window_end"][i]),
                samples=int(columns["samples"][i]),
                incomplete=bool(columns["incomplete"][i]),
            )
            for i in range(len(names))
        )
        envelopes = {}
        for key in ENVELOPES:
            q = f[f"envelopes/{key}"]
            envelopes[key] = Envelope(
                arc_length=read(f"envelopes/{key}/arc_length"),
                min=read(f"envelopes/{key}/min"),
                mean=read(f"envelopes/{key}/mean"),
                max=read(f"envelopes/{key}/max"),
                units=attr_text(q.attrs["units"]),
                long_name=attr_text(q.attrs["long_name"]),
            )
        ad = {k: read(f"envelopes/ad/{k}") for k in ("arc_length", "in_line", "cross_flow")}
        fatigue = _read_fatigue(f, read) if "fatigue" in f else None
        return PostResult(
            path=path,
            vivjax_version=attr_text(a.get("vivjax_version", "")),
            created=attr_text(a.get("created", "")),
            results=json.loads(attr_text(a.get("results", "[]"))),
            fatigue_config=attr_text(a.get("fatigue_config", "")),
            load_cases=cases,
            envelopes=envelopes,
            ad=ad,
            fatigue=fatigue,
            units=units,
        )


def _read_fatigue(f, read) -> PostFatigue:
    g = f["fatigue"]
    arrays = ("damage_per_year", "life_per_point", "life", "critical_theta")
    parameters = {
        k: float(read(f"fatigue/{k}"))
        for k in FATIGUE_NAMES
        if k not in arrays and f"fatigue/{k}" in f and np.ndim(g[k]) == 0
    }
    thickness = g.get("thickness")
    if thickness is not None and thickness.ndim:
        parameters["thickness"] = read("fatigue/thickness")
    dirlik = None
    if "dirlik" in g:
        dirlik = {k: read(f"fatigue/dirlik/{k}") for k in arrays if k in g["dirlik"]}
    return PostFatigue(
        method=attr_text(g.attrs["method"]),
        sn_curve=attr_text(g.attrs["sn_curve"]),
        sn_environment=attr_text(g.attrs["sn_environment"]),
        sn_source=attr_text(g.attrs["sn_source"]),
        arc_length=read("fatigue/arc_length"),
        theta=read("fatigue/theta"),
        **{k: read(f"fatigue/{k}") for k in arrays},
        case_damage_per_year=read("fatigue/case_damage_per_year"),
        critical_arc_length=float(read("fatigue/critical_arc_length")),
        critical_angle=float(read("fatigue/critical_angle")),
        critical_life=float(read("fatigue/critical_life")),
        parameters=parameters,
        dirlik=dirlik,
    )
