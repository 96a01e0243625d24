"""The layout of a result file (:mod:`vivjax._io.results_file`): the quantities with their
groups, units and long names (:data:`QUANTITIES`, :func:`dataset_path`); datasets created
with their ``units`` and ``long_name`` attributes and their dimension scales (``time``, the
arc lengths, ``component``), a time series' file space reserved where asked; the root
attributes; the ``/static`` and ``/modes`` groups.

Imports :mod:`vivjax._version`.
"""

from __future__ import annotations

import datetime

import h5py
import numpy as np

from vivjax._version import __version__

QUANTITIES = {
    # name: (group, units, long_name, per)
    "position": ("nodes", "m", "node position", "nodes"),
    "velocity": ("nodes", "m/s", "node velocity", "nodes"),
    "effective_tension": ("segments", "N", "effective tension", "segments"),
    "wall_tension": ("segments", "N", "wall tension", "segments"),
    "axial_stress": ("segments", "Pa", "axial stress in the wall", "segments"),
    "bending_stress": ("segments", "Pa", "bending stress at the outer fibre", "segments"),
    "max_tensile_stress": (
        "segments",
        "Pa",
        "maximum tensile stress (axial + bending)",
        "segments",
    ),
    "curvature": ("joints", "1/m", "curvature", "joints"),
    "bending_moment": ("joints", "N m", "bending moment", "joints"),
    "reaction_bottom": ("reactions", "N", "force of the bottom support on the riser", None),
    "reaction_top": ("reactions", "N", "force of the top support on the riser", None),
}


#: formats of the config text a result file stores (root attribute ``config_format``)
CONFIG_FORMATS = ("toml", "yaml")


def _name(key):
    return {"reaction_bottom": "bottom", "reaction_top": "top"}.get(key, key)


def dataset_path(key: str, static: bool = False) -> str:
    """The HDF5 path of quantity ``key`` (:data:`QUANTITIES`), under ``/static`` with
    ``static``: ``dataset_path("reaction_top")`` is ``"reactions/top"``."""
    path = f"{QUANTITIES[key][0]}/{_name(key)}"
    return f"static/{path}" if static else path


def put_dataset(g, name, data, units, long_name, dims=(), dtype=np.float64) -> h5py.Dataset:
    """Create dataset ``name`` in ``g`` (``data`` as ``dtype``; None keeps its own) with its
    ``units`` and ``long_name`` and the dimension scales ``dims`` attached (None: none on
    that axis)."""
    data = np.asarray(data) if dtype is None else np.asarray(data, dtype=dtype)
    ds = g.create_dataset(name, data=data)
    ds.attrs["units"] = units
    ds.attrs["long_name"] = long_name
    for i, scale in enumerate(dims):
        if scale is not None:
            ds.dims[i].attach_scale(scale)
    return ds


def put_scale(g, name, data, units, long_name, dtype=np.float64) -> h5py.Dataset:
    """:func:`put_dataset` made an HDF5 dimension scale of its own name."""
    ds = put_dataset(g, name, data, units, long_name, dtype=dtype)
    ds.make_scale(name)
    return ds


def check_config_format(fmt: str) -> str:
    if fmt not in CONFIG_FORMATS:
        raise ValueError(f"config_format = {fmt!r}: expected one of {', '.join(CONFIG_FORMATS)}")
    return fmt


def _scale(ds, name, units, long_name):
    ds.attrs["units"] = units
    ds.attrs["long_name"] = long_name
    ds.make_scale(name)
    return ds


#: the dimension scales of a layout root: dimension -> what its arc length is that of
_ARC_LENGTH_OF = {
    "nodes": "node from the bottom end",
    "segments": "segment midpoint",
    "joints": "joint",
}


def _write_axes(root, arc):
    """Dimension scales of one layout root (the file root or /static)."""
    scales = {}
    for dim, what in _ARC_LENGTH_OF.items():
        g = root.require_group(dim)
        scales[dim] = _scale(
            g.create_dataset("arc_length", data=arc[dim]),
            f"{dim}_arc_length",
            "m",
            f"unstretched arc length of the {what}",
        )
    root.require_group("reactions")
    return scales


def _component_scale(g):
    """The ``component`` coordinate (x, y, z) of a group, created once."""
    if "component" not in g:
        ds = g.create_dataset("component", data=["x", "y", "z"], dtype=h5py.string_dtype())
        ds.attrs["units"] = "1"
        ds.attrs["long_name"] = "vector component (x, y horizontal, z up)"
        ds.make_scale("component")
    return g["component"]


