"""The command line as a user meets it: start-up, errors as one line, safe outputs, progress,
clean interruption and resume, default file names, result coordinates."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from vivjax.cli import main

from cases import SHORT, tensioned_beam

ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}


def vivjax(*args, cwd=None, timeout=600):
    p = subprocess.run(
        [sys.executable, "-m", "vivjax.cli", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        env=ENV,
        timeout=timeout,
    )
    return p.returncode, p.stdout, p.stderr


def beam(tmp_path, extra="", name="beam.toml", current=None):
    """The tensioned beam of tests/cases.py; with ``current`` (m/s) in water in a uniform
    current."""
    text = tensioned_beam(6, extra=extra)
    if current is not None:
        text = text.replace("water_density = 0.0", "water_density = 1025.0").replace(
            'profile = "none"', f'profile = "uniform"\nsurface_speed = {current}'
        )
    cfg = tmp_path / name
    cfg.write_text(text)
    return cfg


def test_help_and_version_do_not_import_jax():
    """``vivjax --help`` builds the whole parser without JAX (it answers at once)."""
    code = (
        "import sys, vivjax.cli as c; c._parser().format_help(); "
        "print('jax' in sys.modules, 'equinox' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["False", "False"]
    rc, stdout, _ = vivjax("--version")
    assert rc == 0 and stdout.startswith("vivjax ")
    verbs = ("run", "statics", "modes", "check", "plot", "post", "viv", "sweep", "calibrate")
    for verb in (*verbs, "synth"):
        rc, stdout, _ = vivjax(verb, "--help")
        assert rc == 0 and "usage: vivjax" in stdout, verb


@pytest.mark.parametrize(
    ("extra", "expect"),
    [
        ("segments = 1e5", "riser.segments = 100000.0: expected an integer"),
        ("segments = 100000", "riser.segments = 100000: must be <= 20000"),
        ("segments = 1e30", "riser.segments = 1e+30: expected an integer"),
        ("length = 1" + "0" * 400, "riser.length = 1000"),
    ],
)
def test_bad_numbers_are_one_line(tmp_path, capsys, extra, expect):
    text = tensioned_beam(6).replace("[riser]\n", f"[riser]\n{extra}\n", 1)
    lines = [
        line
        for line in text.splitlines()
        if not (line.split("=")[0].strip() in ("segments", "length") and line.strip() != extra)
    ]
    cfg = tmp_path / "bad.toml"
    cfg.write_text("\n".join(lines))
    assert main(["check", str(cfg)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) >= 1 and all(line.startswith("vivjax: ") for line in err)
    assert any(expect in line for line in err), err
    assert all(len(line) < 300 for line in err)


def test_every_problem_at_once_and_sanity_checks(tmp_path, capsys):
    text = tensioned_beam(6).replace("[riser]\n", "[riser]\nlenght = 3.0\n", 1)
    text = text.replace(
        'profile = "none"', "profile = 'table'\ndepths = [0.0, 10.0]\nspeeds = [nan, 1.0]"
    )
    text += "[[riser.supports]]\nnode = 2\nstiffness = [-1.0, 0.0, 0.0]\n"
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    assert main(["check", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "riser.lenght: unknown key (did you mean 'length'?)" in err
    assert "environment.current.speeds" in err and "finite" in err
    assert "riser.supports.0.stiffness" in err and ">= 0" in err


def test_ends_at_one_point_and_a_stretched_riser(tmp_path, capsys):
    text = tensioned_beam(6)
    top = text.split("[riser.top]")[1].split("position = ")[1].splitlines()[0]
    bottom = text.split("[riser.bottom]")[1].split("position = ")[1].splitlines()[0]
    cfg = tmp_path / "same.toml"
    cfg.write_text(text.replace(f"position = {top}", f"position = {bottom}"))
    assert main(["check", str(cfg)]) == 2
    assert "the same point as riser.bottom.position" in capsys.readouterr().err
    length = float(text.split("length = ")[1].splitlines()[0])

    def stretched(factor):
        old = f"length = {text.split('length = ')[1].splitlines()[0]}"
        cfg.write_text(text.replace(old, f"length = {factor * length}", 1))
        return main(["check", str(cfg)]), capsys.readouterr().err

    # 0.5 % past the tension of the case (0.01 %): a warning; 11 %: refused, not a result
    status, err = stretched(1.0 / 1.005)
    assert status == 0 and "axial strain of at least 0.005" in err
    status, err = stretched(0.9)
    assert status == 2 and "axial strain of at least 0.111 (11.1 %); allowed at most 0.01" in err


def test_files_that_are_not_configs(tmp_path, capsys):
    binary = tmp_path / "b.toml"
    binary.write_bytes(bytes(range(256)))
    assert main(["check", str(binary)]) == 2
    assert "is not a text file" in capsys.readouterr().err
    section = tmp_path / "s.toml"
    section.write_text("statics = 3\n" + tensioned_beam(6))
    assert main(["check", str(section)]) == 2
    assert "statics = 3: expected a table of keys" in capsys.readouterr().err
    bomb = tmp_path / "bomb.yaml"
    levels = ['a: &a ["x","x","x","x","x","x","x","x","x","x"]']
    for i in range(1, 9):
        prev = chr(ord("a") + i - 1)
        levels.append(f"{chr(ord('a') + i)}: &{chr(ord('a') + i)} [{', '.join(['*' + prev] * 10)}]")
    bomb.write_text("\n".join(levels) + "\n")
    start = time.perf_counter()
    assert main(["check", str(bomb)]) == 2
    err = capsys.readouterr().err
    assert time.perf_counter() - start < 10 and "aliases" in err and len(err) < 400
    broken = tmp_path / "broken.yaml"
    broken.write_text("riser:\n  length: [1, 2\n  segments: 3\n")
    assert main(["check", str(broken)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not valid YAML (line" in err[0]


def test_outputs_never_overwrite_inputs(tmp_path, capsys):
    cfg = beam(tmp_path)
    before = cfg.read_text()
    for verb in ("run", "statics"):
        assert main([verb, str(cfg), "-o", str(cfg)]) == 2
        assert "is an input of this command" in capsys.readouterr().err
    assert cfg.read_text() == before
    table = tmp_path / "cd.csv"
    table.write_text("reynolds,values\n1e3,1.0\n1e6,1.0\n")
    cfg2 = beam(tmp_path, "\n[hydrodynamics]\ndrag_normal = 'cd.csv'\n", name="b2.toml")
    assert main(["statics", str(cfg2), "-o", str(table)]) == 2
    assert table.read_text().startswith("reynolds")
    capsys.readouterr()
    assert main(["statics", str(cfg), "-o", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err
    assert main(["statics", str(cfg), "-o", str(tmp_path / "no" / "x.h5")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_one_writer_per_output(tmp_path):
    from vivjax._io.files import OutputError, OutputLock

    out = tmp_path / "out.h5"
    with OutputLock(out):
        with pytest.raises(OutputError, match="being written by another process"):
            with OutputLock(out):
                pass
    with OutputLock(out):  # released
        pass


@pytest.mark.slow
def test_default_names_progress_lines_and_coordinates(tmp_path):
    """Each verb its own default file; plain progress lines in a log; every result group
    carries its coordinates (time, arc length, component x y z)."""
    xr = pytest.importorskip("xarray")
    cfg = beam(tmp_path, SHORT)
    rc, out, err = vivjax("statics", cfg.name, cwd=tmp_path)
    assert rc == 0 and "statics written to beam.statics.h5" in out
    rc, out, err = vivjax("modes", cfg.name, "--count", "2", cwd=tmp_path)
    assert rc == 0 and "written to beam.modes.h5" in out
    rc, out, err = vivjax("run", cfg.name, cwd=tmp_path)
    assert rc == 0 and "results written to beam.h5" in out
    assert {p.name for p in tmp_path.glob("*.h5")} == {
        "beam.statics.h5",
        "beam.modes.h5",
        "beam.h5",
    }
    lines = [line for line in err.splitlines() if line.startswith("simulate:")]
    assert lines and lines[-1].startswith("simulate: 4/4 outputs, t = 0.4 s of 0.4 s, wall")
    # the statics summary comes before the dynamics progress
    assert out.index("static equilibrium") < out.index("dynamics:")
    ds = xr.open_dataset(tmp_path / "beam.h5", engine="h5netcdf", group="nodes")
    assert list(ds["component"].values) == ["x", "y", "z"]
    np.testing.assert_allclose(
        ds.sel(time=0.2)["position"].values, ds["position"].values[1], rtol=0, atol=0
    )
    ds.close()


def test_resume_refuses_what_it_cannot_continue(tmp_path, capsys):
    cfg = beam(tmp_path, SHORT)
    out = tmp_path / "r.h5"
    assert main(["run", str(cfg), "-o", str(out), "--resume", "--no-progress"]) == 2
    assert "nothing to resume" in capsys.readouterr().err
    partial = tmp_path / "r.h5.partial.d"
    partial.mkdir()
    (partial / "run.json").write_bytes(b"not json")
    assert main(["run", str(cfg), "-o", str(out), "--resume", "--no-progress"]) == 2
    assert "run.json is damaged" in capsys.readouterr().err


def _table_config(tmp_path, cd):
    (tmp_path / "cd.csv").write_text(f"reynolds,values\n1e3,{cd}\n1e6,{cd}\n")
    extra = SHORT.replace("duration = 0.4", "duration = 0.6")
    return beam(tmp_path, extra + "\n[hydrodynamics]\ndrag_normal = 'cd.csv'\n", current=0.5)


@pytest.mark.slow
def test_resume_refuses_changed_inputs(tmp_path, capsys):
    from vivjax import _pipeline as pipeline
    from vivjax._io.config import load_config

    cfg = _table_config(tmp_path, 1.0)
    out = tmp_path / "t.h5"
    with pytest.raises(pipeline.RunInterrupted):
        pipeline.run_dynamics(load_config(cfg), out, progress=False, stop=lambda: True)
    _table_config(tmp_path, 2.5)
    assert main(["run", str(cfg), "-o", str(out), "--resume", "--no-progress"]) == 2
    assert "cd.csv has changed since the run started" in capsys.readouterr().err


def _until_progress(p, lines=1):
    """Read stderr until ``lines`` progress lines have arrived."""
    seen = 0
    while seen < lines:
        line = p.stderr.readline()
        if not line:
            raise AssertionError("the run ended before its progress lines")
        seen += line.startswith("simulate:")


@pytest.mark.slow
@pytest.mark.parametrize("how", ["SIGINT", "SIGKILL"])
@pytest.mark.parametrize("solver", ["dopri5", "verlet"])
def test_interrupted_cli_run_resumes_to_the_uninterrupted_file(tmp_path, how, solver):
    """Ctrl-C stops after the chunk (exit 130, a resumable partial, the command to resume);
    SIGKILL at a progress line leaves a partial that resumes; either way the resumed file
    equals the uninterrupted one bit for bit."""
    extra = f"""
