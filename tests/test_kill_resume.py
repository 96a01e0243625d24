"""Crash safety: `vivjax run`, `vivjax sweep` and `vivjax calibrate` killed with SIGKILL at
seeded moments (start-up, compilation, mid-chunk, between a write and its rename, while the
final file is written, after its rename), then resumed until done, write the file of an
uninterrupted run bit for bit; a damaged chunk is run again; a resumed sweep refuses a
changed input file. The kill points inside a write are the ``VIVJAX_FAULT_POINT`` hook of
:func:`vivjax._io.files.fault_point`."""

import argparse
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from vivjax._io.files import FAULT_POINT_VARIABLE
from vivjax.cli import main

from cases import tensioned_beam

RUN = """
[simulation]
solver = "verlet"
duration = 9.6
output_interval = 0.05
chunk_outputs = 2
[[riser.point_loads]]
node = 3
force = [0.0, 20.0, 5.0]
"""

NO_DASK = {"workers": None, "scheduler": None, "debug": False}

SWEEP = """
[sweep]
base = "base.toml"
combine = "zip"
[[sweep.parameters]]
key = "environment.current.surface_speed"
values = [0.4, 0.5, 0.6, 0.7]
[sweep.execution]
chunk_cases = 1
"""


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    """The CLI's environment: unbuffered, a progress line per chunk, its own XLA cache."""
    cache = tmp_path_factory.mktemp("xla")
    return {
        **os.environ,
        "PYTHONUNBUFFERED": "1",
        "VIVJAX_PROGRESS_INTERVAL": "0",
        "VIVJAX_CACHE_DIR": str(cache),
    }


def contents(path) -> dict:
    """Every group and dataset of an HDF5 file: dtype, shape, chunking, bytes, attributes
    (dimension-scale references as the names they point to) and attached scales; the root
    attribute ``created`` (a timestamp) left out."""
    out = {}
    with h5py.File(path, "r") as f:

        def attrs(obj):
            skip = {"DIMENSION_LIST", "REFERENCE_LIST"} | (
                {"created"} if obj.name == "/" else set()
            )
            return {k: repr(np.asarray(v).tolist()) for k, v in obj.attrs.items() if k not in skip}

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                dims = tuple(tuple(s.name for s in d.values()) for d in obj.dims)
                data = obj[...]
                raw = data.tobytes() if data.dtype.kind != "O" else repr(data.tolist())
                out[name] = (obj.dtype.str, obj.shape, obj.chunks, obj.maxshape, raw, dims)
            out[name + "@"] = attrs(obj)

        out["/@"] = attrs(f)
        f.visititems(visit)
    return out


def assert_same_file(a, b):
    ca, cb = contents(a), contents(b)
    assert sorted(ca) == sorted(cb)
    for key in ca:
        assert ca[key] == cb[key], key


def _beam_in_current(folder: Path, extra: str, cd: float = 1.0) -> Path:
    (folder / "cd.csv").write_text(f"reynolds,values\n1e3,{cd}\n1e6,{cd}\n")
    text = tensioned_beam(6, extra=extra + "\n[hydrodynamics]\ndrag_normal = 'cd.csv'\n")
    text = text.replace("water_density = 0.0", "water_density = 1025.0").replace(
        'profile = "none"', 'profile = "uniform"\nsurface_speed = 0.5'
    )
    cfg = folder / "base.toml"
    cfg.write_text(text)
    return cfg


