"""The sweep config's schema: the ``[sweep]`` table's keys (:data:`SWEEP_SCHEMA`), the
rules between them (:func:`structure_checks`), the responses a sweep reduces each case to
(:data:`RESPONSES`) and the time series it can keep (:data:`TIME_SERIES`), and the
reference generated from them (:func:`sweep_markdown`, ``docs/sweep.md``).
"""

from __future__ import annotations

from collections.abc import Callable

from vivjax._io.schema import ANY_TABLE, REQUIRED, Key, interval, schema_markdown, show

__all__ = [
    "MAX_RANGE_VALUES",
    "RESPONSES",
    "SWEEP_SCHEMA",
    "TIME_SERIES",
    "structure_checks",
    "sweep_markdown",
]


#: name: (dimension or None, units, long name). Displacements are about the mean position
#: over the window; in-line is the mean current normal to the local tangent, cross-flow the
#: tangent x in-line (vivjax.sweep._responses).
RESPONSES: dict[str, tuple[str | None, str, str]] = {
    "rms_ad_cf": ("node", "1", "RMS cross-flow displacement over the outer diameter"),
    "max_ad_cf": ("node", "1", "largest cross-flow displacement over the outer diameter"),
    "rms_ad_il": ("node", "1", "RMS in-line displacement over the outer diameter"),
    "max_ad_il": ("node", "1", "largest in-line displacement over the outer diameter"),
    "dominant_frequency": (
        None,
        "Hz",
        "peak of the cross-flow displacement spectrum at the "
        "node of largest RMS cross-flow displacement",
    ),
    "mean_cd": ("segment", "1", "mean in-line hydrodynamic force coefficient"),
    "rms_cd": ("segment", "1", "RMS about the mean of the in-line force coefficient"),
    "mean_cl": ("segment", "1", "mean cross-flow hydrodynamic force coefficient"),
    "rms_cl": ("segment", "1", "RMS about the mean of the cross-flow force coefficient"),
    "normal_current_speed": (
        "segment",
        "m/s",
        "mean current speed normal to the segment's mean tangent (the U of the force "
        "coefficients; Re = U D / nu)",
    ),
    "max_effective_tension": ("segment", "N", "largest effective tension"),
    "min_effective_tension": ("segment", "N", "smallest effective tension"),
    "max_bending_moment": ("joint", "N m", "largest bending moment"),
    "max_tensile_stress": ("segment", "Pa", "largest tensile stress (axial + bending)"),
}

#: time series kept per case with ``save_time_series = true``: name: (dimension, units, long
#: name), over the window's outputs.
TIME_SERIES: dict[str, tuple[str, str, str]] = {
    "displacement_cf": ("node", "m", "cross-flow displacement about the mean position"),
    "displacement_il": ("node", "m", "in-line displacement about the mean position"),
    "effective_tension": ("segment", "N", "effective tension"),
}


#: the most values of a range or logrange: more than any sweep runs, and few enough that
#: the cases are built and checked at once
MAX_RANGE_VALUES = 10_000


def _range(what: str) -> dict:
    return {
        "start": Key("float", None, "(key's)", f"first value of the {what}"),
        "stop": Key("float", None, "(key's)", f"last value (included) of the {what}"),
        "num": Key("int", None, "", "number of values", minimum=1, maximum=MAX_RANGE_VALUES),
    }


SWEEP_SCHEMA: dict = {
    "sweep": {
        "base": Key(
            "path",
            None,
            "",
            "model config file (TOML or YAML), relative to the "
            "sweep file; or give an inline [sweep.model] table",
        ),
        "model": ANY_TABLE,
        "scatter": Key(
            "path",
            None,
            "",
            "wave scatter diagram (CSV of significant_height, peak_period, "
            "probability; relative to the sweep file): one case per cell, the cell's Hs "
            "and Tp written into environment.waves (instead of [[sweep.parameters]])",
        ),
        "parameters": [
            {
                "key": Key(
                    "str",
                    REQUIRED,
                    "",
                    "dotted model-config key holding a number, e.g. "
                    "`environment.current.surface_speed`; an entry of an array of "
                    "tables by its index, `riser.supports.0.stiffness`",
                ),
                "index": Key(
                    "int",
                    None,
                    "",
                    "entry of a list key (0, 1, 2 = x, y, z of a "
                    "vector such as `riser.top.position`)",
                    minimum=0,
                ),
                "values": Key("floats", None, "(key's)", "the values"),
                "range": _range("linear range (numpy.linspace)"),
                "logrange": _range("geometric range (numpy.geomspace)"),
            }
        ],
        "combine": Key(
            "str",
            "product",
            "",
            "`product`: every combination, one dimension per "
            "parameter; `zip`: the i-th values of all parameters together, one "
            "`case` dimension",
            choices=("product", "zip"),
        ),
        "responses": {
            "window": interval(
                "[t_start, t_end] the responses are taken over, "
                "after the start-up transient; default the last half of "
                "simulation.duration",
                minimum=0.0,
            ),
            "keep": Key(
                "strs",
                None,
                "",
                "responses to keep (default all; see the responses table)",
                choices=tuple(RESPONSES),
            ),
            "save_time_series": Key(
                "bool",
                False,
                "",
                "also keep each case's displacements and effective tension over the window",
            ),
        },
        "execution": {
            "chunk_cases": Key(
                "int",
                16,
                "",
                "cases per compiled, vmapped chunk (a task on "
                "Dask; the unit of progress and of --resume)",
                minimum=1,
            ),
            "shard": Key(
                "bool",
                True,
                "",
                "split each chunk's cases over the local devices "
                "when there are several (GPUs, or forced host devices)",
            ),
            "case_results": Key(
                "bool",
                False,
                "",
                "also run each case as vivjax run does and write its result file into "
                "`<output stem>_cases/case_<i>.h5` (the input of vivjax post, e.g. the "
                "fatigue of a scatter diagram)",
            ),
        },
    }
}