def _time_scale(g, time, n0=None, reserve=False):
    """The group's own ``time`` coordinate (a copy of /time): created (its space reserved
    for ``time.size`` outputs with ``reserve``), or written from output ``n0`` on (by
    default its end), grown where it is too short."""
    time = np.asarray(time, dtype=np.float64)
    if "time" not in g:
        extra = {"dcpl": _early()} if reserve else {}
        ds = g.create_dataset("time", data=time, maxshape=(None,), chunks=(256,), **extra)
        ds.attrs.update(units="s", long_name="time")
        ds.make_scale("time")
        return ds
    ds = g["time"]
    n0 = ds.shape[0] if n0 is None else n0
    if ds.shape[0] < n0 + time.size:
        ds.resize((n0 + time.size,))
    ds[n0 : n0 + time.size] = time
    return ds


def _attach(ds, scales):
    for i, s in enumerate(scales):
        ds.dims[i].attach_scale(s)


def _early():
    """A dataset-creation property list that allocates (and fills) the file space of a
    dataset when it is created, so later writes into it never grow the file."""
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    return dcpl


def _max_tail(shape):
    """HDF5 maximum shape of the axes after time: fixed, except an empty axis (unlimited, so
    that its chunk of 1 fits)."""
    return tuple(d if d > 0 else None for d in shape[1:])


def _chunk_tail(shape):
    """HDF5 chunk sizes of the axes after time: the axis itself, at least 1 (a riser of one
    segment has no joint: its joint series are (time, 0), and chunks must be positive)."""
    return tuple(max(1, d) for d in shape[1:])


def _create(root, key, data, scales, time=None, total=None):
    """Create one quantity in its group, its coordinates attached (time, arc length,
    component, each a dimension scale in the same group so xarray sees them). With
    ``total``, a time series is created for ``total`` outputs, its space reserved, with
    ``data`` one output's shape."""
    group, units, long_name, per = QUANTITIES[key]
    g = root[group]
    data = np.asarray(data, dtype=np.float64)
    dims = []
    if total is not None:
        shape = (total,) + data.shape
        ds = g.create_dataset(
            _name(key),
            shape=shape,
            dtype=np.float64,
            maxshape=(None,) + _max_tail(shape),
            chunks=(max(1, min(total, 64)),) + _chunk_tail(shape),
            dcpl=_early(),
        )
        dims.append(g["time"] if "time" in g else _time_scale(g, np.zeros(total), reserve=True))
    elif time is not None:
        shape = data.shape
        ds = g.create_dataset(
            _name(key),
            data=data,
            maxshape=(None,) + _max_tail(shape),
            chunks=(max(1, min(shape[0], 64)),) + _chunk_tail(shape),
        )
        dims.append(g["time"] if "time" in g else _time_scale(g, time))
    else:
        ds = g.create_dataset(_name(key), data=data)
    if per is not None:
        dims.append(scales[per])
    if ds.ndim > len(dims):
        dims.append(_component_scale(g))
    ds.attrs["units"] = units
    ds.attrs["long_name"] = long_name
    _attach(ds, dims)
    return ds


def _root_attrs(f, config_text, config_format="toml"):
    f.attrs["vivjax_version"] = __version__
    f.attrs["config"] = config_text
    f.attrs["config_format"] = check_config_format(config_format)
    f.attrs["created"] = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def write_static_group(f, static, arc) -> None:
    """Write static results (dict from :func:`vivjax.results.static_results`) to /static."""
    root = f.require_group("static")
    scales = _write_axes(root, arc)
    for key in QUANTITIES:
        _create(root, key, static[key], scales)


def write_modes_group(f, modes) -> None:
    g = f.require_group("modes")
    idx = g.create_dataset("index", data=np.arange(1, modes.frequency.size + 1))
    _scale(idx, "mode_index", "1", "mode number, by ascending frequency")
    fr = g.create_dataset("frequency", data=modes.frequency)
    fr.attrs.update(units="Hz", long_name="natural frequency")
    _attach(fr, [idx])
    zeta = g.create_dataset("damping_ratio", data=modes.damping_ratio)
    zeta.attrs.update(
        units="1", long_name="structural damping ratio of the mode, fraction of critical"
    )
    _attach(zeta, [idx])
    sh = g.create_dataset("shape", data=modes.shape)
    sh.attrs.update(units="1", long_name="mode shape, largest displacement 1")
    sh.dims[0].attach_scale(idx)
    sh.dims[2].attach_scale(_component_scale(g))
    if "static" in f:
        sh.dims[1].attach_scale(f["static/nodes/arc_length"])
