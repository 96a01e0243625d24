"""``vivjax sweep``: config validation, batched chunks against single cases, sharding over
forced host devices, Dask workers (one of them killed), resume after an interruption, the
HDF5 layout in xarray, and the force switches set from all the cases.

One small model (a tensioned 4-segment pipe in a cross current with Strouhal lift, 3 s)
serves every test, and the sweeps share one chunk shape and plan, so the chunk function
compiles once in this process.
"""

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import equinox as eqx
import h5py
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._io.build import build_model, initial_positions
from vivjax._io.config import ConfigError
from vivjax._io.results_file import ResumeError
from vivjax._solvers.simulate import initial_state, simulate, solve_dynamics
from vivjax._solvers.statics import solve_statics
from vivjax.sweep import _command as command
from vivjax.sweep._config import RESPONSES, parse_sweep, sweep_markdown
from vivjax.sweep._distributed import chunk_task
from vivjax.sweep._plots import plot_sweep
from vivjax.sweep._responses import case_responses
from vivjax.sweep._run import SweepInterrupted, make_plan, run_sweep

BASE = """
[environment]
water_depth = 100.0
water_density = 1000.0
gravity = 0.0
[environment.current]
profile = "uniform"
surface_speed = 1.0
heading_deg = 90.0
[riser]
length = 12.9
segments = 4
outer_diameter = 0.05
inner_diameter = 0.03
mass_per_length = 2.5
axial_stiffness = 1.0e5
bending_stiffness = 30.0
[riser.bottom]
position = [0.0, 0.0, -10.0]
[riser.top]
position = [13.0, 0.0, -10.0]
[riser.internal_fluid]
density = 800.0
[hydrodynamics]
drag_normal = 1.2
lift = 0.5
[hydrodynamics.lift_model]
model = "strouhal"
[simulation]
duration = 3.0
output_interval = 0.05
solver = "{solver}"
"""

#: zip: only case 1 has a flow rate and damping (the switches come from all cases); two
#: chunks, the second padded
MAIN = """
[sweep]
base = "base.toml"
combine = "zip"
[[sweep.parameters]]
key = "environment.current.surface_speed"
values = [0.8, 1.0, 1.2]
[[sweep.parameters]]
key = "riser.internal_fluid.flow_rate"
values = [0.0, 2.0e-4, 0.0]
[[sweep.parameters]]
key = "riser.axial_damping_ratio"
values = [0.0, 0.05, 0.0]
[sweep.execution]
chunk_cases = 2
"""

PRODUCT = """
[sweep]
base = "base.toml"
[[sweep.parameters]]
key = "environment.current.surface_speed"
range = {start = 0.8, stop = 1.2, num = 2}
[[sweep.parameters]]
key = "riser.internal_fluid.flow_rate"
values = [0.0, 2.0e-4]
[[sweep.parameters]]
key = "riser.axial_damping_ratio"
values = [0.05]
[sweep.responses]
keep = ["rms_ad_cf", "dominant_frequency", "max_bending_moment"]
save_time_series = true
[sweep.execution]
chunk_cases = 2
"""


def write_sweep(folder: Path, text: str, solver: str = "verlet") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "base.toml").write_text(BASE.format(solver=solver))
    path = folder / "sweep.toml"
    path.write_text(text)
    return path


def load(folder: Path, text: str, solver: str = "verlet"):
    path = write_sweep(folder, text, solver)
    return parse_sweep(path.read_text(), "toml", folder, str(path))


def responses_of(path) -> dict:
    with h5py.File(path, "r") as f:
        return {name: f[name][...] for name in list(RESPONSES) + ["case_ok"] if name in f}


def assert_same(a: dict, b: dict, rtol=1e-10):
    assert a.keys() == b.keys()
    for name in a:
        x, y = np.asarray(a[name], dtype=float), np.asarray(b[name], dtype=float)
        scale = np.nanmax(np.abs(y)) if np.any(np.isfinite(y)) else 1.0
        np.testing.assert_allclose(x, y, rtol=rtol, atol=rtol * scale, err_msg=name)


@pytest.fixture(scope="module")
def main(tmp_path_factory):
    """The zip sweep run in this process: (sweep, output path)."""
    folder = tmp_path_factory.mktemp("sweep_main")
    sweep = load(folder, MAIN)
    out = folder / "main.sweep.h5"
    outcome = run_sweep(sweep, out, progress=False, modes=False)
    assert outcome.failed == [] and outcome.ran_chunks == 2
    return sweep, out


@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        yield client


#: responses of one case, compiled once per model structure
_responses = eqx.filter_jit(lambda m, ts, ys, keep: case_responses(m, ts, ys, keep))


