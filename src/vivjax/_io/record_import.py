"""``vivjax record import``: a towing-tank CSV export and a metadata TOML to a record.

A tank's data file is one CSV per run with the columns its acquisition system names
(time, the carriage speed, one column per channel, in the instrument's units), often with
lines of metadata above the header and a row of units below it. The metadata TOML
(:data:`IMPORT_SCHEMA`, checked by the config engine :mod:`vivjax._io.schema`, so a bad key
is one line naming the key, the value and what is allowed) says what each column is: the
record-level model and water, and per channel its kind (acceleration, strain,
displacement, force, tension, imposed displacement), direction, position along the riser,
units and calibration factor ``value = scale * raw + offset``. Each run is processed in
these steps, each written to the run's ``provenance_*`` attributes with its parameters and
what it found:

1. ``calibration``: ``x = (scale * raw + offset) * u``, ``u`` the factor from the
   channel's units to SI (``g`` = 9.80665 m/s2, ``ustrain`` = 1e-6, ``mm`` = 1e-3 m, ...);
   the time column's samples are replaced by the uniform grid ``t_k = t_0 + k / f_s``
   through its first and last time (refused when a time is off it by half a step).
2. ``steady_interval``: the carriage speed (optionally smoothed by a centred moving
   average) within ``max(tolerance, relative_tolerance * U)`` of its plateau ``U`` (the
   median over the interval, found by fixed-point iteration from the median of the
   samples above half the top speed), the longest such stretch, at least
   ``min_duration`` long; trimmed by ``trim_start`` / ``trim_end``, it is the run's
   ``window`` and its mean speed the run's ``tow_speed``. The pre-run and post-run rest
   intervals are the samples before the carriage leaves and after it returns into the
   band about zero (the post-run one after ``settle`` s).
3. ``zero``: subtract the mean over the pre-run rest interval (``pre_run``) or over the
   window (``steady``).
4. ``drift``: subtract a line: through the means of the pre-run and post-run rest
   intervals (with ``pre_run``), or the least-squares line over the window (``steady``).
5. ``lowpass``: a Butterworth low-pass of order N run forwards and backwards
   (``scipy.signal.sosfiltfilt``): zero phase, gain ``1 / (1 + (tan(pi f / f_s) /
   tan(pi f_c / f_s))^(2N))`` (the square of the bilinear-transform Butterworth's).
6. ``resample``: to a uniform rate, polyphase (``scipy.signal.resample_poly``, its own
   anti-aliasing FIR) or linear interpolation; the new times are ``t_0 + k / rate``.
7. ``noise_std``: the standard deviation of each processed channel about its
   least-squares line over the pre-run rest interval, the channel's measurement noise
   (the model is at rest in still water); ``order / cutoff`` s (the filter's transient)
   and the polyphase FIR's half length are left out at both ends of the interval.

The record is validated (:func:`vivjax._io.records.validate_record` rules) and written
atomically; the output may not be one of the inputs. Imports only :mod:`vivjax._io`
modules and :mod:`vivjax._errors`.

The parts live in their own modules and are importable from here too: the metadata
schema, its rules and loading (:mod:`vivjax._io.record_import_schema`), the CSV reader
(:mod:`vivjax._io.tank_csv`), the processing steps (:mod:`vivjax._io.tank_signals`) and the
record's layout and provenance values (:mod:`vivjax._io.tank_record`).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from vivjax._io.files import claim_output
from vivjax._io.record_import_schema import _PER_POSITION as _PER_POSITION
from vivjax._io.record_import_schema import _TARGETS as _TARGETS
from vivjax._io.record_import_schema import CHANNEL_UNITS as CHANNEL_UNITS
from vivjax._io.record_import_schema import IMPORT_SCHEMA as IMPORT_SCHEMA
from vivjax._io.record_import_schema import SPEED_UNITS as SPEED_UNITS
from vivjax._io.record_import_schema import STANDARD_GRAVITY as STANDARD_GRAVITY
from vivjax._io.record_import_schema import TIME_UNITS as TIME_UNITS
from vivjax._io.record_import_schema import _Channel as _Channel
from vivjax._io.record_import_schema import _channel_schema as _channel_schema
from vivjax._io.record_import_schema import _channels, load_import_metadata
from vivjax._io.record_import_schema import _check_channel as _check_channel
from vivjax._io.record_import_schema import _cross_checks as _cross_checks
from vivjax._io.record_import_schema import _direction as _direction
from vivjax._io.records import (
    Record,
    RecordError,
    _check_tree,
    _Dataset,
    _Group,
    _tree_from_record,
    _write_tree,
    validate_record,
)
from vivjax._io.schema import ConfigError
from vivjax._io.tank_csv import _MAX_CELL_PROBLEMS as _MAX_CELL_PROBLEMS
from vivjax._io.tank_csv import _read_columns as _read_columns
from vivjax._io.tank_csv import _uniform_grid as _uniform_grid
from vivjax._io.tank_record import _channel_attrs as _channel_attrs
from vivjax._io.tank_record import _h5_value, _positions, _record, _toml_table
from vivjax._io.tank_record import _slot_key as _slot_key
from vivjax._io.tank_signals import _detrended_std as _detrended_std
from vivjax._io.tank_signals import _interval_mask as _interval_mask
from vivjax._io.tank_signals import _longest_run as _longest_run
from vivjax._io.tank_signals import _moving_average as _moving_average
from vivjax._io.tank_signals import _process_run
from vivjax._io.tank_signals import _RunResult as _RunResult
from vivjax._io.tank_signals import detect_steady as detect_steady

__all__ = ["IMPORT_SCHEMA", "STANDARD_GRAVITY", "import_record", "load_import_metadata"]


def import_record(metadata: str | Path, output: str | Path, *, verbose: bool = False) -> Record:
    """Import a tank's CSV files described by the metadata TOML ``metadata`` into the
    record ``output`` (HDF5), through the steps of :mod:`vivjax._io.record_import`.

    Returns the :class:`vivjax._io.records.Record` written. **Raises:**
    :class:`vivjax._io.schema.ConfigError` listing every problem of the metadata and the
    CSV files (nothing is written); :class:`vivjax._io.files.OutputError` for an output
    that is an input, a folder or in a folder that does not exist.
    """
    metadata = Path(metadata)
    cfg = load_import_metadata(metadata)
    base_dir = metadata.parent
    inputs = [metadata]
    for run in cfg["runs"]:
        path = Path(run["file"]).expanduser()
        inputs.append(path if path.is_absolute() else base_dir / path)
    with claim_output(output, inputs) as out:
        channel_lists = _channels(cfg)
        positions = _positions(channel_lists)
        problems: list[str] = []
        results = []
        for i, (run_cfg, channels) in enumerate(zip(cfg["runs"], channel_lists, strict=True)):
            result = _process_run(i, run_cfg, channels, cfg, base_dir, positions, problems)
            if result is not None:
                results.append(result)
        if problems:
            raise ConfigError(list(dict.fromkeys(problems)), str(metadata))
        record = _record(cfg, positions, [r.run for r in results])
        root, tree_problems = _tree_from_record(record)
        root.attrs["provenance_tool"] = "vivjax record import"
        root.attrs["provenance_metadata"] = metadata.name
        root.attrs["provenance_metadata_sha256"] = hashlib.sha256(metadata.read_bytes()).hexdigest()
        runs = root.members["runs"]
        assert isinstance(runs, _Group)  # the tree of a Record has its runs group
        for result in results:
            group = runs.members[result.run.name]
            assert isinstance(group, _Group)
            group.attrs.update({k: _h5_value(v) for k, v in result.attrs.items()})
            for name, extra in result.dataset_attrs.items():
                member = group.members[name]
                assert isinstance(member, _Dataset)
                member.attrs.update({k: _h5_value(v) for k, v in extra.items()})
        problems = tree_problems + [
            f"{_toml_table(p)}: {m.replace('attribute', 'key')}" for p, m in _check_tree(root)
        ]
        if problems:  # a record rule the metadata checks do not cover (dof needs springs)
            raise ConfigError(problems, str(metadata))
        _write_tree(out, root)
        if verbose:
            for result in results:
                print(result.summary)
    return record


def import_main(metadata: str | Path, output: str | Path) -> int:
    """``vivjax record import META.toml -o RECORD.h5`` for scripts: 0, or 2 with every
    problem on stderr as ``vivjax: ...`` lines (:func:`vivjax._exit.exit_status`)."""
    from vivjax._exit import exit_status

    def run() -> None:
        record = import_record(metadata, output, verbose=True)
        print(f"wrote {output}: {len(record.runs)} runs, {record.kind}")

    return exit_status(run)


def check_record(path: str | Path) -> None:
    """``vivjax record check RECORD.h5``: nothing when the record is valid, else
    :class:`RecordError` with every problem (its first line names the file)."""
    problems = validate_record(path)
    if problems:
        raise RecordError(path, problems)


def check_main(path: str | Path) -> int:
    """:func:`check_record` for scripts: 0 when valid (a line saying so), else 2 with every
    problem on stderr (:func:`vivjax._exit.exit_status`)."""
    from vivjax._exit import exit_status

    def run() -> None:
        check_record(path)
        print(f"{path}: a valid record")

    return exit_status(run)
