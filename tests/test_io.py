"""HDF5 result files: the public layout, units, dimension scales, atomic writes."""

import h5py
import numpy as np
import pytest

from vivjax.cli import main

from cases import tensioned_beam

LAYOUT = {
    "time": ("s", (None,)),
    "nodes/arc_length": ("m", ("n",)),
    "nodes/position": ("m", (None, "n", 3)),
    "nodes/velocity": ("m/s", (None, "n", 3)),
    "segments/effective_tension": ("N", (None, "s")),
    "segments/wall_tension": ("N", (None, "s")),
    "segments/axial_stress": ("Pa", (None, "s")),
    "segments/bending_stress": ("Pa", (None, "s")),
    "segments/max_tensile_stress": ("Pa", (None, "s")),
    "joints/arc_length": ("m", ("j",)),
    "joints/bending_moment": ("N m", (None, "j")),
    "joints/curvature": ("1/m", (None, "j")),
    "reactions/top": ("N", (None, 3)),
    "reactions/bottom": ("N", (None, 3)),
}


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("io")
    cfg = d / "beam.toml"
    cfg.write_text(
        tensioned_beam(
            10,
            extra="""
[simulation]
duration = 1.0
output_interval = 0.1
chunk_outputs = 4
""",
        )
    )
    out = d / "beam.h5"
    assert main(["run", str(cfg), "-o", str(out), "--no-progress"]) == 0
    return out, cfg


def test_layout_units_and_scales(run_file):
    path, cfg = run_file
    sizes = {"n": 11, "s": 10, "j": 9}
    with h5py.File(path) as f:
        assert f.attrs["config"] == cfg.read_text()
        assert "vivjax_version" in f.attrs and "created" in f.attrs
        nt = f["time"].shape[0]
        assert nt == 10  # chunks of 4, 4, 2 streamed into one file
        np.testing.assert_allclose(f["time"][...], 0.1 * np.arange(1, 11), atol=1e-12)
        for key, (units, shape) in LAYOUT.items():
            ds = f[key]
            assert ds.attrs["units"] == units, key
            assert "long_name" in ds.attrs, key
            want = tuple(nt if d is None else sizes.get(d, d) for d in shape)
            assert ds.shape == want, key
            static = f"static/{key}"
            if key != "time":
                st_shape = want[1:] if shape[0] is None else want
                assert f[static].shape == st_shape, static
                assert "units" in f[static].attrs
            if ds.ndim > 1:
                assert all(len(ds.dims[i]) == 1 for i in range(ds.ndim)), key
        assert f["nodes/position"].dims[0][0].name == "/nodes/time"
        np.testing.assert_array_equal(f["nodes/time"][...], f["time"][...])
    assert not path.with_name(path.name + ".partial").exists()


def test_xarray_opens_groups(run_file):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    path, _ = run_file
    ds = xr.open_dataset(path, engine="h5netcdf", group="segments")
    assert ds["effective_tension"].dims == ("time", "arc_length")
    assert ds["effective_tension"].attrs["units"] == "N"
    ds.close()
    ds = xr.open_dataset(path, engine="h5netcdf", group="nodes")
    assert ds["position"].dims == ("time", "arc_length", "component")
    ds.close()


def test_static_and_modes_file(tmp_path):
    cfg = tmp_path / "beam.toml"
    cfg.write_text(tensioned_beam(10))
    out = tmp_path / "m.h5"
    assert main(["modes", str(cfg), "-o", str(out), "--count", "4"]) == 0
    with h5py.File(out) as f:
        assert f["modes/frequency"].attrs["units"] == "Hz"
        assert f["modes/shape"].shape == (4, 11, 3)
        # statics of a pretensioned beam: the top support pulls the riser along +x with T
        top = f["static/reactions/top"][...]
        assert top[0] == pytest.approx(1000.0, rel=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["dopri5", "imex"])
def test_interrupted_run_resumes_to_the_same_file(tmp_path, monkeypatch, solver):
    """Also for a constant-step solver whose default step depends on the state: the
    resumed run takes the uninterrupted run's step."""
    from vivjax import _pipeline as pipeline
    from vivjax._io.config import load_config

    cfg = tmp_path / "beam.toml"
    cfg.write_text(
        tensioned_beam(
            10,
            extra=f"""
[simulation]
solver = "{solver}"
duration = 1.0
output_interval = 0.1
chunk_outputs = 3
[[riser.point_loads]]
node = 5
force = [0.0, 20.0, 5.0]
""",
        )
    )
    config = load_config(cfg)
    whole = tmp_path / "whole.h5"
    pipeline.run_dynamics(config, whole, progress=False)

    cut = tmp_path / "cut.h5"
    chunks = {"n": 0}

    def stop_after_two():
        chunks["n"] += 1
        return chunks["n"] == 2

    with pytest.raises(pipeline.RunInterrupted):
        pipeline.run_dynamics(config, cut, progress=False, stop=stop_after_two)
    assert not cut.exists() and cut.with_name("cut.h5.partial").exists()
    with h5py.File(cut.with_name("cut.h5.partial")) as f:
        assert f["time"].shape == (10,)  # the whole run's space is reserved
    # one file per completed chunk of 3 outputs
    chunks = sorted(cut.with_name("cut.h5.partial.d").glob("chunk_*.npz"))
    assert [np.load(p)["time"].size for p in chunks] == [3, 3]
    times = np.concatenate([np.load(p)["time"] for p in chunks])
    np.testing.assert_allclose(times, [0.1 * k for k in range(1, 7)], rtol=1e-12)
    pipeline.run_dynamics(config, cut, progress=False, resume=True)
    with h5py.File(whole) as a, h5py.File(cut) as b:
        for key in LAYOUT:
            np.testing.assert_array_equal(a[key][...], b[key][...], err_msg=key)
        assert float(np.abs(a["nodes/position"][:, 5, 1] - a["nodes/position"][0, 5, 1]).max()) > 0
