"""What a fit writes: the fitted tables, the simulated observations, and plots.

:func:`write_fit` writes the fitted tables in the :func:`vivjax._io.tables.save_tables`
format with ``/<key>/covariance`` and ``/fit`` (loss history, message, config text).
:func:`plot_fit` draws with :class:`matplotlib.figure.Figure` only (no pyplot, the global
backend untouched) into the folder that :func:`plots_folder` resolves: the command-line
folder as given; else ``[calibration.output] plots``, a relative one against the folder of
the fitted-table file; else ``<output stem>_plots`` next to that file.

Imports :mod:`vivjax._io.tables`, :mod:`vivjax._physics.coefficients` and, of the calibration
package, parameters, setups, losses, config, problem, optimise and covariance.
"""

from __future__ import annotations

import os
import uuid
from pathlib import Path

import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np
from matplotlib.figure import Figure

from vivjax._io.record_rules import _MEASURED
from vivjax._io.tables import save_tables
from vivjax._physics.coefficients import CoefficientTable
from vivjax.calibration._bootstrap import Bootstrap
from vivjax.calibration._config import CalibrationConfig
from vivjax.calibration._covariance import Uncertainty, per_key
from vivjax.calibration._losses import (
    FlexibleRunData,
    flexible_statistics,
    simulate_flexible_observations,
    simulate_observations,
    with_coefficients,
)
from vivjax.calibration._noise import WARNING, NoiseCheck
from vivjax.calibration._optimise import FitResult
from vivjax.calibration._parameters import (
    EXCITATION_CURVE_KEYS,
    LIFT_CONSTANT_KEYS,
    LIFT_TABLE_GROUPS,
)
from vivjax.calibration._problem import CalibrationProblem
from vivjax.calibration._setups import CHANNELS

__all__ = ["fitted_tables", "plot_fit", "plots_folder", "simulated_observations", "write_fit"]

_UNITS = {"displacement_cf": "m", "displacement_il": "m", "force_drag": "N", "force_lift": "N"}


def plots_folder(
    config: CalibrationConfig, output: str | os.PathLike, override: str | os.PathLike | None = None
) -> Path | None:
    """Where the plots of a fit written to ``output`` go (None: no plots).

    ``override`` (the command line's folder) as given; else, when ``write_plots``,
    ``config.plots`` against the folder of ``output`` (an absolute folder stays), or
    ``<output stem>_plots`` in that folder.
    """
    if override is not None:
        return Path(override)
    if not config.write_plots:
        return None
    output = Path(output)
    if config.plots is None:
        return output.parent / f"{output.stem}_plots"
    return output.parent / config.plots


def _group(key: str) -> str:
    """The group of the fitted-table file that holds the table of parameter ``key``."""
    return LIFT_TABLE_GROUPS.get(key, key)


def fitted_tables(problem: CalibrationProblem, values: dict) -> dict[str, CoefficientTable]:
    """The fitted coefficients as tables, by group of the fitted-table file (a constant
    becomes a one-point reynolds table at the geometric mean Re of the runs, constant
    everywhere). The excitation table of the response lift model goes to group ``lift``,
    where ``hydrodynamics.lift_model.excitation = "<file>.h5"`` reads it; so does the
    excitation curve family's table (its parameters fitted, sampled on the built-in
    grid) when the curve's parameters are calibrated."""
    reynolds = [n["reynolds"] for notes in problem.notes for n in notes]
    re_mid = float(np.exp(np.mean(np.log(np.maximum(reynolds, 1.0)))))
    source = (
        f"vivjax calibrate: fitted to {', '.join(p.name for p in problem.config.records)} "
        f"(terms {', '.join(problem.config.terms)})"
    )
    out: dict[str, CoefficientTable] = {}
    for spec in problem.parameters.table_specs:
        if spec.reynolds is None:
            out[spec.key] = CoefficientTable(
                ("reynolds",), (np.array([re_mid]),), np.asarray(values[spec.key]), source, spec.key
            )
        else:
            table = problem.parameters.coefficient(spec, np.asarray(values[spec.key]), source)
            assert isinstance(table, CoefficientTable)  # spec.reynolds is set
            out[_group(spec.key)] = table
    curve = problem.parameters.excitation_curve({k: jnp.asarray(v) for k, v in values.items()})
    if curve is not None:
        source = source.replace("vivjax calibrate:", "vivjax calibrate, excitation curve:", 1)
        out["lift"] = jax.tree.map(np.asarray, curve.table(source))
    return out


