"""The processing steps of ``vivjax record import`` on one run, in the order and with the
equations :mod:`vivjax._io.record_import` lists: the steady interval from the carriage speed
(:func:`detect_steady`), the rest intervals, calibration, offset and drift removal, the
Butterworth low-pass, resampling, the record's datasets and the noise estimate over the
pre-run rest interval, with the provenance attributes of every step.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from vivjax._io.record_import_schema import (
    _PER_POSITION,
    CHANNEL_UNITS,
    SPEED_UNITS,
    TIME_UNITS,
    _Channel,
)
from vivjax._io.records import Run
from vivjax._io.schema import show
from vivjax._io.tank_csv import _read_columns, _uniform_grid
from vivjax._io.tank_record import _channel_attrs, _slot_key

__all__ = ["detect_steady"]


def _moving_average(x: np.ndarray, width: int) -> np.ndarray:
    if width <= 1:
        return x
    kernel = np.ones(width)
    return np.convolve(x, kernel, "same") / np.convolve(np.ones_like(x), kernel, "same")


def _longest_run(mask: np.ndarray) -> tuple[int, int] | None:
    """(first, last) index of the longest stretch of True, or None."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    if starts.size == 0:
        return None
    k = int(np.argmax(ends - starts))
    return int(starts[k]), int(ends[k])


def detect_steady(
    time, speed, steady: dict, fs: float
) -> tuple[int, int, float, float, np.ndarray] | None:
    """The steady interval of a run from its carriage speed (m/s).

    Returns ``(i0, i1, plateau, band, smoothed)``: the first and last sample of the longest stretch
    where the (smoothed) speed magnitude is within ``band = max(tolerance,
    relative_tolerance * plateau)`` of the plateau, the plateau being the median over that
    stretch (a fixed point, started from the median of the samples above half the top
    speed), and the smoothed speed magnitude. ``None`` when the carriage never moves.
    """
    width = int(round(steady["smoothing"] * fs)) // 2 * 2 + 1
    s = _moving_average(np.abs(speed), width)
    top = float(np.max(s))
    if not top > 0:
        return None
    plateau = float(np.median(s[s >= 0.5 * top]))
    found = None
    for _ in range(50):
        band = max(steady["tolerance"], steady["relative_tolerance"] * plateau)
        run = _longest_run(np.abs(s - plateau) <= band)
        if run is None:
            break
        new = float(np.median(s[run[0] : run[1] + 1]))
        if run == found and new == plateau:
            break
        found, plateau = run, new
    if found is None:
        return None
    band = max(steady["tolerance"], steady["relative_tolerance"] * plateau)
    return found[0], found[1], plateau, band, s


@dataclass
class _RunResult:
    run: Run
    attrs: dict
    dataset_attrs: dict
    summary: str


def _interval_mask(t: np.ndarray, span) -> np.ndarray:
    return (t >= span[0] - 1e-12) & (t <= span[1] + 1e-12)


