"""The ``vivjax`` command: run, statics, modes, check, plot, post, viv, sweep, calibrate, synth,
record.

Each verb is a module of :mod:`vivjax._cli` (its arguments and its handler, which raises
the library's errors). The parser is built without importing JAX, so ``vivjax --help``
and ``vivjax --version`` answer at once; each handler imports the library when it runs.
:func:`main` turns on float64 (the library itself does not) and JAX's persistent
compilation cache, runs the handler, and is the one place where errors become exit
statuses (:func:`vivjax._exit.exit_status`), each a line on stderr without a traceback
(``--debug`` shows it): 2 for bad input (:class:`vivjax._errors.UserError`: configs, files,
options, outputs), 1 for a run that failed (:class:`vivjax._errors.RunError`, I/O errors),
130 for a job stopped on request (:class:`vivjax._interrupts.Interrupted`, with the command
that continues it) or after Ctrl-C or SIGTERM (SIGTERM is turned into the same
``KeyboardInterrupt`` as Ctrl-C, so a job stopped by a batch system ends with its message
too; the long jobs stop cleanly at their next safe point,
:class:`vivjax._interrupts.StopRequest`).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
from pathlib import Path

from vivjax._cli import VERBS, build_parser
from vivjax._version import __version__

#: the verbs; each is the module ``vivjax._cli.<verb>`` (arguments and handler)
_VERBS = VERBS


def _parser() -> argparse.ArgumentParser:
    return build_parser(__version__)


def _enable_compilation_cache(jax) -> None:
    """JAX's persistent compilation cache, so a second run skips most compilation.

    The folder is ``$VIVJAX_CACHE_DIR`` (default ``~/.cache/vivjax/xla``); set it to an empty
    string to switch the cache off. Every program is cached, however short its compile
    (``jax_persistent_cache_min_compile_time_secs`` = ``$VIVJAX_CACHE_MIN_COMPILE_SECS``,
    default 0; the test suite sets 0.5 s, which suits its thousands of programs, each
    compiled once): a run compiles about a hundred small
    programs besides the solver's chunk (eager operations of the set-up, the statics'
    pieces, the post-processing), each under 0.5 s, together several seconds of every
    repeated run (docs/benchmarks.md, "The damped deck").
    """
    folder = os.environ.get("VIVJAX_CACHE_DIR", str(Path.home() / ".cache" / "vivjax" / "xla"))
    if folder:
        jax.config.update("jax_compilation_cache_dir", folder)
        least = float(os.environ.get("VIVJAX_CACHE_MIN_COMPILE_SECS", "0") or 0)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", least)


#: XLA CPU flags the CLI sets unless XLA_FLAGS already names them, for the jaxlib
#: releases they were measured on (XLA aborts on a flag it does not know, and these are
#: experimental). YNNPACK fusions (XLA's experimental CPU fusion path, on by default in
#: jaxlib 0.10) run the riser's small element-wise kernels slower than XLA's own
#: emitters (docs/benchmarks.md, "XLA flags").
XLA_CPU_FLAGS = {"--xla_cpu_experimental_ynn_fusion_type": ""}
XLA_CPU_FLAGS_JAXLIB = ("0.10.",)


def xla_flags(current: str, jaxlib_version: str) -> str:
    """``current`` (the XLA_FLAGS value) with :data:`XLA_CPU_FLAGS` appended where it does
    not set them itself, if ``jaxlib_version`` is one of :data:`XLA_CPU_FLAGS_JAXLIB`."""
    if not jaxlib_version.startswith(XLA_CPU_FLAGS_JAXLIB):
        return current
    given = {item.split("=", 1)[0] for item in current.split()}
    extra = [f"{name}={value}" for name, value in XLA_CPU_FLAGS.items() if name not in given]
    return " ".join([current.strip(), *extra]).strip()


def start_jax():
    """Float64, the XLA flags and the compilation cache, before JAX starts its backend.

    ``EQX_ON_ERROR=nan`` (unless set): equinox's runtime checks inside diffrax's loop are
    host callbacks under the default ``raise``, and JAX does not cache a program with a
    host callback; with ``nan`` a failed check gives NaN, which the solvers report as a
    failed integration (they run with ``throw=False`` and check the state).
    """
    from importlib import metadata

    os.environ.setdefault("EQX_ON_ERROR", "nan")
    os.environ["XLA_FLAGS"] = xla_flags(os.environ.get("XLA_FLAGS", ""), metadata.version("jaxlib"))
    import jax

    jax.config.update("jax_enable_x64", True)
    _enable_compilation_cache(jax)
    return jax


def _terminated(signum, frame):
    raise KeyboardInterrupt


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM raises ``KeyboardInterrupt`` for the life of the block (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    with _sigterm_as_interrupt():
        return _main(args, argv)


def _main(args, argv) -> int:
    from vivjax._exit import exit_status

    def call():
        start_jax()
        return args.handler(args)

    return exit_status(
        call, debug=getattr(args, "debug", False), process=True, hard_exit=argv is None
    )


if __name__ == "__main__":
    sys.exit(main())
