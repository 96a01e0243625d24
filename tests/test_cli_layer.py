"""The command layer: one module per verb under ``vivjax._cli``, errors turned into exit
statuses in one place (``vivjax._exit.exit_status``, called by ``vivjax.cli.main``), one
interrupt type, and every output through ``vivjax._io.files.claim_output``."""

import ast
import hashlib
import shutil
from pathlib import Path

import pytest

from vivjax._errors import RunError, UserError
from vivjax._interrupts import Interrupted
from vivjax.cli import _parser, main

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "vivjax"
RIGID = ROOT / "calibration" / "rigid_cylinder"
VERBS = ("run", "statics", "modes", "check", "plot", "post", "viv", "sweep", "calibrate")
VERBS += ("synth", "record")


def test_every_verb_is_a_module_of_the_cli_package():
    import importlib

    from vivjax._cli import VERBS as listed

    assert listed == VERBS
    parser = _parser()
    for verb in VERBS:
        module = importlib.import_module(f"vivjax._cli.{verb}")
        assert isinstance(module.HELP, str) and module.HELP
        handler = getattr(module, f"{verb}_from_args")
        argv = {"record": ["record", "check", "r.h5"], "run": ["run"]}.get(verb, [verb, "x"])
        if verb in ("calibrate", "synth"):
            argv += ["-o", "out.h5"]
        args = parser.parse_args(argv)
        assert args.handler is handler, verb
        assert args.debug is False
        assert parser.parse_args([*argv, "--debug"]).debug is True, verb


def test_the_sweep_options_are_reachable():
    args = _parser().parse_args(["sweep", "s.toml", "--no-plots", "--no-progress"])
    assert args.no_plots and args.no_progress and args.workers is None


def _raising(monkeypatch, error: BaseException):
    """``vivjax check`` whose handler raises ``error``."""

    def handler(args):
        raise error

    monkeypatch.setattr("vivjax._cli.check.check_from_args", handler)


@pytest.mark.parametrize(
    ("error", "status", "line"),
    [
        (UserError("riser.segments = 0: must be >= 1"), 2, "riser.segments = 0: must be >= 1"),
        (RunError("static equilibrium not found"), 1, "static equilibrium not found"),
        (
            Interrupted("fit stopped after iteration 3 of 9", resume="vivjax calibrate c.toml"),
            130,
            "fit stopped after iteration 3 of 9; continue with: vivjax calibrate c.toml",
        ),
        (KeyboardInterrupt(), 130, "interrupted"),
        (
            ZeroDivisionError("a fault"),
            1,
            "internal error: ZeroDivisionError: a fault (rerun with --debug for the traceback)",
        ),
    ],
)
def test_errors_become_exit_statuses_in_one_place(monkeypatch, capsys, error, status, line):
    """A verb raises; ``vivjax`` prints one line without a traceback and exits with the
    status of the error's family; with ``--debug`` the error itself reaches the caller."""
    _raising(monkeypatch, error)
    assert main(["check", "c.toml"]) == status
    err = capsys.readouterr().err
    assert err.splitlines()[0] == f"vivjax: {line}", err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    with pytest.raises(type(error)):
        main(["check", "c.toml", "--debug"])


def test_a_config_error_says_so(monkeypatch, capsys):
    from vivjax._io.schema import ConfigError

    _raising(monkeypatch, ConfigError(["riser.lenght: unknown key", "riser.segments: missing"]))
    assert main(["check", "c.toml"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "vivjax: config error: riser.lenght: unknown key",
        "vivjax: config error: riser.segments: missing",
    ]


def _handlers_returning_statuses(path: Path) -> list[str]:
    """``return 2`` / ``return 130`` (and ``1``) inside an ``except`` clause of ``path``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ExceptHandler):
            for inner in ast.walk(node):
                if (
                    isinstance(inner, ast.Return)
                    and isinstance(inner.value, ast.Constant)
                    and inner.value.value in (1, 2, 130)
                ):
                    found.append(f"{path.relative_to(SRC)}:{inner.lineno}")
    return found


def test_no_other_module_maps_errors_to_statuses():
    """Only ``vivjax._exit`` turns a caught error into an exit status."""
    found = []
    for path in sorted(SRC.rglob("*.py")):
        if path.name != "_exit.py":
            found += _handlers_returning_statuses(path)
    assert not found, found


def test_the_three_interrupts_are_one_type():
    from vivjax._pipeline import RunInterrupted
    from vivjax.calibration._optimise import FitInterrupted
    from vivjax.sweep._run import SweepInterrupted

    assert SweepInterrupted is FitInterrupted is RunInterrupted is Interrupted
    assert issubclass(Interrupted, RuntimeError)
    fit = Interrupted.of_fit(Path("c.h5"), 3, 9)
    assert (fit.checkpoint, fit.done, fit.total) == (Path("c.h5"), 3, 9)
    assert str(fit) == "fit stopped after iteration 3 of 9; the checkpoint is c.h5"
    run = Interrupted.of_run(1.5, "r.h5.partial.d")
    assert (run.time, run.partial) == (1.5, Path("r.h5.partial.d"))


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def no_fit(monkeypatch):
    def must_not_run(*args, **kwargs):
        raise AssertionError("the command started work before refusing its output")

    for name in ("build_problem", "synthesize_record"):
        monkeypatch.setattr(f"vivjax.calibration._commands.{name}", must_not_run)


def test_calibrate_main_refuses_its_own_record_as_output(tmp_path, capsys, no_fit):
    """The script entry point goes through the same output claim and the same mapping:
    ``-o`` onto the record it reads is one line, status 2, the record untouched."""
    from vivjax.calibration._commands import calibrate_main

    record = tmp_path / "forced.h5"
    shutil.copy(RIGID / "forced.h5", record)
    cfg = tmp_path / "cal.toml"
    cfg.write_text((RIGID / "calibrate_forced.toml").read_text())
    before = _digest(record)
    capsys.readouterr()
    assert calibrate_main(cfg, record, progress=False) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"vivjax: -o {str(record)!r}: is an input"), err
    assert _digest(record) == before
    assert not record.with_name("forced.h5.lock").exists()


def test_synth_main_refuses_its_own_config_as_output(tmp_path, capsys, no_fit):
    from vivjax.calibration._commands import synth_main

    cfg = tmp_path / "synth.toml"
    cfg.write_text((RIGID / "synth_fixed_rough.toml").read_text())
    shutil.copy(RIGID / "truth_cd_rough.h5", tmp_path / "truth_cd_rough.h5")
    before = _digest(cfg)
    capsys.readouterr()
    assert synth_main(cfg, cfg) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "is an input of this command" in err[0], err
    assert _digest(cfg) == before


def test_calibrate_refuses_a_plots_folder_that_is_an_input(tmp_path, capsys, no_fit):
    """``--plots`` onto the record is refused before the fit (the plots are written after
    it), one line naming the option."""
    record = tmp_path / "forced.h5"
    shutil.copy(RIGID / "forced.h5", record)
    cfg = tmp_path / "cal.toml"
    cfg.write_text((RIGID / "calibrate_forced.toml").read_text())
    before = _digest(record)
    capsys.readouterr()
    assert (
        main(["calibrate", str(cfg), "-o", str(tmp_path / "fit.h5"), "--plots", str(record)]) == 2
    )
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"vivjax: --plots {str(record)!r}: is an input"), err
    assert _digest(record) == before and not (tmp_path / "fit.h5").exists()