def _process_run(i, run_cfg, channels, cfg, base_dir, positions, problems):
    """One run through the steps; None (with problems appended) when it cannot be."""
    from scipy import signal

    path = Path(run_cfg["file"]).expanduser()
    path = path if path.is_absolute() else base_dir / path
    tag = f"runs.{i} ({run_cfg['name']!r})"
    wanted = {run_cfg["time_column"]: f"runs.{i}.time_column"}
    wanted.setdefault(run_cfg["speed_column"], f"runs.{i}.speed_column")
    for ch in channels:
        wanted.setdefault(ch.column, f"{ch.key}.column")
    columns = _read_columns(path, cfg["csv"], wanted, problems)
    if columns is None:
        return None
    time_raw = columns[run_cfg["time_column"]] * TIME_UNITS[run_cfg["time_units"]]
    grid = _uniform_grid(time_raw, path, run_cfg["time_column"], problems)
    if grid is None:
        return None
    t0, dt, jitter = grid
    fs = 1.0 / dt
    n = time_raw.size
    t = t0 + dt * np.arange(n)
    speed = (
        columns[run_cfg["speed_column"]]
        * run_cfg["speed_scale"]
        * SPEED_UNITS[run_cfg["speed_units"]]
    )
    proc = cfg["processing"]
    steady = proc["steady"]
    found = detect_steady(t, speed, steady, fs)
    if found is None:
        problems.append(
            f"{tag}: the carriage speed (column {run_cfg['speed_column']!r}) is zero "
            "throughout; no steady interval"
        )
        return None
    i0, i1, plateau, band, smooth = found
    duration = t[i1] - t[i0]
    if duration < steady["min_duration"]:
        problems.append(
            f"{tag}: no steady interval of processing.steady.min_duration = "
            f"{steady['min_duration']:g} s: the carriage speed stays within {band:.3g} m/s of "
            f"its plateau {plateau:.4g} m/s for {duration:.3g} s at most (relative_tolerance = "
            f"{steady['relative_tolerance']:g}, tolerance = {steady['tolerance']:g} m/s)"
        )
        return None
    window = (t[i0] + steady["trim_start"], t[i1] - steady["trim_end"])
    if not window[1] - window[0] > 0:
        problems.append(
            f"{tag}: trim_start + trim_end = "
            f"{steady['trim_start'] + steady['trim_end']:g} s leave nothing of the "
            f"steady interval [{t[i0]:.6g}, {t[i1]:.6g}] s"
        )
        return None
    in_window = _interval_mask(t, window)

    # rest intervals: before the carriage leaves the band about zero, after it comes back
    zero_cfg = proc["zero"]
    moving = np.flatnonzero(smooth > band)
    rest = {}
    if run_cfg["pre_run"] is not None:
        rest["pre_run"] = (tuple(run_cfg["pre_run"]), "given")
    elif moving.size and moving[0] > 0:
        rest["pre_run"] = ((t[0], t[moving[0] - 1]), "detected")
    if run_cfg["post_run"] is not None:
        rest["post_run"] = (tuple(run_cfg["post_run"]), "given")
    elif moving.size and moving[-1] < n - 1:
        start = t[moving[-1] + 1] + zero_cfg["settle"]
        if start < t[-1]:
            rest["post_run"] = ((start, t[-1]), "detected")
    masks = {}
    for name, (span, how) in list(rest.items()):
        mask = _interval_mask(t, span)
        long_enough = span[1] - span[0] >= zero_cfg["min_rest_duration"]
        if mask.sum() < 2 or (how == "detected" and not long_enough):
            del rest[name]
        else:
            masks[name] = mask

    def named(chs: list[_Channel]) -> str:
        text = ", ".join(f"{ch.key} ({ch.name!r})" for ch in chs[:3])
        return text + (f" and {len(chs) - 3} more" if len(chs) > 3 else "")

    needs = {
        "pre_run": ("zero = 'pre_run'", [ch for ch in channels if ch.zero == "pre_run"]),
        "post_run": (
            "drift = 'linear' with zero = 'pre_run'",
            [ch for ch in channels if ch.zero == "pre_run" and ch.drift == "linear"],
        ),
    }
    missing = False
    for name, (why, chs) in needs.items():
        if chs and name not in masks:
            missing = True
            problems.append(
                f"{tag}: no {name.replace('_', '-')} rest interval of at least "
                f"processing.zero.min_rest_duration = {zero_cfg['min_rest_duration']:g} s (the "
                f"carriage speed within {band:.3g} m/s of zero) for {why} of {named(chs)}; "
                f"give runs.{i}.{name} = [t0, t1]"
            )
    if missing:
        return None

    # calibration, zero, drift
    series: dict[str, np.ndarray] = {}
    info: dict[str, dict] = {}
    for ch in channels:
        to_si = CHANNEL_UNITS[ch.kind][ch.units]
        x = (ch.scale * columns[ch.column] + ch.offset) * to_si
        c, slope, t_ref = 0.0, 0.0, 0.0
        if ch.zero == "pre_run":
            pre = masks["pre_run"]
            c, t_ref = float(np.mean(x[pre])), float(np.mean(t[pre]))
            if ch.drift == "linear":
                post = masks["post_run"]
                slope = (float(np.mean(x[post])) - c) / (float(np.mean(t[post])) - t_ref)
        elif ch.zero == "steady":
            tw, xw = t[in_window], x[in_window]
            c, t_ref = float(np.mean(xw)), float(np.mean(tw))
            if ch.drift == "linear":
                slope = float(np.sum((tw - t_ref) * (xw - c)) / np.sum((tw - t_ref) ** 2))
        series[ch.name] = x - c - slope * (t - t_ref)
        info[ch.name] = {"to_si": to_si, "zero_removed": c, "drift_removed": slope, "t_ref": t_ref}

    steps = ["calibration", "steady_interval"]
    if any(ch.zero != "none" for ch in channels):
        steps.append("zero")
    if any(ch.drift == "linear" for ch in channels):
        steps.append("drift")

    low = proc["lowpass"]
    rate = proc["resample"]["rate"]
    if low["cutoff"] is not None:
        limit, why = 0.5 * fs, f"half the sample rate of {path} ({fs:.6g} Hz)"
        if rate is not None and 0.5 * rate < limit:
            limit, why = 0.5 * rate, f"half of processing.resample.rate = {rate:g} Hz"
        if not low["cutoff"] < limit:
            problems.append(
                f"processing.lowpass.cutoff = {show(low['cutoff'])}: must be < "
                f"{limit:.6g} Hz, {why}"
            )
            return None
        sos = signal.butter(low["order"], low["cutoff"], fs=fs, output="sos")
        for name in series:
            series[name] = signal.sosfiltfilt(sos, series[name])
        steps.append("lowpass")

    t_out = t
    ratio = None
    if rate is not None:
        method = proc["resample"]["method"]
        count = int(np.floor((t[-1] - t0) * rate * (1 + 1e-12))) + 1
        t_out = t0 + np.arange(count) / rate
        if method == "polyphase":
            ratio = Fraction(rate / fs).limit_denominator(1000)
            if abs(ratio * fs - rate) > 1e-6 * rate:
                problems.append(
                    f"processing.resample.rate = {show(rate)}: not p/q times the sample rate "
                    f"{fs:.6g} Hz of {path} with q <= 1000; use processing.resample.method = "
                    "'linear'"
                )
                return None
            for name in series:
                y = signal.resample_poly(
                    series[name], ratio.numerator, ratio.denominator, padtype="line"
                )
                series[name] = y[:count]  # it returns ceil(n p / q) >= count samples
        else:
            for name in series:
                series[name] = np.interp(t_out, t, series[name])
        steps.append("resample")

    # assemble the record's datasets
    datasets: dict[str, np.ndarray] = {}
    ds_attrs: dict[str, dict] = {}
    by_dataset: dict[str, list[_Channel]] = {}
    for ch in channels:
        by_dataset.setdefault(ch.dataset, []).append(ch)
    for name, members in by_dataset.items():
        group = _PER_POSITION.get(name)
        if group is None:
            slots = [members[0]]
            datasets[name] = series[members[0].name]
        else:
            keys = positions[group]
            slots = [None] * len(keys)
            for ch in members:
                slots[keys.index(_slot_key(ch))] = ch
            datasets[name] = np.stack(
                [
                    series[ch.name] if ch is not None else np.full(t_out.size, np.nan)
                    for ch in slots
                ],
                axis=1,
            )
        ds_attrs[name] = _channel_attrs(slots, info, group is not None)

    noise = {}
    pre_out = None
    # the filter's transients (order / cutoff) and the polyphase FIR's half length (10
    # max(up, down) input samples) at both ends of the rest interval are left out of the
    # noise estimate: the record's start, and the tow that a zero-phase filter smears back
    edge = low["order"] / low["cutoff"] if "lowpass" in steps else 0.0
    if ratio is not None:
        edge += 10 * max(ratio.numerator, ratio.denominator) / fs
    if "pre_run" in rest:
        span = rest["pre_run"][0]
        noise_span = (max(span[0], t0) + edge, span[1] - edge)  # both: zero phase
        pre_out = _interval_mask(t_out, noise_span)
    if proc["noise_std"] and pre_out is not None and pre_out.sum() >= 2:
        attrs_noise = {"provenance_noise_interval": list(noise_span)}
        for name, data in datasets.items():
            if data.ndim == 1:
                noise[name] = float(_detrended_std(t_out[pre_out], data[pre_out])[0])
            elif not np.isnan(data).all(axis=0).any():
                noise[name] = _detrended_std(t_out[pre_out], data[pre_out])
        if noise:
            steps.append("noise_std")
    else:
        attrs_noise = {}

    speed_w = np.abs(speed[in_window])
    tow_speed = (
        run_cfg["tow_speed"] if run_cfg["tow_speed"] is not None else float(np.mean(speed_w))
    )
    attrs = {
        "provenance_steps": steps,
        "provenance_source": str(run_cfg["file"]),
        "provenance_source_sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
        "provenance_time_column": run_cfg["time_column"],
        "provenance_speed_column": run_cfg["speed_column"],
        "provenance_sample_rate": fs,
        "provenance_time_jitter": jitter,
        "provenance_steady_interval": [t[i0], t[i1]],
        "provenance_steady_plateau": plateau,
        "provenance_steady_band": band,
        "provenance_steady_speed": float(np.mean(speed_w)),
        "provenance_steady_speed_std": float(np.std(speed_w)),
        "provenance_steady_min_duration": steady["min_duration"],
        "provenance_steady_smoothing": steady["smoothing"],
        "provenance_steady_trim": [steady["trim_start"], steady["trim_end"]],
    }
    attrs.update(attrs_noise if noise else {})
    for name, (span, how) in rest.items():
        attrs[f"provenance_{name}_interval"] = list(span)
        attrs[f"provenance_{name}_interval_source"] = how
    if "lowpass" in steps:
        attrs["provenance_lowpass_filter"] = "butterworth, scipy.signal.sosfiltfilt (zero phase)"
        attrs["provenance_lowpass_cutoff"] = low["cutoff"]
        attrs["provenance_lowpass_order"] = low["order"]
    if "resample" in steps:
        attrs["provenance_resample_rate"] = rate
        attrs["provenance_resample_method"] = proc["resample"]["method"]
        if ratio is not None:
            attrs["provenance_resample_ratio"] = [ratio.numerator, ratio.denominator]
    run = Run(
        name=run_cfg["name"],
        time=t_out,
        tow_speed=tow_speed,
        window=window,
        noise_std=noise or None,
        **datasets,
    )
    out_rate = rate if rate is not None else fs
    summary = (
        f"{run_cfg['name']}: steady {t[i0]:.6g} to {t[i1]:.6g} s at {plateau:.4g} m/s, "
        f"window {window[0]:.6g} to {window[1]:.6g} s, {fs:.6g} -> {out_rate:.6g} Hz, "
        f"{len(channels)} channels"
    )
    return _RunResult(run, attrs, ds_attrs, summary)


def _detrended_std(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Standard deviation about the least-squares line of each column of ``x(t)``: the
    noise of a channel at rest, without what is left of a slow drift."""
    x = x.reshape(t.size, -1)
    basis = np.stack([np.ones_like(t), t - t.mean()], axis=1)
    coef = np.linalg.lstsq(basis, x, rcond=None)[0]
    return np.sqrt(np.mean((x - basis @ coef) ** 2, axis=0))
