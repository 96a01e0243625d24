"""Test configuration: float64 everywhere, strict dtype promotion, and a time budget for the
tests marked ``slow``.

``slow`` tests run after all the others, and only while the session is inside its budget:
once ``VIVJAX_SLOW_BUDGET_S`` seconds (default 600) have passed since the session started,
the remaining slow tests are skipped, with the reason in the report. CI (2 cores, a fresh
install, a 25-minute limit) then finishes on a slow machine too; ``VIVJAX_SLOW_BUDGET_S=inf``
runs them all, ``-m 'not slow'`` none.

The README's command runs the tests in two processes (pytest-xdist, ``-n 2``), each with
its own budget clock. They share one persistent compilation cache, made for the run (the
same program compiled by both, or by two tests, is compiled once); the user's cache
(``VIVJAX_CACHE_DIR``, which the CLI tests would otherwise turn on) is never read or
written, so a run's time does not depend on an earlier one.
"""

import os
import shutil
import tempfile
import time

import jax
import pytest

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_dtype_promotion", "strict")

_BUDGET_ENV = "VIVJAX_SLOW_BUDGET_S"
_START = time.monotonic()


def _slow_budget() -> float:
    raw = os.environ.get(_BUDGET_ENV, "600")
    try:
        return float(raw)
    except ValueError:
        raise pytest.UsageError(
            f"{_BUDGET_ENV} = {raw!r}: give seconds (a number, or inf)") from None


_CACHE_ENV = "VIVJAX_TEST_CACHE_DIR"
_OWN_CACHE: list[str] = []  # the folder this process made (and removes at the end)


def pytest_configure(config):
    """Check the budget; point JAX (and the CLI, called in-process) at the run's cache.

    The first process (the xdist controller, or the only one) makes the folder; the workers
    it starts inherit its environment and so the folder."""
    _slow_budget()
    folder = os.environ.get(_CACHE_ENV)
    if not folder:
        folder = tempfile.mkdtemp(prefix="vivjax-test-xla-")
        os.environ[_CACHE_ENV] = folder
        _OWN_CACHE.append(folder)
    os.environ["VIVJAX_CACHE_DIR"] = folder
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


def pytest_runtest_setup(item):
    if "slow" not in item.keywords:
        return
    elapsed, budget = time.monotonic() - _START, _slow_budget()
    if elapsed > budget:
        pytest.skip(f"slow test not run: the session has taken {elapsed:.0f} s, past "
                    f"{_BUDGET_ENV} = {budget:g} s")
