"""Test configuration: float64 everywhere, strict dtype promotion, and a time budget for the
tests marked ``slow``.

``slow`` tests run after all the others, and only while the session is inside its budget:
once ``VIVJAX_SLOW_BUDGET_S`` seconds (default 600) have passed since the session started,
the remaining slow tests are skipped, with the reason in the report. CI (2 cores, a fresh
install, a 25-minute limit) then finishes on a slow machine too; ``VIVJAX_SLOW_BUDGET_S=inf``
runs them all, ``-m 'not slow'`` none.
"""

import os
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


def pytest_configure(config):
    _slow_budget()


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
