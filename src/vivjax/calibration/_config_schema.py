"""The calibration config's schema: :data:`SCHEMA`, every key of the ``[calibration]``
table for the config engine (:mod:`vivjax._io.schema`), with the table of one free
coefficient (:data:`PARAMETER_SCHEMA`), the coefficients a config may fit
(:data:`PARAMETER_KEYS`) and the loss terms it may name (:data:`ALL_TERMS`).
``docs/calibration.md``'s key tables are generated from it.
"""

from __future__ import annotations

from vivjax._io.config import MAX_SEGMENTS, solver_keys
from vivjax._io.config import SCHEMA as MODEL_SCHEMA
from vivjax._io.schema import REQUIRED, Key, MapOf, interval, scalar_or_list
from vivjax._io.schema import positive as _pos
from vivjax._physics.coefficients import AXIS_NAMES, COEFFICIENT_KEYS
from vivjax.calibration._losses import FLEXIBLE_TERMS, TERMS
from vivjax.calibration._modal import MODE_SHAPES
from vivjax.calibration._parameters import (
    EXCITATION_CURVE_KEYS,
    LIFT_CONSTANT_KEYS,
    LIFT_TABLE_KEYS,
    TRANSFORMS,
)
from vivjax.calibration._setups import CHANNELS, ORIENTATIONS

__all__ = ["ALL_TERMS", "PARAMETER_KEYS", "PARAMETER_SCHEMA", "RUNS_PER_BATCH", "SCHEMA"]

#: Every loss term a config may name (rigid-cylinder and flexible-riser terms).
ALL_TERMS: tuple[str, ...] = tuple(dict.fromkeys((*TERMS, *FLEXIBLE_TERMS)))
#: Runs of a record simulated together by Adam and Levenberg-Marquardt, by default.
RUNS_PER_BATCH = 8
#: Every coefficient a config may fit.
PARAMETER_KEYS: tuple[str, ...] = (
    *COEFFICIENT_KEYS,
    *LIFT_CONSTANT_KEYS,
    *LIFT_TABLE_KEYS,
    *EXCITATION_CURVE_KEYS,
)


#: One ``[calibration.parameters.<key>]`` table. ``initial`` may also be a list (one value
#: per grid point) and ``free`` a list of flags.
PARAMETER_SCHEMA: dict = {
    "reynolds": Key(
        "floats",
        None,
        "",
        "Reynolds grid of a table, strictly increasing (none: one constant)",
        minimum=0.0,
        exclusive_minimum=True,
    ),
    **{
        axis: Key(
            "floats",
            None,
            "",
            f"{axis} grid of a table with that further axis (needs reynolds), increasing",
        )
        for axis in AXIS_NAMES[1:]
    },
    "initial": scalar_or_list(
        "float",
        "starting value (a list: one per grid point, C order, reynolds slowest)",
        default=1.0,
    ),
    "free": scalar_or_list("bool", "fit the value (a list: one flag per grid point)", default=True),
    "bounds": Key("floats", None, "", "[lo, hi] of the 'bounded' transform"),
    "transform": Key(
        "str",
        None,
        "",
        "how the optimised number maps to the value (default 'bounded' with bounds, else 'log')",
        choices=TRANSFORMS,
    ),
}

