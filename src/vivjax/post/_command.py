"""``vivjax post``: stresses, envelopes and fatigue of result files, written to POST.h5.

:func:`post_process` reads one or more result files of ``vivjax run`` (load cases, each
with its probability of occurrence), keeps the samples of a time window (default: after
the first 20 % of the run) and computes, per load case:

- **hot spots**: the joints of the model, that is the interior nodes 1 .. N - 1 where two
  segments meet (nodes numbered from the bottom), plus the joint at a clamped end. The
  stresses are those at the segment ends that meet there: the biaxial bending moment of
  the joint (:func:`vivjax.post._stresses.joint_bending` from the node positions, with the
  model's EI), the wall tension as the mean of the two segments' wall tensions (the end
  segment's at a clamped end), the internal pressure at the joint's arc length (linear
  between the two ends, as in the model) and the hydrostatic pressure
  rho_w g max(-z, 0) at the node;
- **stresses** at ``n_points`` angles around each hot spot
  (:func:`vivjax.post._stresses.pipe_stresses` on the wall thinned by the corrosion
  allowance): sigma_L = T_w / A + sigma_b(theta), Lame hoop and radial stresses, and von
  Mises at the outer and inner surfaces; the fatigue stress
  sigma_F = mean(sigma_L) + SCF (sigma_L - mean(sigma_L)) at the outer surface;
- **envelopes** along the arc length (min, mean, max over the window) of the effective
  tension (segments), the bending moment and curvature (joints, as the result file holds
  them), the von Mises stress (the largest around the section, both surfaces), the
  longitudinal stress (the largest around the section, outer surface), the Lame hoop
  stress at the bore, and the displacement from the static shape (nodes); the RMS in-line
  and cross-flow A/D (:func:`vivjax.post._envelopes.motion_ad`, in-line along the config's
  current heading at each node's depth);
- **fatigue** (with a fatigue config): rainflow counting + Miner per point
  (:func:`vivjax.post._fatigue.history_damage`) with the chosen DNV-RP-C203 curve, and/or
  Dirlik's spectral estimate (:func:`vivjax.post._spectral.dirlik_damage_rate_sn`), as a
  damage per year D_c = D x (1 year) / (t_last - t_first) of the window.

Load cases combine as D = sum_c P_c D_c (:func:`vivjax.post._fatigue.combined_damage_rate`);
the life is L = 1 / (DFF D) per point, its minimum around each section the life along the
riser, and the critical location the hot spot of the shortest life (arc length and angle).
Envelopes of several cases are the minimum of the minima, the probability-weighted mean of
the means and the maximum of the maxima; A/D is sqrt(sum_c P_c (A/D)_c^2).

The file (default ``RESULT stem + .post.h5`` beside the result) is written atomically;
every dataset has ``units`` and ``long_name``, arc lengths and angles are HDF5 dimension
scales (``docs/results.md``, "POST.h5"). Range graphs go to ``OUTPUT stem + _plots/``.

The jobs live in their own modules: :mod:`~vivjax.post._load_cases` (reading a result
file's window and rebuilding its model), :mod:`~vivjax.post._hot_spots` (hot spots,
stresses, damage rates), :mod:`~vivjax.post._case_envelopes` (envelopes, load cases
combined), :mod:`~vivjax.post._post_file` (the POST.h5 writer and reader) and
:mod:`~vivjax.post._figures` (range graphs); this module runs them
(:func:`post_process`) and is the ``vivjax post`` command (:func:`post_from_args`).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import cast

import numpy as np

from vivjax._io.files import claim_output
from vivjax._io.schema import ConfigError
from vivjax.post._case_envelopes import case_envelopes, combine_envelopes
from vivjax.post._fatigue_config import DEFAULT, FatigueConfig, load_fatigue_config
from vivjax.post._figures import PLOTS, write_figures
from vivjax.post._hot_spots import StressSettings, case_stresses
from vivjax.post._load_cases import (
    REQUIRED_DATASETS,
    RUN_START_FRACTION,
    CaseWindow,
    read_case,
)
from vivjax.post._post_file import ENVELOPES, write_post

__all__ = [
    "ENVELOPES",
    "PLOTS",
    "REQUIRED_DATASETS",
    "RUN_START_FRACTION",
    "post_from_args",
    "post_process",
]


# ----------------------------------------------------------------------------------------
# the command


def _settings(fatigue: FatigueConfig | None) -> StressSettings:
    if fatigue is None:
        # DEFAULT is a dict of mixed values; these three are a count and two floats
        return StressSettings(
            cast(int, DEFAULT["n_points"]),
            cast(float, DEFAULT["scf"]),
            cast(float, DEFAULT["corrosion_allowance"]),
            None,
            None,
            "rainflow",
        )
    return StressSettings(
        fatigue.n_points,
        fatigue.scf,
        fatigue.corrosion_allowance,
        fatigue.curve,
        fatigue.thickness,
        fatigue.method,
    )


def _same_mesh(cases: list[CaseWindow]) -> None:
    first = cases[0]
    for c in cases[1:]:
        for g in ("nodes", "segments", "joints"):
            a, b = first.arc[g], c.arc[g]
            if a.shape != b.shape or not np.allclose(a, b, rtol=1e-9, atol=1e-9):
                raise ConfigError(
                    f"load cases {first.path} and {c.path}: different riser "
                    f"meshes ({g} arc lengths); load cases must share one riser"
                )


def _title(cases: list[CaseWindow]) -> str:
    name = cases[0].config.data.get("description") or cases[0].path.name
    if len(cases) > 1:
        return f"{name} and {len(cases) - 1} more load case(s)"
    return f"{name}, t = {cases[0].time[0]:g} to {cases[0].time[-1]:g} s"


def post_process(
    result_paths_with_probabilities,
    fatigue_config: FatigueConfig | None,
    output,
    plots: bool = True,
) -> dict:
    """Stresses, envelopes and fatigue of load cases; writes ``output`` (POST.h5).

    ``result_paths_with_probabilities``: [(path, probability), ...] or
    [(path, probability, name), ...], the probabilities adding up to 1 (one case: 1).
    ``fatigue_config``: a :class:`~vivjax.post._fatigue_config.FatigueConfig`, or None for
    stresses and envelopes only (16 points, no SCF, no corrosion allowance). ``output``
    None: the first result's stem + ``.post.h5`` beside it; it goes through
    :func:`vivjax._io.files.claim_output` (an output that is one of the inputs is refused:
    :class:`vivjax._io.files.OutputError`). The window
    is the config's, else the samples after the first 20 % of each run. Range graphs go
    to ``OUTPUT stem + _plots/`` when ``plots``.

    Returns a dict: ``output``, ``plots`` (paths written), ``warnings`` (lines),
    ``cases`` (name, path, probability, window), ``max_von_mises`` (value Pa, arc length
    m, time s, case), ``max_hoop_bore`` and ``max_longitudinal`` (Pa) and, with fatigue,
    ``critical`` (arc_length m, theta rad, life years, dff, curve).

    **Raises:** :class:`~vivjax._io.schema.ConfigError` (a :class:`vivjax._errors.UserError`)
    for missing or unreadable result files or datasets, a window without samples, load
    cases on different meshes or probabilities that do not add up to 1;
    :class:`vivjax._io.files.IncompleteResultError` for the partial file of a run.
    """
    from vivjax._precision import require_x64

    require_x64()
    items = [tuple(x) for x in result_paths_with_probabilities]
    if not items:
        raise ConfigError("post-processing: no result file")
    total = math.fsum(float(x[1]) for x in items)
    if any(not 0.0 <= float(x[1]) <= 1.0 for x in items) or abs(total - 1.0) > 1e-6:
        raise ConfigError(
            f"load cases: probabilities {[float(x[1]) for x in items]} must "
            "each lie in [0, 1] and add up to 1"
        )
    first = Path(items[0][0])
    output = Path(output) if output is not None else first.with_name(first.stem + ".post.h5")
    inputs = [x[0] for x in items]
    if fatigue_config is not None and fatigue_config.source != "<fatigue config>":
        inputs.append(fatigue_config.source)
    with claim_output(output, inputs) as output:
        return _post_process(items, fatigue_config, output, plots)


def _post_process(items, fatigue_config, output: Path, plots: bool) -> dict:
    """:func:`post_process` once the output is claimed."""
    from vivjax.post import _fatigue as fat
    from vivjax.post._stresses import circumference_angles

    window = fatigue_config.window if fatigue_config is not None else None
    cases = [
        read_case(Path(x[0]), float(x[1]), x[2] if len(x) > 2 else Path(x[0]).name, window)
        for x in items
    ]
    for x, case in zip(items, cases, strict=True):
        if len(x) > 3 and x[3] is not None:
            _check_sea_state(case, x[3])
    _same_mesh(cases)
    if cases[0].arc["joints"].size == 0:
        raise ConfigError(
            f"{cases[0].path}: the riser has {cases[0].model.n_segments} segment and no joint, "
            "where stresses and fatigue are evaluated; post-processing needs at least 2 "
            "segments or a clamped end"
        )
    warnings = [w for c in cases for w in c.warnings]
    st = _settings(fatigue_config)
    probs = [c.probability for c in cases]

    per_case_hot = [case_stresses(c, st) for c in cases]
    per_case_env = [case_envelopes(c, h) for c, h in zip(cases, per_case_hot, strict=True)]
    envelopes = combine_envelopes(per_case_env, probs)
    hot0 = per_case_hot[0]
    coords = dict(
        nodes=cases[0].arc["nodes"], segments=cases[0].arc["segments"], joints=hot0["arc"]
    )
    content = dict(
        cases=cases,
        coords=coords,
        envelopes=envelopes,
        fatigue_text=fatigue_config.text if fatigue_config is not None else "",
    )
    vm = max(
        ((*e["_vm_max"], c.name) for e, c in zip(per_case_env, cases, strict=True)),
        key=lambda x: x[0],
    )
    summary = dict(
        output=output,
        plots=[],
        warnings=warnings,
        cases=[
            dict(
                name=c.name,
                path=c.path,
                probability=c.probability,
                window=(float(c.time[0]), float(c.time[-1])),
                samples=int(c.time.size),
            )
            for c in cases
        ],
        max_von_mises=dict(value=vm[0], arc_length=vm[1], time=vm[2], case=vm[3]),
        max_hoop_bore=float(np.max(envelopes["hoop_stress"]["max"])),
        max_longitudinal=float(np.max(envelopes["longitudinal_stress"]["max"])),
    )

    if st.curve is not None:
        dff = fatigue_config.design_fatigue_factor
        primary = "dirlik" if st.method == "dirlik" else "rainflow"
        rates = [h[primary] for h in per_case_hot]
        rate = fat.combined_damage_rate(list(zip(rates, probs, strict=True)))
        theta = np.asarray(circumference_angles(st.n_points))
        out = fat.fatigue_output(
            hot0["arc"], theta, rate, st.curve, dff=dff, scf=st.scf, thickness=hot0["thickness"]
        )
        j = int(np.argmin(out["life"]))
        critical = dict(
            arc_length=float(hot0["arc"][j]),
            theta=float(out["critical_theta"][j]),
            life=float(out["life"][j]),
            dff=dff,
            curve=st.curve.name,
            environment=st.curve.environment,
            method=primary,
            index=j,
        )
        fat_content = dict(
            method=primary,
            out=out,
            per_case=np.stack(rates),
            critical=critical,
            source=st.curve.source,
        )
        if st.method == "both":
            d_rate = fat.combined_damage_rate(
                [(h["dirlik"], p) for h, p in zip(per_case_hot, probs, strict=True)]
            )
            d_out = fat.fatigue_output(hot0["arc"], theta, d_rate, st.curve, dff=dff)
            fat_content["dirlik"] = d_out
            jd = int(np.argmin(d_out["life"]))
            summary["critical_dirlik"] = dict(
                arc_length=float(hot0["arc"][jd]),
                theta=float(d_out["critical_theta"][jd]),
                life=float(d_out["life"][jd]),
            )
        fallback = sum(h["dirlik_fallback"] for h in per_case_hot)
        if fallback:
            warnings.append(
                f"Dirlik: {fallback} stress histories are too narrow-band for "
                "Dirlik's formula; their damage is the narrow-band (Rayleigh) "
                "estimate"
            )
        content["fatigue"] = fat_content
        summary["critical"] = critical

    write_post(output, content)
    if plots:
        folder = output.with_name(output.stem + "_plots")
        summary["plots"] = write_figures(folder, content, _title(cases))
    return summary


def _check_sea_state(case: CaseWindow, sea_state) -> None:
    """Refuse the result of a scatter cell whose sea differs from the cell's (Hs, Tp)."""
    waves = case.config.data["environment"].get("waves") or {}
    got = (waves.get("significant_height"), waves.get("peak_period"))
    theory = waves.get("theory", "none")
    ok = theory in ("jonswap", "pierson_moskowitz") and all(
        g is not None and abs(float(g) - w) <= 1e-9 * max(1.0, abs(w))
        for g, w in zip(got, sea_state, strict=True)
    )
    if not ok:
        raise ConfigError(
            f"{case.path}: its sea (environment.waves: theory {theory!r}, significant_height "
            f"{got[0]}, peak_period {got[1]}) is not that of its scatter cell ({case.name}: "
            f"Hs {sea_state[0]:g} m, Tp {sea_state[1]:g} s); run the sweep of this scatter "
            "diagram again"
        )


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and a.samefile(b))
    except OSError:
        return False


