"""Fits on Dask workers: the runs in chunks, the chunks in groups, one task per group.

The fitted values and the loss history on two workers equal those of the one-process fit
bit for bit, for Adam and for Levenberg-Marquardt, however the chunks are grouped; a fit
interrupted on workers resumes from its checkpoint to the same result; bad options are one
line each, before any work. The campaign is a reduced copy of
calibration/rigid_cylinder/calibrate_fixed.toml: five fixed-cylinder runs, CD(Re) on four
grid points from the mean drag, with a smoothness penalty (so both the runs' part and the
driver's part of the loss are in play).
"""

import dataclasses
import itertools
from pathlib import Path

import h5py
import numpy as np
import pytest

from vivjax.calibration._config import parse_calibration_config
from vivjax.calibration._groups import make_chunks, make_groups
from vivjax.calibration._optimise import FitInterrupted, fit
from vivjax.calibration._problem import build_problem
from vivjax.cli import main

RECORD = Path(__file__).resolve().parents[1] / "calibration" / "rigid_cylinder" / "fixed.h5"


def config_text(method: str = "adam", extra: str = "") -> str:
    return f"""
[calibration]
records = ["{RECORD}"]
runs = ["u0.50", "u0.95", "u1.35", "u1.90", "u2.90"]
[calibration.parameters.drag_normal]
reynolds = [1.5e5, 3.2e5, 6.5e5, 1.2e6]
initial = 1.0
bounds = [0.05, 3.0]
[calibration.simulation]
runs_per_batch = 2
[calibration.loss]
terms = ["mean_drag"]
smoothness = 0.01
[calibration.optimizer]
method = "{method}"
learning_rate = 0.1
iterations = 4
checkpoint_every = 1
[calibration.output]
write_plots = false
{extra}"""


def with_config(problem, **changes):
    return dataclasses.replace(problem, config=dataclasses.replace(problem.config, **changes))


@pytest.fixture(scope="module")
def problem():
    return build_problem(parse_calibration_config(config_text()))


@pytest.fixture(scope="module")
def one_process(problem):
    """The one-process fits: {method: FitResult}."""
    return {
        m: fit(with_config(problem, method=m), progress=False)
        for m in ("adam", "levenberg_marquardt")
    }


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, processes=False, threads_per_worker=1, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        yield client


def assert_same_fit(a, b):
    np.testing.assert_array_equal(a.theta, b.theta)
    np.testing.assert_array_equal(a.loss_history, b.loss_history)
    for key in a.values:
        np.testing.assert_array_equal(a.values[key], b.values[key])
    assert (a.iterations, a.converged, a.failed) == (b.iterations, b.converged, b.failed)


def test_chunks_and_groups_keep_every_run_once_in_order():
    for counts, per_batch in itertools.product(((1,), (5,), (3, 4), (9, 1, 17), (200,)), (1, 2, 8)):
        chunks = make_chunks(counts, per_batch)
        runs = [(b, i) for b, start, stop, _ in chunks for i in range(start, stop)]
        assert runs == [(b, i) for b, n in enumerate(counts) for i in range(n)]
        for b, n in enumerate(counts):
            sizes = [stop - start for c, start, stop, _ in chunks if c == b]
            assert len(sizes) == -(-n // per_batch) and max(sizes) - min(sizes) <= 1
            assert max(sizes) <= per_batch
            assert {size for c, *_, size in chunks if c == b} == {max(sizes)}
        for n_groups in (1, 2, 3, 4):
            groups = make_groups(chunks, n_groups=n_groups)
            assert [c for g in groups for c in g] == list(chunks)
            assert len(groups) == min(n_groups, len(chunks)) and all(groups)
            share = sum(counts) / len(groups)
            largest = max(stop - start for _, start, stop, _ in chunks)
            for g in groups:  # each group within a chunk of its share of the runs
                assert abs(sum(stop - start for _, start, stop, _ in g) - share) <= largest
        for per_task in (1, 3, 10):
            groups = make_groups(chunks, runs_per_task=per_task)
            assert [c for g in groups for c in g] == list(chunks)
            for g in groups:
                assert len(g) == 1 or sum(stop - start for _, start, stop, _ in g) <= per_task


@pytest.mark.slow
def test_adam_on_two_workers_equals_the_one_process_fit(problem, one_process, client):
    local = one_process["adam"]
    assert local.loss_history[-1] < 0.7 * local.loss_history[0]  # it does fit
    # one group per worker (the three chunks: 2 + 2 | 1 runs), then one chunk per task
    assert_same_fit(fit(with_config(problem, method="adam"), progress=False, client=client), local)
    per_task = with_config(problem, method="adam", runs_per_task=1)
    assert_same_fit(fit(per_task, progress=False, client=client), local)


@pytest.mark.slow
def test_levenberg_marquardt_on_two_workers_equals_the_one_process_fit(
    problem, one_process, client
):
    local = one_process["levenberg_marquardt"]
    assert local.loss_history[-1] < 0.1 * local.loss_history[0]
    lm = with_config(problem, method="levenberg_marquardt")
    assert_same_fit(fit(lm, progress=False, client=client), local)
    assert_same_fit(fit(with_config(lm, runs_per_task=4), progress=False, client=client), local)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["adam", "levenberg_marquardt"])
