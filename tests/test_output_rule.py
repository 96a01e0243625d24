"""One output rule for every verb, and the refusals of bad inputs and options.

Every case runs the ``vivjax`` command (in this process, or as a process where the exit
status of a signal is the point) and checks what a user meets: the exit status (2 bad
input, 130 stopped), one ``vivjax:`` line naming the key, option or file, no traceback and
no "internal error", and every input byte-identical afterwards (SHA-256).
"""

import hashlib
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import pytest

from vivjax.cli import main

from cases import SHORT, tensioned_beam

ROOT = Path(__file__).resolve().parents[1]
RIGID = ROOT / "calibration" / "rigid_cylinder"

#: the sweep tests' model: a tensioned 4-segment pipe in a cross current, drag from cd.csv
SWEEP_BASE = """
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
[hydrodynamics]
drag_normal = "cd.csv"
[simulation]
duration = 3.0
output_interval = 0.05
solver = "verlet"
"""

SWEEP = """
[sweep]
base = "base.toml"
[[sweep.parameters]]
key = "environment.current.surface_speed"
values = [0.8, 1.2]
"""


def _must_not_run(*args, **kwargs):
    raise AssertionError("the command started work before refusing its input")


@pytest.fixture
def no_work(monkeypatch):
    """Every refusal comes before any work: building the sweep's plan, a Dask
    cluster or client, a fit, a synthetic record. Each of them raises here, so a missing
    check fails the test at once instead of starting it."""
    for target in (
        "vivjax.sweep._run.make_plan",
        "vivjax.sweep._distributed.dask_client",
        "vivjax.calibration._commands.build_problem",
        "vivjax.calibration._commands.synthesize_record",
    ):
        monkeypatch.setattr(target, _must_not_run)
    distributed = pytest.importorskip("distributed")
    monkeypatch.setattr(distributed, "LocalCluster", _must_not_run)
    monkeypatch.setattr(distributed, "Client", _must_not_run)


def digests(paths) -> dict:
    return {Path(p): hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in paths}


def refused(capsys, argv, inputs, *names, status=2) -> str:
    """Run ``vivjax ARGV`` in this process: the exit status, one line naming each of
    ``names``, no traceback, the inputs unchanged. Returns the line."""
    before = digests(inputs)
    capsys.readouterr()
    assert main([str(a) for a in argv]) == status
    err = capsys.readouterr().err
    return _checked(err, names, before, inputs)


def _checked(err: str, names, before: dict, inputs) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("vivjax: "), err
    for name in names:
        assert str(name) in lines[0], (name, lines[0])
    assert "Traceback" not in err and "internal error" not in err
    assert digests(inputs) == before
    return lines[0]


def beam(tmp_path: Path) -> Path:
    cfg = tmp_path / "beam.toml"
    cfg.write_text(tensioned_beam(6, extra=SHORT))
    return cfg


def write_sweep(folder: Path, text: str = SWEEP) -> Path:
    (folder / "base.toml").write_text(SWEEP_BASE)
    (folder / "cd.csv").write_text("reynolds,values\n1e3,1.2\n1e6,1.2\n")
    path = folder / "sweep.toml"
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture(scope="module")
def result(tmp_path_factory) -> Path:
    """A complete result of ``vivjax run`` (the 6-segment beam, 0.4 s)."""
    folder = tmp_path_factory.mktemp("result")
    out = folder / "beam.h5"
    assert main(["run", str(beam(folder)), "-o", str(out), "--no-progress"]) == 0
    return out


@pytest.fixture(scope="module")
def partial(tmp_path_factory) -> Path:
    """The partial file of a run stopped after its first chunk."""
    from vivjax import _pipeline as pipeline
    from vivjax._io.config import load_config

    folder = tmp_path_factory.mktemp("partial")
    out = folder / "run.h5"
    with pytest.raises(pipeline.RunInterrupted):
        pipeline.run_dynamics(load_config(beam(folder)), out, progress=False, stop=lambda: True)
    path = out.with_name("run.h5.partial")
    assert path.is_file() and not out.exists()
    return path


# --- outputs that are inputs ----------------------------------------------------------------


def test_calibrate_never_writes_over_its_record(tmp_path, capsys, no_work):
    shutil.copy(RIGID / "forced.h5", tmp_path / "forced.h5")
    cfg = tmp_path / "cal.toml"
    cfg.write_text((RIGID / "calibrate_forced.toml").read_text())
    record = tmp_path / "forced.h5"
    inputs = [cfg, record]
    refused(capsys, ["calibrate", cfg, "-o", record], inputs, "-o", record, "is an input")
    refused(capsys, ["calibrate", cfg, "-o", cfg], inputs, "-o", cfg, "is an input")
    out = tmp_path / "fit.h5"
    line = refused(
        capsys, ["calibrate", cfg, "-o", out, "--checkpoint", record], inputs, "--checkpoint"
    )
    assert str(record) in line
    assert not out.exists() and not out.with_name("fit.h5.lock").exists()