def _years(x: float) -> str:
    return "infinite (no damage in the window)" if not math.isfinite(x) else f"{x:.4g} years"


def post_from_args(args) -> int:
    """``vivjax post RESULT [--fatigue FATIGUE] [-o OUTPUT] [--no-plots]``."""
    result = Path(args.result)
    if not result.is_file():
        raise ConfigError(f"result file {str(result)!r} does not exist")
    fatigue = load_fatigue_config(args.fatigue) if args.fatigue else None
    if fatigue is not None and fatigue.load_cases:
        if not any(_same_file(result, c.result) for c in fatigue.load_cases):
            raise ConfigError(
                f"{result} is not one of the load cases of {args.fatigue}; "
                "name it in [[fatigue.load_cases]] (or, with fatigue.scatter, give one of "
                "the cells' result files) or leave load_cases out"
            )
        # (path, probability, name[, sea state (Hs, Tp)]), as post_process takes them
        cases: list[tuple[Path, float, str] | tuple[Path, float, str, tuple[float, float] | None]]
        cases = [(c.result, c.probability, c.name, c.sea_state) for c in fatigue.load_cases]
    else:
        cases = [(result, 1.0, result.name)]
    output = Path(args.output) if args.output else result.with_name(result.stem + ".post.h5")
    summary = post_process(cases, fatigue, output, plots=not args.no_plots)
    for line in summary["warnings"]:
        print(f"vivjax: warning: {line}", file=sys.stderr)
    for c in summary["cases"]:
        print(
            f"load case {c['name']} (probability {c['probability']:g}): t = "
            f"{c['window'][0]:g} to {c['window'][1]:g} s, {c['samples']} samples"
        )
    vm = summary["max_von_mises"]
    print(
        f"maximum von Mises stress {vm['value'] / 1e6:.4g} MPa at arc length "
        f"{vm['arc_length']:.6g} m, t = {vm['time']:g} s ({vm['case']})"
    )
    print(
        f"maximum Lame hoop stress at the bore {summary['max_hoop_bore'] / 1e6:.4g} MPa; "
        f"maximum axial + bending stress {summary['max_longitudinal'] / 1e6:.4g} MPa"
    )
    crit = summary.get("critical")
    if crit is not None:
        print(
            f"critical location: arc length {crit['arc_length']:.6g} m from the bottom, "
            f"angle {math.degrees(crit['theta']):.4g} deg; fatigue life "
            f"{_years(crit['life'])} (DFF {crit['dff']:g}, curve {crit['curve']} "
            f"{crit['environment']}, {crit['method']})"
        )
        d = summary.get("critical_dirlik")
        if d is not None:
            print(
                f"Dirlik: critical location arc length {d['arc_length']:.6g} m, angle "
                f"{math.degrees(d['theta']):.4g} deg; fatigue life {_years(d['life'])}"
            )
    else:
        print("no fatigue config (--fatigue): stresses and envelopes only")
    print(f"post-processing written to {summary['output']}")
    for p in summary["plots"]:
        print(f"figure written to {p}")
    return 0