def single_case(sweep, c, plan):
    """Case ``c`` on its own (its own model and switches): solve_statics, then ``simulate``
    (``verlet``, one chunk) or ``solve_dynamics``, then the responses over the window."""
    cfg = sweep.case_config(c)
    model, st = build_model(cfg)
    y0 = initial_state(
        model,
        jnp.asarray(
            solve_statics(model, initial_positions(cfg), tolerance=st.statics_tolerance).position
        ),
    )
    ts = jnp.asarray(plan.times)
    if st.solver == "verlet":
        traj = simulate(
            model,
            y0,
            plan.times[-1],
            plan.output_interval,
            solver="verlet",
            time_step=plan.dt,
            chunk_outputs=plan.first - 1 + plan.count,
            progress=False,
        )
        window = slice(plan.first - 1, plan.first - 1 + plan.count)
        ys = type(y0)(
            position=jnp.asarray(traj.position[window]),
            velocity=jnp.asarray(traj.velocity[window]),
            lift=jnp.asarray(traj.lift[window]),
        )
    else:
        ys = eqx.filter_jit(solve_dynamics)(
            model,
            y0,
            0.0,
            ts[-1],
            ts,
            solver=st.solver,
            rtol=st.rtol,
            atol=st.atol,
            max_steps=plan.max_steps,
        ).ys
    return {k: np.asarray(v) for k, v in _responses(model, ts, ys, plan.keep).items()}, model


def check_against_single_cases(sweep, path):
    plan, _ = make_plan(sweep)
    got = responses_of(path)
    assert np.all(got.pop("case_ok") == 1)
    for c in range(sweep.n_cases):
        ref, model = single_case(sweep, c, plan)
        where = np.unravel_index(c, sweep.shape)
        assert_same({k: v[where] for k, v in got.items()}, ref)
    return plan, got


def test_batched_chunks_equal_single_cases_and_switches_come_from_all_cases(main):
    sweep, out = main
    plan, got = check_against_single_cases(sweep, out)
    assert plan.damped and plan.flowing and plan.per_output is not None
    for c in range(sweep.n_cases):  # only case 1 needs the switches on its own
        model, _ = build_model(sweep.case_config(c))
        assert (model.section.damped, model.fluid.flowing) == (c == 1, c == 1)
    assert np.all(np.isfinite(got["rms_ad_cf"])) and got["rms_ad_cf"].max() > 1e-3


@pytest.mark.slow
def test_adaptive_sweep_equals_solve_dynamics(tmp_path):
    sweep = load(tmp_path, MAIN, solver="dopri5")
    out = tmp_path / "dopri5.sweep.h5"
    run_sweep(sweep, out, progress=False, modes=False)
    plan, _ = check_against_single_cases(sweep, out)
    assert plan.per_output is None and plan.dt is None


@pytest.mark.slow
def test_dask_workers_equal_one_process(main, dask_client, tmp_path):
    sweep, out = main
    dist = tmp_path / "dask.sweep.h5"
    outcome = run_sweep(sweep, dist, client=dask_client, progress=False, modes=False)
    assert outcome.ran_chunks == 2 and not (tmp_path / "dask.sweep.h5.partial").exists()
    assert_same(responses_of(dist), responses_of(out))


def _kill_worker_once(payload, index, plan, flag):
    """A chunk task whose first run of chunk 1 kills its worker process."""
    if index == 1 and os.path.exists(flag):
        os.remove(flag)
        os.kill(os.getpid(), signal.SIGKILL)
    return chunk_task(payload, index, plan)


def test_killed_worker_leaves_a_complete_result(main, dask_client, tmp_path):
    import functools

    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    sweep, out = main
    flag = tmp_path / "kill-once"
    flag.write_text("")
    dist = tmp_path / "killed.sweep.h5"
    task = functools.partial(_kill_worker_once, flag=str(flag))
    run_sweep(sweep, dist, client=dask_client, task=task, progress=False, modes=False)
    assert not flag.exists()  # the worker did die once
    assert_same(responses_of(dist), responses_of(out))


def test_interrupted_sweep_resumes_to_the_same_file(main, tmp_path, capsys):
    sweep, out = main
    path = tmp_path / "stopped.sweep.h5"

    def stop(index, result):
        raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted) as info:
        run_sweep(sweep, path, progress=False, modes=False, on_chunk=stop)
    assert info.value.done == 1 and info.value.partial.exists() and not path.exists()
    assert sorted(p.name for p in info.value.partial.glob("chunk_*.npz")) == ["chunk_000000.npz"]
    changed = parse_sweep(sweep.text + "\n# edited\n", "toml", sweep.folder, sweep.source)
    with pytest.raises(ResumeError, match="different sweep or base config"):
        run_sweep(changed, path, resume=True, progress=False, modes=False)
    ran = []
    outcome = run_sweep(
        sweep, path, resume=True, progress=False, modes=False, on_chunk=lambda i, r: ran.append(i)
    )
    assert ran == [1] and outcome.ran_chunks == 1 and path.exists()
    assert_same(responses_of(path), responses_of(out))