def test_synth_never_writes_over_its_config_or_a_table_it_names(tmp_path, capsys, no_work):
    cfg = tmp_path / "synth.toml"
    cfg.write_text((RIGID / "synth_fixed_rough.toml").read_text())
    table = tmp_path / "truth_cd_rough.h5"
    shutil.copy(RIGID / "truth_cd_rough.h5", table)
    for target in (table, cfg):
        refused(capsys, ["synth", cfg, "-o", target], [cfg, table], "-o", target, "is an input")


def test_sweep_never_writes_over_a_table_of_its_base_config(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("vivjax.sweep._run.make_plan", _must_not_run)
    cfg = write_sweep(tmp_path)
    inputs = [cfg, tmp_path / "base.toml", tmp_path / "cd.csv"]
    for target in inputs:
        refused(capsys, ["sweep", cfg, "-o", target], inputs, "-o", target, "is an input")


def test_run_verbs_and_plot_share_the_rule(tmp_path, capsys, result):
    cfg = beam(tmp_path)
    for verb in ("run", "statics", "modes"):
        refused(capsys, [verb, cfg, "-o", cfg], [cfg], "-o", cfg, "is an input")
    refused(capsys, ["post", result, "-o", result], [result], "-o", result, "is an input")
    refused(capsys, ["plot", result, "-o", result], [result], "-o", result, "is an input")
    refused(capsys, ["plot", result, "-o", cfg], [result, cfg], "-o", cfg, "is a file")


def test_one_writer_at_a_time_for_every_verb(tmp_path, capsys, result, no_work):
    from vivjax._io.files import claim_output

    shutil.copy(RIGID / "forced.h5", tmp_path / "forced.h5")
    cal = tmp_path / "cal.toml"
    cal.write_text((RIGID / "calibrate_forced.toml").read_text())
    out = tmp_path / "busy.h5"
    with claim_output(out):
        refused(
            capsys, ["calibrate", cal, "-o", out], [cal], out, "being written by another process"
        )
        refused(
            capsys, ["post", result, "-o", out], [result], out, "being written by another process"
        )
    assert not out.exists()


# --- result files that are not (yet) results ------------------------------------------------


def test_post_and_plot_refuse_the_partial_file_of_a_run(tmp_path, capsys, partial):
    for verb in ("post", "plot"):
        line = refused(capsys, [verb, partial, "-o", tmp_path / f"{verb}.out"], [partial], partial)
        assert "incomplete run" in line and "vivjax run" in line and "--resume" in line
        assert not (tmp_path / f"{verb}.out").exists()
    # the same file under a final name: its root attributes still mark it as unfinished
    renamed = tmp_path / "copied.h5"
    shutil.copy(partial, renamed)
    for verb in ("post", "plot"):
        line = refused(capsys, [verb, renamed, "-o", tmp_path / f"{verb}.2"], [renamed], renamed)
        assert "incomplete run" in line


def test_post_names_a_missing_dataset_and_plot_a_file_that_is_not_hdf5(tmp_path, capsys, result):
    broken = tmp_path / "no_wall_tension.h5"
    shutil.copy(result, broken)
    with h5py.File(broken, "r+") as f:
        del f["segments/wall_tension"]
    refused(capsys, ["post", broken, "--no-plots"], [broken], broken, "/segments/wall_tension")
    text = tmp_path / "notes.h5"
    text.write_text("not an HDF5 file\n")
    refused(capsys, ["plot", text], [text], text, "not an HDF5")
    refused(capsys, ["post", text], [text], text, "not an HDF5")


@pytest.mark.parametrize("at", ["5000", "nan", "-1"])
def test_plot_refuses_arc_lengths_outside_the_riser(tmp_path, capsys, result, at):
    with h5py.File(result) as f:
        length = float(f["nodes/arc_length"][-1])
    line = refused(capsys, ["plot", result, "-o", tmp_path / "p", "--at", at], [result], "--at")
    assert f"0 to {length:g} m" in line
    assert not (tmp_path / "p").exists()


# --- sweep options and sizes ----------------------------------------------------------------


def test_sweep_workers_bounded_by_the_cpu_count(tmp_path, capsys, monkeypatch, no_work):
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    cfg = write_sweep(tmp_path)
    refused(capsys, ["sweep", cfg, "--workers", "3"], [cfg], "--workers = 3", "at most 2")
    assert not (tmp_path / "sweep.sweep.h5").exists()


@pytest.mark.parametrize("address", ["not-an-address", "tcp://host", "host:99999", "http://h:1"])
def test_sweep_scheduler_must_be_an_address(tmp_path, capsys, address, no_work):
    cfg = write_sweep(tmp_path)
    refused(
        capsys,
        ["sweep", cfg, "--scheduler", address],
        [cfg],
        "--scheduler",
        repr(address),
        "tcp://HOST:PORT or HOST:PORT",
    )


def test_a_sweep_of_too_many_cases_is_refused_with_its_axes(tmp_path, capsys, monkeypatch, no_work):
    from vivjax.sweep._config import MAX_CASES

    monkeypatch.setattr("vivjax.sweep._config._check_cases", _must_not_run)
    cfg = write_sweep(
        tmp_path,
        SWEEP
        + """
[[sweep.parameters]]
key = "riser.bending_stiffness"
range = {start = 10.0, stop = 50.0, num = 1000}
[[sweep.parameters]]
key = "riser.mass_per_length"
range = {start = 2.0, stop = 3.0, num = 500}
""",
    )
    count = 2 * 1000 * 500
    assert count > MAX_CASES
    line = refused(capsys, ["sweep", cfg], [cfg, tmp_path / "base.toml"], "sweep.parameters")
    for part in (
        "environment.current.surface_speed (2 values)",
        "riser.bending_stiffness (1000 values)",
        "riser.mass_per_length (500 values)",
        f"{count} cases",
        f"at most {MAX_CASES}",
    ):
        assert part in line


def test_a_chunk_too_large_for_the_memory_is_refused_naming_the_key(tmp_path, capsys, no_work):
    from vivjax.sweep._config import machine_memory

    chunk = 10**9
    cfg = write_sweep(tmp_path, SWEEP + f"[sweep.execution]\nchunk_cases = {chunk}\n")
    # the window is the last half of 3 s at 0.05 s: outputs 30 .. 60; 5 nodes
    per_case = 31 * 5 * 3 * 8 * 4
    line = refused(capsys, ["sweep", cfg], [cfg], f"sweep.execution.chunk_cases = {chunk}")
    assert f"at most {int(0.5 * machine_memory() // per_case)}" in line
    assert not (tmp_path / "sweep.sweep.h5").exists()
    assert not (tmp_path / "sweep.sweep.h5.partial").exists()


def test_building_the_cases_of_a_sweep_reports_progress(tmp_path, capsys):
    from vivjax.sweep._config import load_sweep
    from vivjax.sweep._run import make_plan

    sweep = load_sweep(write_sweep(tmp_path))
    capsys.readouterr()
    _, built = make_plan(sweep, progress=True)
    lines = capsys.readouterr().err.splitlines()
    assert len(built) == 2
    assert lines and lines[-1].startswith("sweep set-up: 2/2 case")


# --- stopping -------------------------------------------------------------------------------

#: ``vivjax sweep`` whose set-up (the plan of every case) receives SIGTERM
_TERM_IN_SETUP = """
import os, signal, sys
import vivjax.sweep._run as run
def make_plan(sweep, **options):
    os.kill(os.getpid(), signal.SIGTERM)
    raise AssertionError("SIGTERM did not stop the set-up")
run.make_plan = make_plan
from vivjax.cli import main
sys.exit(main(["sweep", sys.argv[1], "--no-progress"]))
"""


def test_sigterm_while_a_sweep_is_set_up_stops_with_a_message(tmp_path):
    cfg = write_sweep(tmp_path)
    inputs = [cfg, tmp_path / "base.toml", tmp_path / "cd.csv"]
    before = digests(inputs)
    p = subprocess.run(
        [sys.executable, "-c", _TERM_IN_SETUP, cfg.name],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    assert p.returncode == 130, p.stderr
    line = _checked(p.stderr, ["interrupted while preparing the sweep"], before, inputs)
    assert "sweep.sweep.h5" in line
    assert not list(tmp_path.glob("sweep.sweep.h5*"))


def test_claim_output_refuses_a_lock_file_that_is_an_input(tmp_path):
    from vivjax._io.files import OutputError, claim_output

    lock = tmp_path / "out.h5.lock"
    lock.write_text("an input\n")
    with pytest.raises(OutputError, match="lock file"):
        with claim_output(tmp_path / "out.h5", [lock]):
            pass
    assert lock.read_text() == "an input\n"


def _sigint_handler():
    import signal

    return int(signal.getsignal(signal.SIGINT))


def test_local_workers_ignore_the_terminals_ctrl_c():
    """A Ctrl-C at the terminal reaches the whole process group: the local workers ignore
    it (their preload), so only the sweep's process stops, after the chunk in progress."""
    import signal

    pytest.importorskip("distributed")
    from vivjax.sweep._distributed import dask_client

    with dask_client(workers=1) as client:
        handlers = client.run(_sigint_handler)
    assert list(handlers.values()) == [int(signal.SIG_IGN)]