def test_a_fit_stopped_on_workers_resumes_to_the_same_result(
    problem, one_process, client, tmp_path, method
):
    p = with_config(problem, method=method)
    ckpt = tmp_path / "fit.checkpoint.h5"
    asked = itertools.count(1)
    with pytest.raises(FitInterrupted) as info:
        fit(p, checkpoint=ckpt, progress=False, client=client, stop=lambda: next(asked) >= 2)
    assert info.value.done == 2 and ckpt.exists()
    resumed = fit(p, checkpoint=ckpt, resume=True, progress=False, client=client)
    assert_same_fit(resumed, one_process[method])


def test_bad_worker_options_are_one_line_each(tmp_path, capsys, monkeypatch):
    cfg = tmp_path / "fit.toml"
    cfg.write_text(config_text())
    out = tmp_path / "fitted.h5"
    assert main(["calibrate", str(cfg), "-o", str(out), "--workers", "0"]) == 2
    assert capsys.readouterr().err.splitlines() == ["vivjax: --workers = 0: must be at least 1"]
    assert main(["calibrate", str(cfg), "-o", str(out), "--scheduler", "nowhere"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("vivjax: --scheduler = 'nowhere': not a scheduler")
    pytest.importorskip("distributed")
    lbfgs = tmp_path / "lbfgs.toml"
    lbfgs.write_text(config_text("lbfgs"))
    assert main(["calibrate", str(lbfgs), "-o", str(out), "--workers", "1"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "vivjax: config error: calibration.optimizer.method = 'lbfgs': --workers needs one of "
        "adam, levenberg_marquardt (L-BFGS evaluates the loss inside its line search)"
    ]
    monkeypatch.setattr("vivjax._workers.dask_available", lambda: False)
    assert main(["calibrate", str(cfg), "-o", str(out), "--workers", "1"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        'vivjax: --workers needs Dask: pip install "vivjax[distributed]"'
    ]
    assert not out.exists()


def _fitted(path: Path) -> dict:
    with h5py.File(path, "r") as f:
        return {
            "values": np.asarray(f["drag_normal/values"]),
            "loss_history": np.asarray(f["fit/loss_history"]),
        }


@pytest.mark.slow
def test_the_command_on_two_worker_processes_writes_the_one_process_tables(tmp_path, capsys):
    pytest.importorskip("distributed")
    cfg = tmp_path / "fit.toml"
    cfg.write_text(config_text("levenberg_marquardt"))
    common = ["calibrate", str(cfg), "--no-covariance", "--no-progress"]
    assert main([*common, "-o", str(tmp_path / "here.h5")]) == 0
    assert main([*common, "-o", str(tmp_path / "dask.h5"), "--workers", "2"]) == 0
    here, dask = _fitted(tmp_path / "here.h5"), _fitted(tmp_path / "dask.h5")
    for key in here:
        np.testing.assert_array_equal(dask[key], here[key])