@pytest.mark.slow
def test_sharded_over_four_host_devices_equals_unsharded(main, tmp_path):
    sweep, out = main
    folder = Path(sweep.folder)
    script = textwrap.dedent(f"""
        import jax
        jax.config.update("jax_enable_x64", True)
        assert len(jax.devices()) == 4, jax.devices()
        from vivjax.sweep._config import load_sweep
        from vivjax.sweep._run import chunk_size, run_sweep
        sweep = load_sweep({str(folder / "sweep.toml")!r})
        assert chunk_size(sweep) == 4
        run_sweep(sweep, {str(tmp_path / "sharded.sweep.h5")!r}, progress=False, modes=False)
    """)
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4")
    done = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert_same(responses_of(tmp_path / "sharded.sweep.h5"), responses_of(out))


@pytest.mark.slow
def test_hdf5_opens_in_xarray_with_named_dimensions_and_units(main, tmp_path):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    sweep, out = main
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds["rms_ad_cf"].dims == ("case", "node")
        assert ds["mean_cd"].dims == ("case", "segment")
        assert ds["dominant_frequency"].dims == ("case",)
        assert "environment.current.surface_speed" in ds["rms_ad_cf"].coords
        assert ds["environment.current.surface_speed"].attrs["units"] == "m/s"
        assert ds["max_effective_tension"].attrs["units"] == "N"
        assert ds["node_arc_length"].attrs["units"] == "m"
        assert ds.attrs["sweep_config"] == sweep.text
        assert ds.attrs["base_config"] == sweep.base_text
    product = load(tmp_path, PRODUCT)
    path = tmp_path / "product.sweep.h5"
    run_sweep(product, path, progress=False, modes=False)
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        keys = (
            "environment.current.surface_speed",
            "riser.internal_fluid.flow_rate",
            "riser.axial_damping_ratio",
        )
        assert ds["rms_ad_cf"].dims == keys + ("node",)
        assert ds["rms_ad_cf"].shape == (2, 2, 1, 5)
        assert ds["riser.internal_fluid.flow_rate"].attrs["units"] == "m3/s"
        np.testing.assert_allclose(ds["environment.current.surface_speed"], [0.8, 1.2])
        assert set(RESPONSES) & set(ds.data_vars) == {
            "rms_ad_cf",
            "dominant_frequency",
            "max_bending_moment",
        }
        for name, var in ds.variables.items():
            assert "units" in var.attrs, name
    with xr.open_dataset(path, engine="h5netcdf", group="time_series") as ts:
        assert ts["displacement_cf"].dims == keys + ("time", "node")
        assert ts["displacement_cf"].attrs["units"] == "m"
        assert ts["effective_tension"].shape == (2, 2, 1, 31, 4)
    assert [p.name for p in plot_sweep(out, tmp_path / "zip_plots")] == [
        "environment.current.surface_speed.png",
        "riser.internal_fluid.flow_rate.png",
        "riser.axial_damping_ratio.png",
    ]
    assert len(plot_sweep(path, tmp_path / "product_plots")) == 3
    assert np.all(responses_of(path)["case_ok"] == 1)


def test_read_sweep_returns_what_the_file_holds(main):
    from vivjax import read_sweep

    sweep, out = main
    r = read_sweep(out)
    assert r.combine == "zip" and r.shape == (3,) and r.base_config_format == "toml"
    assert r.sweep_config == sweep.text and r.base_config == sweep.base_text
    assert list(r.parameters) == [p.name for p in sweep.parameters]
    np.testing.assert_array_equal(r.parameters["environment.current.surface_speed"], [0.8, 1, 1.2])
    assert r.units["environment.current.surface_speed"] == "m/s"
    stored = responses_of(out)
    assert set(r.responses) == set(stored) - {"case_ok"}
    for name, values in r.responses.items():
        np.testing.assert_array_equal(values, stored[name], err_msg=name)
        assert r.units[name] == RESPONSES[name][1], name
    np.testing.assert_array_equal(r.case_ok, [1, 1, 1])
    np.testing.assert_array_equal(r.chunk_done, [1, 1])
    assert r.arc_length["node"].size == 5 and r.units["node_arc_length"] == "m"
    assert r.time is None and r.time_series == {}
    assert r.base_data()["riser"]["segments"] == 4