def _start(args, env, fault=None):
    env = dict(env)
    if fault is not None:
        env[FAULT_POINT_VARIABLE] = fault
    return subprocess.Popen(
        [sys.executable, "-m", "vivjax.cli", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def _wait_line(stream, prefix, count=1):
    """Read ``stream`` until ``count`` lines starting with ``prefix`` arrived (or EOF)."""
    seen = 0
    while seen < count:
        line = stream.readline()
        if not line:
            return False
        seen += line.startswith(prefix)
    return True


def kill_and_resume(args, out, partial, actions, env, timeout=300):
    """Run ``vivjax ARGS`` again and again (with ``--resume`` once ``partial`` exists),
    killing the k-th process by ``actions[k]``, until a process completes; returns the
    number of processes killed. An action is ("fault", "NAME[:N]"): the fault point;
    ("after", STREAM, PREFIX, N, DELAY): SIGKILL DELAY s after the N-th line of STREAM
    ("stdout" / "stderr") starting with PREFIX; ("files", GLOB, N, DELAY): after N files
    match GLOB in ``partial``; ("timer", DELAY)."""
    kills = 0
    for action in [*actions, None]:
        resume = ["--resume"] if partial.is_dir() else []
        fault = action[1] if action and action[0] == "fault" else None
        p = _start([*args, *resume], env, fault)
        if action and action[0] == "after":
            _, stream, prefix, n, delay = action
            if _wait_line(getattr(p, stream), prefix, n):
                time.sleep(delay)
                p.send_signal(signal.SIGKILL)
        elif action and action[0] == "files":
            _, pattern, n, delay = action
            deadline = time.monotonic() + timeout
            while p.poll() is None and time.monotonic() < deadline:
                if partial.is_dir() and len(list(partial.glob(pattern))) >= n:
                    time.sleep(delay)
                    p.send_signal(signal.SIGKILL)
                    break
                time.sleep(0.01)
        elif action and action[0] == "timer":
            try:
                p.wait(action[1])
            except subprocess.TimeoutExpired:
                p.send_signal(signal.SIGKILL)
        _, err = p.communicate(timeout=timeout)
        if p.returncode == -signal.SIGKILL:
            kills += 1
            continue
        assert p.returncode == 0, (action, err)
        assert "Traceback" not in err, err
        assert action is None, f"{action} did not kill the process"
        break
    assert out.is_file() and not partial.exists()
    assert not out.with_name(out.name + ".partial").exists()
    return kills


@pytest.mark.slow
def test_run_killed_again_and_again_resumes_to_the_uninterrupted_file(tmp_path, env):
    """Eleven SIGKILLs of one `vivjax run` (192 outputs in 96 chunks: a kill that comes late
    on a fast machine with a warm cache still leaves chunks to the next) at seeded moments:
    while it compiles, mid-chunk, between a chunk file's write and its rename and after it,
    at start-up, while the final file is written and after its rename; resumed each time,
    the result equals the uninterrupted run's file bit for bit."""
    rng = random.Random(20261224)
    cfg = tmp_path / "beam.toml"
    cfg.write_text(tensioned_beam(6, extra=RUN))
    out = tmp_path / "cut.h5"
    partial = tmp_path / "cut.h5.partial.d"
    mid = [("after", "stderr", "simulate:", rng.randint(1, 2), rng.uniform(0, 0.05)) for _ in "123"]
    actions = [
        ("after", "stdout", "static equilibrium", 1, rng.uniform(0.0, 0.3)),  # compiling
        ("fault", f"run.chunk:{rng.randint(1, 3)}"),  # written and flushed, not renamed
        mid[0],
        ("fault", f"run.chunk.renamed:{rng.randint(1, 3)}"),
        ("timer", rng.uniform(0.3, 1.5)),  # start-up
        mid[1],
        ("fault", f"run.chunk:{rng.randint(1, 3)}"),
        mid[2],
        ("fault", "run.assemble"),  # the final file half written
        ("fault", "run.assemble"),
        ("fault", "run.replaced"),  # the final file in place, the folder not yet removed
    ]
    start = time.perf_counter()
    kills = kill_and_resume(["run", cfg, "-o", out], out, partial, actions, env)
    wall = time.perf_counter() - start
    assert kills == len(actions)
    rc = subprocess.run(
        [sys.executable, "-m", "vivjax.cli", "run", str(cfg), "-o", str(tmp_path / "whole.h5")],
        env=env,
        capture_output=True,
        timeout=300,
    ).returncode
    assert rc == 0
    assert_same_file(tmp_path / "whole.h5", out)
    with h5py.File(out) as f:
        assert f["time"].shape == (192,)
    print(f"{kills} kills survived in {wall:.1f} s")


@pytest.mark.slow
def test_sweep_killed_again_and_again_resumes_to_the_uninterrupted_file(tmp_path, env):
    """Four SIGKILLs of one `vivjax sweep` (four cases, a chunk each): before a chunk
    file's rename, mid-chunk, while the final file is written and after its rename;
    resumed each time, the result equals the uninterrupted sweep's file bit for bit."""
    rng = random.Random(7)
    _beam_in_current(tmp_path, RUN.replace("duration = 9.6", "duration = 0.6"))
    (tmp_path / "sweep.toml").write_text(SWEEP)
    out = tmp_path / "cut.sweep.h5"
    partial = tmp_path / "cut.sweep.h5.partial.d"
    actions = [
        ("fault", "sweep.chunk:1"),
        ("files", "chunk_*.npz", 3, rng.uniform(0.0, 0.01)),
        ("fault", "sweep.assemble"),
        ("fault", "sweep.replaced"),
    ]
    args = ["sweep", tmp_path / "sweep.toml", "-o", out, "--no-progress"]
    assert kill_and_resume(args, out, partial, actions, env) == len(actions)
    whole = tmp_path / "whole.sweep.h5"
    rc = subprocess.run(
        [sys.executable, "-m", "vivjax.cli", *map(str, args[:2]), "-o", str(whole), args[4]],
        env=env,
        capture_output=True,
        timeout=300,
    ).returncode
    assert rc == 0
    assert_same_file(whole, out)


@pytest.mark.slow
def test_calibration_killed_again_and_again_resumes_to_the_uninterrupted_fit(tmp_path, env):
    """Three SIGKILLs of one `vivjax calibrate` (Adam, a checkpoint every 2 iterations):
    between a checkpoint's write and its rename, and after a checkpoint; resumed each time,
    the fitted file equals the uninterrupted fit's bit for bit."""
    campaign = Path(__file__).resolve().parents[1] / "calibration" / "rigid_cylinder"
    shutil.copy(campaign / "forced.h5", tmp_path / "forced.h5")
    text = (campaign / "calibrate_forced.toml").read_text()
    text = text.replace("iterations = 150", "iterations = 40\ncheckpoint_every = 2")
    text = text.replace('plots = "plots_forced"', "write_plots = false")
    cfg = tmp_path / "cal.toml"
    cfg.write_text(text)
    out = tmp_path / "cut.h5"
    ckpt = tmp_path / "cut.checkpoint.h5"
    opts = ["--no-covariance", "--no-progress"]
    kills = 0
    for fault in ("calibrate.checkpoint:3", "calibrate.checkpoint:2", "calibrate.checkpoint:4"):
        resume = ["--resume"] if ckpt.exists() else []
        p = _start(["calibrate", cfg, "-o", out, *opts, *resume], env, fault)
        p.communicate(timeout=300)
        assert p.returncode == -signal.SIGKILL
        kills += 1
        assert not out.exists() and ckpt.exists()
    p = _start(["calibrate", cfg, "-o", out, *opts, "--resume"], env)
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    leftovers = [q.name for q in tmp_path.iterdir() if q.name.startswith(".")]
    assert leftovers == []  # the killed writes' temporaries are removed
    p = _start(["calibrate", cfg, "-o", tmp_path / "whole.h5", *opts], env)
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert_same_file(tmp_path / "whole.h5", out)


@pytest.mark.slow
def test_damaged_chunks_are_run_again_to_the_same_file(tmp_path, capsys):
    """A torn (truncated) chunk file, a chunk whose arrays no longer match their checksum
    and a stray temporary file: resume keeps the chunks before the first damaged one, runs
    the rest again and writes the uninterrupted file bit for bit."""
    from vivjax import _pipeline as pipeline
    from vivjax._io.config import load_config

    cfg = tmp_path / "beam.toml"
    cfg.write_text(tensioned_beam(6, extra=RUN.replace("duration = 9.6", "duration = 0.8")))
    config = load_config(cfg)
    pipeline.run_dynamics(config, tmp_path / "whole.h5", progress=False)
    out = tmp_path / "cut.h5"
    chunks = {"n": 0}

    def stop_after_three():
        chunks["n"] += 1
        return chunks["n"] == 3

    with pytest.raises(pipeline.RunInterrupted):
        pipeline.run_dynamics(config, out, progress=False, stop=stop_after_three)
    partial = tmp_path / "cut.h5.partial.d"
    files = sorted(partial.glob("chunk_*.npz"))
    assert len(files) == 3
    # chunk 1 re-saved with a changed value but its old checksum: damaged
    with np.load(files[1]) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["q_position"] = arrays["q_position"] + 1e-9
    np.savez(files[1], **arrays)
    files[2].write_bytes(files[2].read_bytes()[:100])  # torn
    (partial / ".chunk_000003.npz.1.ab.tmp").write_bytes(b"half")
    assert main(["run", str(cfg), "-o", str(out), "--resume", "--no-progress"]) == 0
    assert "resumed at t = 0.1 s" in capsys.readouterr().out  # after chunk 0
    assert_same_file(tmp_path / "whole.h5", out)
    assert not partial.exists()


def test_failed_integration_keeps_its_outputs_marked_incomplete(tmp_path, monkeypatch):
    """A time integration that fails after two chunks leaves their outputs under the final
    name, marked ``incomplete``, equal to the first outputs of the whole run, and no
    partial folder."""
    from vivjax import _pipeline as pipeline
    from vivjax._io.config import load_config
    from vivjax._solvers.simulate import SimulationError

    cfg = tmp_path / "beam.toml"
    cfg.write_text(tensioned_beam(6, extra=RUN.replace("duration = 9.6", "duration = 0.8")))
    config = load_config(cfg)
    pipeline.run_dynamics(config, tmp_path / "whole.h5", progress=False)
    real = pipeline.simulate

    def failing_after_two_chunks(*args, on_chunk, **kwargs):
        calls = []

        def chunk(times, *rest):
            on_chunk(times, *rest)
            calls.append(times)
            if len(calls) == 2:
                raise SimulationError("diverged", time=float(times[-1]))

        return real(*args, on_chunk=chunk, **kwargs)

    monkeypatch.setattr(pipeline, "simulate", failing_after_two_chunks)
    out = tmp_path / "failed.h5"
    with pytest.raises(SimulationError):
        pipeline.run_dynamics(config, out, progress=False)
    with h5py.File(tmp_path / "whole.h5") as a, h5py.File(out) as b:
        assert "incomplete" in b.attrs and b["time"].shape == (4,)
        for key in ("time", "nodes/position", "segments/effective_tension", "reactions/top"):
            np.testing.assert_array_equal(a[key][:4], b[key][...], err_msg=key)
        assert b["checkpoint"].attrs["outputs"] == 4
    assert not (tmp_path / "failed.h5.partial.d").exists()


@pytest.mark.slow
def test_sweep_resume_refuses_a_changed_table_and_a_damaged_header(tmp_path, capsys):
    """A table file named by the base config that changed since the sweep started is
    refused on resume (exit 2, the file named), as is a truncated header; a truncated
    chunk file is run again."""
    _beam_in_current(tmp_path, RUN.replace("duration = 9.6", "duration = 0.6"))
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(SWEEP.replace("0.4, 0.5, 0.6, 0.7", "0.4, 0.5"))
    out = tmp_path / "s.sweep.h5"
    from vivjax.sweep._command import sweep_from_args
    from vivjax.sweep._config import load_sweep
    from vivjax.sweep._run import SweepInterrupted, run_sweep

    def resume():
        args = dict(config=str(sweep), output=str(out), resume=True, no_plots=True)
        return sweep_from_args(argparse.Namespace(**args, no_progress=True, **NO_DASK))

    def stop(index, result):
        raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted):
        run_sweep(load_sweep(sweep), out, progress=False, modes=False, on_chunk=stop)
    _beam_in_current(tmp_path, RUN.replace("duration = 9.6", "duration = 0.6"), cd=2.0)
    capsys.readouterr()
    assert resume() == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cd.csv has changed since the sweep started" in err[0], err
    _beam_in_current(tmp_path, RUN.replace("duration = 9.6", "duration = 0.6"))
    partial = tmp_path / "s.sweep.h5.partial.d"
    header = partial / "sweep.json"
    text = header.read_text()
    header.write_text(text[: len(text) // 2])
    assert resume() == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{header} is damaged" in err[0] and "Traceback" not in err[0]
    header.write_text(text)
    chunk = partial / "chunk_000000.npz"
    chunk.write_bytes(chunk.read_bytes()[:50])
    assert resume() == 0
    assert "2 run now" in capsys.readouterr().out  # the torn chunk ran again
    assert not partial.exists()


def test_damaged_calibration_checkpoint_is_one_line(tmp_path):
    """A checkpoint whose contents no longer match its checksum, or that does not open,
    is refused naming the file (a ConfigError: exit 2)."""
    from vivjax.calibration._config import CalibrationConfigError
    from vivjax.calibration._optimise import load_checkpoint, save_checkpoint

    path = tmp_path / "c.checkpoint.h5"
    state = (np.zeros(3), np.ones(2, dtype=np.int32))
    save_checkpoint(path, "fp", np.arange(3.0), state, [2.0, 1.0], 2)
    theta, loaded, history, it = load_checkpoint(path, "fp", state)
    np.testing.assert_array_equal(theta, np.arange(3.0))
    assert history == [2.0, 1.0] and it == 2 and loaded[1].dtype == np.int32
    with h5py.File(path, "r+") as f:
        f["theta"][1] = 5.0
    with pytest.raises(CalibrationConfigError, match="checksum does not match") as info:
        load_checkpoint(path, "fp", state)
    assert str(path) in str(info.value)
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(CalibrationConfigError, match="the checkpoint is damaged"):
        load_checkpoint(path, "fp", state)
