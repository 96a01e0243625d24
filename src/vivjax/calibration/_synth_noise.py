"""The noise of a synthetic record (:mod:`vivjax.calibration._synth`): Gaussian, of standard
deviation ``noise`` times the RMS of the channel (per sensor for a channel of several
sensors), drawn from the caller's NumPy generator, and the run that carries the noisy
channels with their ``noise_std``.

Imports :mod:`vivjax._io.records`.
"""

from __future__ import annotations

import numpy as np

from vivjax._io.records import Run


def _noisy(x, noise, rng, axis=None):
    """``(x + noise, its standard deviation)``: Gaussian of ``noise`` times the RMS of x
    (per column with ``axis = 0``)."""
    std = noise * np.sqrt(np.mean(x**2, axis=axis))
    return x + std * rng.standard_normal(x.shape), std


def _noise_std(noisy: dict, noise: float) -> dict | None:
    """The ``noise_std`` of a run's channels (None without noise: nothing to state)."""
    return {name: std for name, (_, std) in noisy.items()} if noise > 0 else None


def _noisy_run(run: Run, noisy: dict, noise: float, **kept) -> Run:
    """The run ``run`` with the simulated noisy channels ``noisy`` (name -> (data, std)) as
    its measurements: its name, times, flow and window, the channels' ``noise_std`` and the
    other fields ``kept`` (name -> value) carried over."""
    return Run(
        name=run.name,
        time=run.time,
        tow_speed=run.tow_speed,
        current_profile=run.current_profile,
        window=run.window,
        noise_std=_noise_std(noisy, noise),
        **kept,
        **{name: x for name, (x, _) in noisy.items()},
    )