@pytest.mark.parametrize(
    "params, expected",
    [
        (
            'key = "riser.outer_diamter"\nvalues = [0.1]',
            "sweep.parameters.0.key = 'riser.outer_diamter': unknown model-config key "
            "(did you mean 'riser.outer_diameter'?)",
        ),
        (
            'key = "riser.tension_only"\nvalues = [1.0]',
            "sweep.parameters.0.key = 'riser.tension_only': holds true or false, not a number",
        ),
        (
            'key = "hydrodynamics.lift_model.model"\nvalues = [1.0]',
            "holds a string (one of 'none', 'strouhal'",
        ),
        (
            'key = "riser.outer_diameter"\nvalues = [0.1]\n'
            "range = {start = 0.1, stop = 0.2, num = 3}",
            "sweep.parameters.0: give exactly one of values, range and logrange (got values and "
            "range)",
        ),
        (
            'key = "riser.top.position"\nvalues = [1.0]',
            "sweep.parameters.0.key = 'riser.top.position': holds a list of 3 numbers; "
            "give index = 0, 1 or 2",
        ),
        (
            'key = "riser.supports.0.stiffness"\nindex = 1\nvalues = [1.0]',
            "the base config has 0 [[riser.supports]] entries",
        ),
        (
            'key = "riser.outer_diameter"\nvalues = [0.05, -0.1]',
            "sweep.parameters.0.values: riser.outer_diameter = -0.1: must be > 0",
        ),
        (
            'key = "riser.inner_diameter"\nvalues = [0.01, 0.06]',
            "sweep case 1 (riser.inner_diameter = 0.06): riser.inner_diameter = 0.06: must be less "
            "than riser.outer_diameter = 0.05",
        ),
        ('key = "simulation.duration"\nvalues = [1.0]', "a run setting, not a model parameter"),
    ],
)
def test_bad_sweep_config_is_one_line_naming_the_key(tmp_path, params, expected):
    with pytest.raises(ConfigError) as info:
        load(tmp_path, f'[sweep]\nbase = "base.toml"\n[[sweep.parameters]]\n{params}\n')
    assert len(info.value.problems) == 1, info.value.problems
    assert expected in info.value.problems[0]


def test_unknown_sweep_key_and_static_change(tmp_path):
    with pytest.raises(ConfigError) as info:
        load(tmp_path, MAIN.replace("chunk_cases", "chunk_case"))
    assert info.value.problems == [
        "sweep.execution.chunk_case: unknown key (did you mean 'chunk_cases'?)"
    ]
    sweep = load(
        tmp_path,
        '[sweep]\nbase = "base.toml"\n[[sweep.parameters]]\n'
        'key = "riser.segments"\nvalues = [4, 5]\n',
    )
    with pytest.raises(ConfigError) as info:
        make_plan(sweep)
    assert len(info.value.problems) == 1
    assert info.value.problems[0].startswith(
        "sweep.parameters.0 (riser.segments): changes a static part of the model"
    )


def test_command_lines(tmp_path, capsys, monkeypatch):
    path = write_sweep(
        tmp_path,
        '[sweep]\nbase = "base.toml"\n[[sweep.parameters]]\nkey = "riser.lenght"\nvalues = [1.0]\n',
    )
    args = type(
        "Args",
        (),
        dict(
            config=str(path),
            output=None,
            resume=False,
            workers=None,
            scheduler=None,
            no_progress=True,
            debug=False,
        ),
    )()
    assert command.sweep_from_args(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "vivjax: config error: sweep.parameters.0.key = 'riser.lenght': unknown "
        "model-config key (did you mean 'riser.length'?)"
    ]
    monkeypatch.setattr("vivjax.sweep._distributed.dask_available", lambda: False)
    args.workers = 2
    assert command.sweep_from_args(args) == 2
    assert capsys.readouterr().err.strip() == (
        'vivjax: --workers needs Dask: pip install "vivjax[distributed]"'
    )


def test_docs_hold_the_generated_reference():
    doc = (Path(__file__).resolve().parents[1] / "docs" / "sweep.md").read_text()
    assert doc.endswith(sweep_markdown()), "regenerate docs/sweep.md from sweep_markdown()"


def test_a_worker_gets_the_validated_sweep_without_parsing_it(tmp_path, monkeypatch):
    """The payload of the Dask tasks is the validated sweep: pickled and back it is the
    same sweep, and no text is parsed or file read on the worker."""
    import pickle

    from vivjax.sweep import _config as sweep_config

    sweep = load(tmp_path, MAIN)
    payload = pickle.loads(pickle.dumps(sweep.payload()))

    def refuse(*args, **kwargs):
        raise AssertionError("the worker parsed the sweep again")

    monkeypatch.setattr(sweep_config, "parse_sweep", refuse)
    again = sweep_config.sweep_from_payload(payload)
    assert again == sweep
    assert again.case_config(1).data == sweep.case_config(1).data
    assert sweep.case_config(1).text == ""  # built from the validated data, no TOML written