SCHEMA: dict = {
    "calibration": {
        "records": Key("strs", REQUIRED, "", "record files (HDF5), relative to the config"),
        "runs": Key("strs", [], "", "runs to fit (empty: every run of every record)"),
        "model": {
            "segments": Key(
                "int",
                None,
                "",
                "segments of the set-up (rigid cylinders: 1; flexible risers: default 12)",
                minimum=1,
                maximum=MAX_SEGMENTS,
            ),
            "motion": Key(
                "str",
                "harmonic",
                "",
                "forced_cf runs: a sine fitted to forced_motion_cf, or the samples as a table",
                choices=("harmonic", "table"),
            ),
            "orientation": Key(
                "str",
                "vertical",
                "",
                "flexible risers: vertical (gravity along the riser) or horizontal",
                choices=ORIENTATIONS,
            ),
            "modes": Key("int", 4, "", "flexible risers: modes of the modal analysis", minimum=1),
            "mode_shapes": Key(
                "str",
                "sine",
                "",
                "flexible risers: sin(k pi s / L), or the cross-flow modes of the model",
                choices=MODE_SHAPES,
            ),
            "modal_quantity": Key(
                "str",
                "displacement",
                "",
                "flexible risers: modal amplitudes of displacement (double-integrated) or of "
                "acceleration",
                choices=("displacement", "acceleration"),
            ),
            "modal_cutoff": _pos(
                "cut-off of the double integration (default 0.3 times the "
                "measured dominant frequency)",
                "Hz",
                None,
            ),
        },
        "hydrodynamics": MODEL_SCHEMA["hydrodynamics"],
        "data": {
            "window": interval(
                "[t_start, t_end] of the fitted samples, record time (default: every sample)"
            ),
            "run_windows": MapOf(
                interval("[t_start, t_end] of the run's fitted samples, record time"),
                "the window of a run by its name (instead of data.window and the record's)",
            ),
            "max_samples": Key(
                "int", 400, "", "samples of a run at most (every k-th is kept)", minimum=4
            ),
            "warmup": _pos("time simulated before the first fitted sample", "s", 0.0, False),
            "exclude_sensors": Key(
                "strs",
                [],
                "",
                "flexible risers: sensors left out of the loss, by name: a1, a2, ... the "
                "accelerometers, g1, g2, ... the strain gauges, t1, t2, ... the tracking targets "
                "(in record order)",
            ),
            "stop_gradient_warmup": Key(
                "bool",
                True,
                "",
                "the warm-up is a solve of its own whose end state carries no gradient",
            ),
        },
        "simulation": {
            **solver_keys(
                rtol=1.0e-7,
                atol=1.0e-9,
                max_steps_doc="step budget of each solve (default: from the "
                "model and the simulated span, as for `vivjax run`)",
                solver_doc="time integrator",
            ),
            "runs_per_batch": Key(
                "int",
                RUNS_PER_BATCH,
                "",
                "Adam and Levenberg-Marquardt: runs of a record simulated together (one vmap); "
                "a record's runs are split into batches of nearly equal size, at most this",
                minimum=1,
            ),
            "kinematic": Key(
                "str",
                "auto",
                "",
                "auto: no solve when every degree of freedom "
                "is prescribed and the lift model has no states",
                choices=("auto", "never"),
            ),
        },
        "parameters": {key: PARAMETER_SCHEMA for key in PARAMETER_KEYS},
        "loss": {
            "terms": Key("strs", ["time_series"], "", "loss terms", choices=ALL_TERMS),
            "weights": {
                t: Key("float", None, "", f"weight of {t} (default 1)", minimum=0.0)
                for t in ALL_TERMS
            },
            "channels": Key(
                "strs",
                None,
                "",
                "channels of the time_series term (default: every measured one)",
                choices=CHANNELS,
            ),
            "smoothness": _pos(
                "weight of the roughness of the tables: squared second differences "
                "along every axis (log10 Re, linear in the others)",
                "",
                0.0,
                False,
            ),
        },
        "optimizer": {
            "method": Key(
                "str",
                "adam",
                "",
                "optimiser: adam, lbfgs (optax) or levenberg_marquardt (optimistix)",
                choices=("adam", "lbfgs", "levenberg_marquardt"),
            ),
            "learning_rate": _pos("Adam step size", "", 0.05),
            "iterations": Key("int", 300, "", "iterations at most", minimum=0),
            "tolerance": _pos(
                "stop when the loss changes by less than this fraction (0: never)", "", 0.0, False
            ),
            "checkpoint_every": Key("int", 10, "", "iterations between checkpoints", minimum=1),
            "memory_size": Key("int", 10, "", "L-BFGS memory", minimum=1),
        },
        "distributed": {
            "runs_per_task": Key(
                "int",
                None,
                "",
                "runs of one Dask task of `vivjax calibrate --workers/--scheduler`, in whole "
                "batches (default: the batches split into one group per worker); the fit is "
                "the same to the last bit",
                minimum=1,
            ),
        },
        "uncertainty": {
            "method": Key(
                "str",
                "gauss_newton",
                "",
                "error bars: gauss_newton (s^2 (J^T J)^+ at the optimum) or bootstrap "
                "(refits over runs resampled with replacement)",
                choices=("gauss_newton", "bootstrap"),
            ),
            "samples": Key("int", 100, "", "bootstrap: resamples (refits)", minimum=2),
            "seed": Key("int", 0, "", "bootstrap: seed of the resampling", minimum=0),
        },
        "output": {
            "write_plots": Key("bool", True, "", "write PNG plots of the fit"),
            "plots": Key(
                "path",
                None,
                "",
                "folder of the plots; a relative one is taken "
                "against the folder of the fitted-table file (default: "
                "<output stem>_plots next to it)",
            ),
        },
    }
}