[simulation]
solver = "{solver}"
duration = 3.0
output_interval = 0.1
chunk_outputs = 3
[[riser.point_loads]]
node = 3
force = [0.0, 20.0, 5.0]
"""
    cfg = beam(tmp_path, extra)
    assert vivjax("run", cfg, "-o", tmp_path / "whole.h5")[0] == 0
    cut = tmp_path / "cut.h5"
    env = {**ENV, "VIVJAX_PROGRESS_INTERVAL": "0"}
    p = subprocess.Popen(
        [sys.executable, "-m", "vivjax.cli", "run", str(cfg), "-o", str(cut)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    _until_progress(p, 2)
    p.send_signal(signal.SIGINT if how == "SIGINT" else signal.SIGKILL)
    _, err = p.communicate(timeout=300)
    if how == "SIGINT":
        assert p.returncode == 130 and "--resume" in err and "Traceback" not in err
    partial = tmp_path / "cut.h5.partial.d"
    assert partial.is_dir() and not cut.exists()
    rc, out, err = vivjax("run", cfg, "-o", cut, "--resume")
    assert rc == 0, err
    with h5py.File(tmp_path / "whole.h5") as a, h5py.File(cut) as b:
        assert b["time"].shape == (30,)
        for key in (
            "nodes/position",
            "nodes/velocity",
            "segments/effective_tension",
            "reactions/top",
        ):
            np.testing.assert_array_equal(a[key][...], b[key][...], err_msg=key)
    # the summary covers the whole file, not only the resumed part
    assert "3 s simulated" in out and "30 outputs" in out


def test_verlet_step_past_its_stability_limit_is_refused(tmp_path, capsys):
    from vivjax import build_model, load_config, stable_time_step

    cfg = beam(tmp_path, SHORT)
    limit = float(stable_time_step(build_model(load_config(cfg))[0], safety=1.0))
    cfg.write_text(
        cfg.read_text().replace(
            'solver = "verlet"', f'solver = "verlet"\ntime_step = {1.01 * limit!r}'
        )
    )
    assert main(["run", str(cfg), "-o", str(tmp_path / "v.h5"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "simulation.time_step" in err and "stability limit" in err
    assert len(err.strip().splitlines()) == 1


def _limited(limit):
    """A preexec_fn that caps the size of files the child writes (a full disk, as the
    program sees it: writes past ``limit`` bytes fail with EFBIG)."""
    import resource

    def pre():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return pre


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:os.fork:RuntimeWarning")  # the child execs at once
def test_a_disk_too_small_fails_at_the_start_in_one_line(tmp_path):
    """The run reserves its outputs' space when it creates the file, so a disk too small
    (a file-size limit stands for it) fails before the time integration, in one line,
    with exit status 1, and leaves no partial file."""
    cfg = beam(tmp_path, FULL_DISK)
    assert vivjax("run", cfg, "-o", tmp_path / "whole.h5")[0] == 0
    size = (tmp_path / "whole.h5").stat().st_size
    cut = tmp_path / "cut.h5"
    p = subprocess.run(
        [sys.executable, "-m", "vivjax.cli", "run", str(cfg), "-o", str(cut)],
        capture_output=True,
        text=True,
        env=ENV,
        preexec_fn=_limited(size // 2),
        timeout=600,
    )
    assert p.returncode == 1, p.stderr
    lines = p.stderr.strip().splitlines()
    assert "Traceback" not in p.stderr and "simulate:" not in p.stderr
    assert lines[-1].startswith("vivjax: cannot write") and "disk may be full" in lines[-1]
    assert not cut.exists() and not (tmp_path / "cut.h5.partial").exists()
    assert not (tmp_path / "cut.h5.partial.d").exists()


FULL_DISK = SHORT.replace("duration = 0.4", "duration = 1.2")


def test_a_failed_write_mid_run_resumes_to_the_uninterrupted_file(tmp_path, monkeypatch, capsys):
    """A write that fails part-way through the run (ENOSPC on the third chunk) is one
    line and exit status 1; the partial keeps its last checkpoint and --resume gives the
    uninterrupted file bit for bit."""
    import errno

    from vivjax._io import results_file

    cfg = beam(tmp_path, FULL_DISK)
    assert main(["run", str(cfg), "-o", str(tmp_path / "whole.h5"), "--no-progress"]) == 0
    real, calls = results_file.ResultWriter._append, {"n": 0}

    def full_on_third(self, *args):
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, *args)

    monkeypatch.setattr(results_file.ResultWriter, "_append", full_on_third)
    cut = tmp_path / "cut.h5"
    capsys.readouterr()
    assert main(["run", str(cfg), "-o", str(cut), "--no-progress"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("vivjax: writing") and "--resume" in err[-1]
    monkeypatch.setattr(results_file.ResultWriter, "_append", real)
    assert main(["run", str(cfg), "-o", str(cut), "--resume", "--no-progress"]) == 0
    with h5py.File(tmp_path / "whole.h5") as a, h5py.File(cut) as b:
        assert b["time"].shape == a["time"].shape == (12,)
        for key in ("time", "nodes/position", "nodes/velocity", "segments/effective_tension"):
            np.testing.assert_array_equal(a[key][...], b[key][...], err_msg=key)


@pytest.fixture(scope="module")
def uninterrupted_fit(tmp_path_factory):
    """The forced-cylinder calibration config (300 iterations, a checkpoint every 2) and
    the fitted file of its uninterrupted run."""
    import shutil

    tmp = tmp_path_factory.mktemp("fit")
    campaign = Path(__file__).resolve().parents[1] / "calibration" / "rigid_cylinder"
    shutil.copy(campaign / "forced.h5", tmp / "forced.h5")
    text = (campaign / "calibrate_forced.toml").read_text()
    # enough iterations (about 15 ms each) that the signal lands in the middle of the fit
    text = text.replace("iterations = 150", "iterations = 300\ncheckpoint_every = 2")
    text = text.replace('plots = "plots_forced"', "write_plots = false")
    cfg = tmp / "cal.toml"
    cfg.write_text(text)
    rc, _, err = vivjax("calibrate", cfg, "-o", tmp / "whole.h5", *FIT_OPTIONS)
    assert rc == 0, err
    return cfg, tmp / "whole.h5"


FIT_OPTIONS = ["--no-covariance", "--no-progress"]


@pytest.mark.slow
@pytest.mark.parametrize("how", ["SIGINT", "SIGKILL"])
def test_killed_calibration_resumes_to_the_uninterrupted_fit(tmp_path, how, uninterrupted_fit):
    """`vivjax calibrate` stopped by Ctrl-C or killed after its first checkpoints, then
    run again with --resume, writes the fitted file of an uninterrupted fit bit for bit
    (the loss history and every fitted value)."""
    cfg, whole = uninterrupted_fit
    opts = FIT_OPTIONS
    cut = tmp_path / "cut.h5"
    ckpt = tmp_path / "cut.checkpoint.h5"
    p = subprocess.Popen(
        [sys.executable, "-m", "vivjax.cli", "calibrate", str(cfg), "-o", str(cut), *opts],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    deadline = time.monotonic() + 600
    while not ckpt.exists() and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert p.poll() is None, "the fit ended before its first checkpoint"
    time.sleep(0.3)  # somewhere after the first checkpoint
    p.send_signal(signal.SIGINT if how == "SIGINT" else signal.SIGKILL)
    _, err = p.communicate(timeout=300)
    assert "Traceback" not in err and "Exception ignored" not in err, err
    if how == "SIGINT":  # stops after the iteration in progress, saying how to go on
        assert p.returncode == 130, err
        assert "--resume" in err.strip().splitlines()[-1], err
    assert not cut.exists() and ckpt.exists()
    rc, _, err = vivjax("calibrate", cfg, "-o", cut, "--resume", *opts)
    assert rc == 0, err
    with h5py.File(whole) as a, h5py.File(cut) as b:
        np.testing.assert_array_equal(a["fit/loss_history"][...], b["fit/loss_history"][...])
        for key in ("drag_normal", "added_mass_normal"):
            ga, gb = a[key], b[key]
            names = sorted(k for k in ga if isinstance(ga[k], h5py.Dataset))
            assert names and names == sorted(k for k in gb if isinstance(gb[k], h5py.Dataset))
            for name in names:
                np.testing.assert_array_equal(ga[name][...], gb[name][...], err_msg=name)


def test_progress_lines_in_a_log_and_no_notebook_widget_needed(monkeypatch):
    """Off a terminal (a log, a CI job, a notebook without ipywidgets) progress is plain
    lines carrying tqdm-style postfix values, never a widget bar."""
    import io

    from vivjax._progress import LineProgress, progress_bar

    monkeypatch.setattr(sys, "stderr", io.StringIO())
    bar = progress_bar(3, "calibrate", "it", None)
    assert isinstance(bar, LineProgress)
    stream = io.StringIO()
    bar = LineProgress(3, "calibrate", "it", interval=0.0, stream=stream)
    bar.set_postfix(loss="1.000e-03")
    bar.update(1)
    assert stream.getvalue().startswith("calibrate: 1/3 it, wall ")
    assert stream.getvalue().rstrip().endswith("loss=1.000e-03")
    assert progress_bar(3, "calibrate", "it", False).set_postfix(loss=1) is None
