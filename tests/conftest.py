"""Test configuration: float64 everywhere, strict dtype promotion, the slow tests last.

Tests marked ``slow`` (those that take more than about 10 s on one core: fits, gradients
against finite differences, Dask clusters, subprocesses, CLI runs) run after all the
others; ``-m "not slow"`` is the fast tier for everyday work. A selected test is
never skipped for time.

The README's command runs the tests in two processes (pytest-xdist, ``-n 2``). They share
one persistent compilation cache, made for the run (the same program compiled by both, or
by two tests, is compiled once); the user's cache
(``VIVJAX_CACHE_DIR``, which the CLI tests would otherwise turn on) is never read or
written, so a run's time does not depend on an earlier one.

An xdist worker has 5 s, once the controller tells it to stop, to finish before execnet
sends it SIGINT; the garbage collections of pytest's teardown over a worker's heap of
compiled programs can take longer on a loaded machine, and the interrupt then lands in
JAX's garbage-collection callback (a ``PytestUnraisableExceptionWarning`` ending in
``KeyboardInterrupt``). Each worker therefore collects before it reports finished and
freezes what survives, so the collections after the report have nothing to traverse.

Every compiled XLA:CPU program holds about two hundred memory mappings (its kernels' code
and data), and Linux refuses a process more than ``vm.max_map_count`` (65 530 by default):
past it, the JIT's next allocation fails inside XLA and the worker dies of a segmentation
fault. A worker of the full suite compiles several hundred programs, most of them held by
module-level ``jax.jit`` caches, so once its mappings pass :data:`_MAPPINGS_LIMIT` the next
test starts from empty in-memory caches (``jax.clear_caches``); the persistent cache still
serves what was compiled.

Equinox's runtime checks run as ``EQX_ON_ERROR=nan``, as in the CLI
(:func:`vivjax.cli.start_jax`): under the default ``raise`` each check inside a solver's
loop is a host callback, which makes the program larger and slower to compile and keeps
it out of the persistent cache. A failed check gives NaN, which the solvers report as a
failed integration. Equinox reads the variable when it is imported, so it is set here,
before anything imports it.
"""

import gc
import os
import shutil
import sys
import tempfile

os.environ.setdefault("EQX_ON_ERROR", "nan")
if "equinox" in sys.modules:  # a plugin imported it first: the setting would not hold
    from equinox._config import EQX_ON_ERROR as _ON_ERROR

    assert _ON_ERROR == os.environ["EQX_ON_ERROR"], "equinox was imported before conftest.py"

import jax  # noqa: E402
import pytest  # noqa: E402

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_dtype_promotion", "strict")

_CACHE_ENV = "VIVJAX_TEST_CACHE_DIR"
_OWN_CACHE: list[str] = []  # the folder this process made (and removes at the end)
_MAPPINGS_LIMIT = 30_000  # well below vm.max_map_count (65 530), above any one test's needs
_MAPS = "/proc/self/maps"


def pytest_configure(config):
    """Point JAX (and the CLI, called in-process) at the run's cache.

    The first process (the xdist controller, or the only one) makes the folder; the workers
    it starts inherit its environment and so the folder."""
    folder = os.environ.get(_CACHE_ENV)
    if not folder:
        folder = tempfile.mkdtemp(prefix="vivjax-test-xla-")
        os.environ[_CACHE_ENV] = folder
        _OWN_CACHE.append(folder)
    os.environ["VIVJAX_CACHE_DIR"] = folder
    os.environ["VIVJAX_CACHE_MIN_COMPILE_SECS"] = "0.5"  # the CLI, called in-process, too
    jax.config.update("jax_compilation_cache_dir", folder)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


def pytest_unconfigure(config):
    for folder in _OWN_CACHE:
        shutil.rmtree(folder, ignore_errors=True)


def pytest_collection_modifyitems(config, items):
    """The slow tests last, each group in collection order."""
    fast = [item for item in items if "slow" not in item.keywords]
    slow = [item for item in items if "slow" in item.keywords]
    items[:] = fast + slow


def _mappings() -> int:
    with open(_MAPS, "rb") as maps:
        return maps.read().count(b"\n")


@pytest.fixture(autouse=True)
def _release_compiled_programs():
    """Empty JAX's in-memory caches before a test when the process holds too many mappings."""
    if os.path.exists(_MAPS) and _mappings() > _MAPPINGS_LIMIT:
        jax.clear_caches()
        gc.collect()
    yield


def pytest_sessionfinish(session):
    """In an xdist worker (this runs before it reports finished): collect the garbage of
    the run and move the survivors out of later collections (``gc.freeze``)."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        gc.collect()
        gc.freeze()
