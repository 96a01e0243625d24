"""HDF5 result files: the public layout, CF-style attributes and atomic writes.

Layout (docs/results.md): root attributes ``vivjax_version``, ``config``,
``config_format`` ("toml" or "yaml"), ``created``; ``/time``; groups ``/nodes``,
``/segments``, ``/joints``, ``/reactions`` with a time axis; the same groups under
``/static`` without it; ``/modes``. Every dataset has ``units`` and ``long_name``
attributes, and its axes are HDF5 dimension scales (``time``, ``nodes/arc_length``,
``segments/arc_length``, ``joints/arc_length``, ``component``), so xarray opens each
group with the h5netcdf engine with named dimensions.

The paths of the layout are known here (:data:`QUANTITIES`, :func:`dataset_path`); the
reader is :func:`vivjax._io.results.read_result`.

A statics file is written through :func:`vivjax._io.files.durable_write`; a dynamic run's
file is laid out as ``NAME.partial`` next to the target and renamed into place when
complete (``os.replace`` is atomic on POSIX), so an interrupted run never leaves a
truncated file under the final name. A dynamic run keeps its completed chunks in the
folder ``NAME.partial.d`` as it goes, one checksummed file each, and writes the HDF5 file
from them at the end (:class:`ResultWriter`): an HDF5 file open for writing is not safe
against a killed process, a folder of whole files renamed into place is.

The module holds the whole-file writes (:func:`write_static_file`,
:func:`write_result_attributes`) and re-exports its parts: the layout, its attributes and
dimension scales (:mod:`~vivjax._io.result_layout`), the files of a result in progress
(:mod:`~vivjax._io.result_partial`), the checkpoints (:mod:`~vivjax._io.result_checkpoint`),
the time series filled into an open file (:mod:`~vivjax._io.result_fill`) and
:class:`ResultWriter` (:mod:`~vivjax._io.result_writer`).
"""

from __future__ import annotations

from pathlib import Path

import h5py

from vivjax._io.files import atomic_write, durable_write
from vivjax._io.result_layout import CONFIG_FORMATS as CONFIG_FORMATS
from vivjax._io.result_layout import QUANTITIES as QUANTITIES
from vivjax._io.result_layout import _root_attrs
from vivjax._io.result_layout import check_config_format as check_config_format
from vivjax._io.result_layout import dataset_path as dataset_path
from vivjax._io.result_layout import put_dataset as put_dataset
from vivjax._io.result_layout import put_scale as put_scale
from vivjax._io.result_layout import write_modes_group as write_modes_group
from vivjax._io.result_layout import write_static_group as write_static_group
from vivjax._io.result_partial import ResultWriteError as ResultWriteError
from vivjax._io.result_partial import ResumeError as ResumeError
from vivjax._io.result_partial import changed_input as changed_input
from vivjax._io.result_partial import chunk_name as chunk_name
from vivjax._io.result_partial import finish_partial as finish_partial
from vivjax._io.result_partial import new_partial_folder as new_partial_folder
from vivjax._io.result_partial import partial_file as partial_file
from vivjax._io.result_partial import partial_folder as partial_folder
from vivjax._io.result_partial import read_header as read_header
from vivjax._io.result_partial import resume_parts as resume_parts
from vivjax._io.result_partial import text_digest as text_digest
from vivjax._io.result_writer import ResultWriter as ResultWriter


def write_static_file(path, config_text, arc, static, modes=None, *, config_format="toml") -> None:
    """Write a statics (and optionally modes) result file atomically
    (:func:`vivjax._io.files.durable_write`); ``config_format``: that of ``config_text``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    def write(tmp):
        with h5py.File(tmp, "w") as f:
            _root_attrs(f, config_text, config_format)
            write_static_group(f, static, arc)
            if modes is not None:
                write_modes_group(f, modes)

    durable_write(path, write)


def write_result_attributes(path, **attrs) -> None:
    """Set root attributes of a complete result file (for example ``config_dir``): the file
    is copied, changed and renamed into place (:func:`vivjax._io.files.atomic_write`)."""
    import shutil

    path = Path(path)

    def write(tmp):
        shutil.copyfile(path, tmp)
        with h5py.File(tmp, "r+") as f:
            f.attrs.update(attrs)

    atomic_write(path, write)