def write_fit(
    path: str | os.PathLike,
    problem: CalibrationProblem,
    result: FitResult,
    uncertainty: Uncertainty | None = None,
    noise: NoiseCheck | None = None,
    bootstrap: Bootstrap | None = None,
) -> None:
    """Write the fitted tables (``save_tables`` format, loadable by ``[hydrodynamics]``;
    the excitation table in group ``lift``, loadable by ``lift_model.excitation``),
    ``/<group>/covariance`` (n, n) per table, and ``/fit`` with ``loss_history`` and
    the attributes ``iterations``, ``converged``, ``message``, ``method``,
    ``residual_variance``, ``config`` (the config text). With an ``uncertainty``
    (:func:`~vivjax.calibration._covariance.fit_uncertainty`) also ``/<group>/identified``
    (n,) per table (1: identified or fixed, 0: not identified; a lift constant: the
    attribute ``identified``), ``/fit/singular_values`` and the attributes
    ``degrees_of_freedom``, ``n_data``, ``singular_value_rtol`` and ``warnings`` (one
    line each, empty when none). With a ``noise`` check
    (:func:`~vivjax.calibration._noise.noise_check`) also the attributes
    ``model_explains_data`` (1 or 0), ``residual_noise_ratio`` and ``noise_factor``, and
    ``noise_warning`` (the warning text, empty when the residuals are noise), and the
    group ``/fit/noise`` (:func:`_write_noise`: per run its rho and the noise level of
    each channel the check used, with its source). With a
    ``bootstrap`` (:func:`~vivjax.calibration._bootstrap.bootstrap_uncertainty`, whose
    covariance is then ``result.covariance``) also ``/fit/bootstrap_values`` (refits,
    free entries) and the attributes ``uncertainty_method = "bootstrap"`` and
    ``bootstrap_failed``; else ``uncertainty_method = "gauss_newton"``. Written
    atomically."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{uuid.uuid4().hex[:8]}.tmp.h5")
    try:
        save_tables(tmp, fitted_tables(problem, result.values))
        identified = (
            per_key(problem, uncertainty.identified, True) if uncertainty is not None else None
        )
        with h5py.File(tmp, "a") as f:
            for spec in problem.parameters.table_specs:
                key = spec.key
                if result.covariance is not None:
                    _dimensionless(
                        f[_group(key)],
                        "covariance",
                        result.covariance[key],
                        f"Gauss-Newton covariance of the {key} values",
                    )
                if identified is not None:
                    _dimensionless(
                        f[_group(key)],
                        "identified",
                        identified[key].astype(np.int8),
                        f"1 where the {key} value is identified by the data or fixed, else 0",
                    )
            g = f.create_group("fit")
            scalars = (*LIFT_CONSTANT_KEYS, *EXCITATION_CURVE_KEYS)
            lift_keys = [k for k in problem.parameters.keys if k in scalars]
            if lift_keys:
                lm = g.create_group("lift_model")
                for key in lift_keys:
                    ds = _dimensionless(
                        lm,
                        key,
                        np.asarray(result.values[key]).reshape(()),
                        f"fitted wake-oscillator constant {LIFT_CONSTANT_KEYS[key]}"
                        if key in LIFT_CONSTANT_KEYS
                        else f"fitted excitation curve parameter {EXCITATION_CURVE_KEYS[key]}",
                    )
                    if result.covariance is not None:
                        ds.attrs["variance"] = float(result.covariance[key][0, 0])
                    if identified is not None:
                        ds.attrs["identified"] = int(identified[key][0])
            _dimensionless(
                g,
                "loss_history",
                result.loss_history,
                "loss at each iteration (the last: at the fitted values)",
            )
            g.attrs["iterations"] = result.iterations
            g.attrs["converged"] = result.converged
            g.attrs["message"] = result.message
            g.attrs["method"] = problem.config.method
            g.attrs["terms"] = ", ".join(problem.config.terms)
            if result.residual_variance is not None:
                g.attrs["residual_variance"] = result.residual_variance
            if uncertainty is not None:
                _dimensionless(
                    g,
                    "singular_values",
                    uncertainty.singular_values,
                    "singular values of the column-scaled Jacobian",
                )
                g.attrs["degrees_of_freedom"] = uncertainty.degrees_of_freedom
                g.attrs["n_data"] = uncertainty.n_data
                g.attrs["singular_value_rtol"] = uncertainty.rtol
                g.attrs["warnings"] = "\n".join(uncertainty.warnings)
            g.attrs["uncertainty_method"] = "gauss_newton" if bootstrap is None else "bootstrap"
            if bootstrap is not None:
                _dimensionless(
                    g, "bootstrap_values", bootstrap.values, "free values of each bootstrap refit"
                )
                g.attrs["bootstrap_failed"] = bootstrap.failed
            if noise is not None:
                g.attrs["model_explains_data"] = int(noise.explained)
                g.attrs["residual_noise_ratio"] = noise.ratio
                g.attrs["noise_factor"] = noise.factor
                g.attrs["noise_warning"] = "" if noise.explained else WARNING
                _write_noise(g, noise)
            g.attrs["config"] = problem.config.text
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _write_noise(fit: h5py.Group, noise: NoiseCheck) -> None:
    """``/fit/noise``: one group ``run_<i>`` per run of the check (in the problem's order,
    i from 0) with the attributes ``record`` (the record's path), ``run`` (the run's name)
    and ``residual_noise_ratio`` (rho of the run), and one dataset per channel whose
    noise the check used (:attr:`NoiseCheck.noise_levels`): the noise standard deviation,
    () or one per sensor, gauge or target in record order, with ``units`` (the channel's),
    ``long_name`` and ``source`` (``record``: the record's ``noise_std``; ``estimated``:
    from the samples in the run's window)."""
    group = fit.create_group("noise")
    group.attrs["residual_sum_squares"] = noise.residual_sum_squares
    group.attrs["noise_sum_squares"] = noise.noise_sum_squares
    for i, key in enumerate(noise.run_ratios):
        run = group.create_group(f"run_{i}")
        run.attrs["record"] = key[0]
        run.attrs["run"] = key[1]
        run.attrs["residual_noise_ratio"] = noise.run_ratios[key]
        for channel, level in noise.noise_levels.get(key, {}).items():
            ds = run.create_dataset(channel, data=np.asarray(level, dtype=np.float64))
            ds.attrs["units"] = _MEASURED[channel][0]
            ds.attrs["long_name"] = f"noise standard deviation of the {_MEASURED[channel][3]}"
            ds.attrs["source"] = noise.noise_sources[key][channel]


def _dimensionless(group: h5py.Group, name: str, data, long_name: str) -> h5py.Dataset:
    """A dataset ``name`` of ``data`` in ``group`` with ``units = "1"`` and ``long_name``."""
    ds = group.create_dataset(name, data=data)
    ds.attrs["units"] = "1"
    ds.attrs["long_name"] = long_name
    return ds


def _coefficients(problem: CalibrationProblem, values: dict) -> tuple:
    """``(hydrodynamics, lift fields)`` of the problem at the coefficient ``values``."""
    values = {k: jnp.asarray(v) for k, v in values.items()}
    hydro = problem.parameters.hydrodynamics(problem.base_hydrodynamics, values)
    return hydro, problem.parameters.lift_fields(values)


def simulated_observations(problem: CalibrationProblem, values: dict) -> list[tuple]:
    """Per rigid-cylinder batch: ``(names, ts (runs, nt), mask, simulated (runs, channels,
    nt), measured)`` at ``values`` (NumPy), for plots and reports."""
    hydro, lift = _coefficients(problem, values)
    out = []
    for b, names in zip(problem.batches, problem.run_names, strict=True):
        if isinstance(b.data, FlexibleRunData):
            continue

        def one(model, data, b=b):
            return simulate_observations(with_coefficients(model, hydro, lift), data, b.settings)

        sim = eqx.filter_jit(jax.vmap(one))(b.models, b.data)
        out.append(
            (
                names,
                np.asarray(b.data.ts),
                np.asarray(b.data.mask),
                np.asarray(sim),
                np.asarray(b.data.measured) * np.asarray(b.data.present)[..., None],
            )
        )
    return out


def simulated_flexible_statistics(problem: CalibrationProblem, values: dict) -> list[tuple]:
    """Per flexible-riser batch: ``(names, record path, sensor arc lengths (sensors,),
    measured and simulated RMS cross-flow acceleration (runs, sensors), measured and
    simulated modal amplitudes (runs, modes))`` at ``values`` (NumPy)."""
    hydro, lift = _coefficients(problem, values)
    out = []
    for b, names, path in zip(
        problem.batches, problem.run_names, problem.batch_records, strict=True
    ):
        if not isinstance(b.data, FlexibleRunData):
            continue

        def one(model, data, b=b):
            model = with_coefficients(model, hydro, lift)
            cf, _, tension = simulate_flexible_observations(model, data, b.settings)
            rms, _, modal, _, _ = flexible_statistics(cf, tension, data)
            return rms, modal

        rms, modal = eqx.filter_jit(jax.vmap(one))(b.models, b.data)
        record = problem.records[list(problem.config.records).index(path)]
        sensors = np.asarray(record.model.sensor_arc_length, dtype=float)
        out.append(
            (
                names,
                path,
                sensors,
                np.asarray(b.data.rms),
                np.asarray(rms),
                np.asarray(b.data.modal),
                np.asarray(modal),
            )
        )
    return out


def _safe_name(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in name)


def plot_fit(
    folder: str | os.PathLike, problem: CalibrationProblem, result: FitResult
) -> list[Path]:
    """PNG plots in ``folder`` (created): the loss history; per rigid-cylinder run, the
    measured and fitted time series of each measured channel; per flexible-riser record,
    the measured and fitted RMS cross-flow acceleration along the riser and modal
    amplitudes of every run. Returns the paths written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(5, 3.5))
    ax = fig.subplots()
    ax.semilogy(result.loss_history)
    ax.set_xlabel("iteration")
    ax.set_ylabel("loss")
    fig.tight_layout()
    written = [folder / "loss_history.png"]
    fig.savefig(written[-1], dpi=100)
    for names, ts, mask, sim, meas in simulated_observations(problem, result.values):
        for i, name in enumerate(names):
            used = [c for c in range(len(CHANNELS)) if np.any(meas[i, c])]
            if not used:
                continue
            fig = Figure(figsize=(7, 2.2 * len(used)))
            axes = fig.subplots(len(used), 1, squeeze=False)[:, 0]
            keep = mask[i] > 0
            for ax, c in zip(axes, used, strict=True):
                ax.plot(ts[i][keep], meas[i, c][keep], ".", ms=2, label="measured")
                ax.plot(ts[i][keep], sim[i, c][keep], "-", label="fitted")
                ax.set_ylabel(f"{CHANNELS[c]} ({_UNITS[CHANNELS[c]]})")
            axes[0].set_title(f"run {name}")
            axes[0].legend(loc="upper right")
            axes[-1].set_xlabel("time (s)")
            fig.tight_layout()
            written.append(folder / f"run_{_safe_name(name)}.png")
            fig.savefig(written[-1], dpi=100)
    for names, path, sensors, rms_m, rms_s, modal_m, modal_s in simulated_flexible_statistics(
        problem, result.values
    ):
        fig = Figure(figsize=(9, 4.2))
        ax_rms, ax_modal = fig.subplots(1, 2)
        modes = np.arange(1, modal_m.shape[1] + 1)
        handles = []
        for i, name in enumerate(names):
            (line,) = ax_rms.plot(sensors, rms_s[i], "-", label=name)
            handles.append(line)
            ax_rms.plot(sensors, rms_m[i], "o", ms=4, color=line.get_color())
            ax_modal.plot(modes, modal_s[i], "-", color=line.get_color())
            ax_modal.plot(modes, modal_m[i], "o", ms=4, color=line.get_color())
        ax_rms.set_xlabel("arc length from the bottom (m)")
        ax_rms.set_ylabel("RMS cross-flow acceleration (m/s2)")
        ax_modal.set_xlabel("mode")
        quantity = problem.config.modal_quantity
        ax_modal.set_ylabel(
            "modal displacement amplitude (m)"
            if quantity == "displacement"
            else "modal acceleration amplitude (m/s2)"
        )
        ax_modal.set_xticks(modes)
        fig.legend(handles=handles, loc="lower center", ncol=min(len(names), 8), fontsize=8)
        fig.suptitle(
            f"{Path(path).name}: lines fitted ({_fitted_text(result.values)}), dots measured",
            fontsize=10,
        )
        fig.tight_layout(rect=(0, 0.07, 1, 1))
        written.append(folder / f"flexible_{_safe_name(Path(path).stem)}.png")
        fig.savefig(written[-1], dpi=100)
    return written


def _fitted_text(values: dict) -> str:
    """``key = value`` of the constant coefficients among ``values`` (for a title)."""
    parts = [f"{k} = {float(v[0]):.4g}" for k, v in values.items() if np.size(v) == 1]
    return ", ".join(parts) or "the fitted tables"