def _given(table) -> bool:
    return isinstance(table, dict) and len(table) > 0


def structure_checks(raw: dict) -> Callable[[dict, Callable[[str], object]], None]:
    """Rules of the sweep table itself (run after the keys are valid)."""
    raw_sweep = raw.get("sweep", {}) if isinstance(raw, dict) else {}
    raw_params = raw_sweep.get("parameters", []) if isinstance(raw_sweep, dict) else []

    def checks(data, add):
        s = data["sweep"]
        if s["base"] is None and s["model"] is None:
            add(
                'sweep: give the base model, either base = "riser.toml" (a model config '
                "file) or an inline [sweep.model] table"
            )
        if s["base"] is not None and s["model"] is not None:
            add("sweep.base and sweep.model: give one base model, not both")
        if not s["parameters"]:
            add(
                "sweep.parameters: at least one [[sweep.parameters]] table (key and values) "
                "is needed"
            )
        for i, p in enumerate(s["parameters"]):
            where = f"sweep.parameters.{i}"
            r = raw_params[i] if i < len(raw_params) and isinstance(raw_params[i], dict) else {}
            given = [
                k
                for k in ("values", "range", "logrange")
                if (k == "values" and "values" in r) or (k != "values" and _given(r.get(k)))
            ]
            if len(given) != 1:
                got = f" (got {' and '.join(given)})" if given else ""
                add(f"{where}: give exactly one of values, range and logrange{got}")
                continue
            kind = given[0]
            if kind != "values":
                rng = p[kind]
                missing = [k for k in ("start", "stop", "num") if rng[k] is None]
                if missing:
                    add(f"{where}.{kind}: needs start, stop and num (missing {', '.join(missing)})")
                elif kind == "logrange" and (rng["start"] <= 0 or rng["stop"] <= 0):
                    add(f"{where}.logrange = {show(r.get(kind))}: start and stop must be > 0")
        lengths = [
            _count(p, raw_params[i] if i < len(raw_params) else {})
            for i, p in enumerate(s["parameters"])
        ]
        if s["combine"] == "zip" and len(set(n for n in lengths if n is not None)) > 1:
            first = lengths[0]
            for i, n in enumerate(lengths[1:], start=1):
                if n is not None and n != first:
                    add(
                        f"sweep.parameters.{i}: {n} values, but sweep.parameters.0 has "
                        f"{first}; combine = 'zip' needs the same number of values in each"
                    )
        seen = {}
        for i, p in enumerate(s["parameters"]):
            ident = (p["key"], p["index"])
            if ident in seen:
                name = p["key"] if p["index"] is None else f"{p['key']}[{p['index']}]"
                add(
                    f"sweep.parameters.{i}: the same key as sweep.parameters.{seen[ident]} ({name})"
                )
            seen.setdefault(ident, i)
        keep = s["responses"]["keep"]
        if keep is not None and not keep:
            add("sweep.responses.keep = []: name at least one response (or leave keep out for all)")

    return checks


def _count(p: dict, raw_p) -> int | None:
    if isinstance(raw_p, dict) and "values" in raw_p and p["values"] is not None:
        return len(p["values"])
    for kind in ("range", "logrange"):
        if isinstance(raw_p, dict) and _given(raw_p.get(kind)) and p[kind]["num"] is not None:
            return p[kind]["num"]
    return None


def sweep_markdown() -> str:
    """The sweep config reference and the responses, as Markdown tables."""
    rows = ["| response | per | units | meaning |", "|---|---|---|---|"]
    for name, (dim, units, doc) in RESPONSES.items():
        rows.append(f"| `{name}` | {dim or 'case'} | {units} | {doc} |")
    series = ["| time series | per | units | meaning |", "|---|---|---|---|"]
    for name, (dim, units, doc) in TIME_SERIES.items():
        series.append(f"| `time_series/{name}` | time, {dim} | {units} | {doc} |")
    return (
        schema_markdown(SWEEP_SCHEMA) + "\n" + "\n".join(rows) + "\n\n" + "\n".join(series) + "\n"
    )
