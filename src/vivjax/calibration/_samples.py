"""The measured samples of a run that a loss uses, shared by the rigid-cylinder and the
flexible-riser residuals (:mod:`vivjax.calibration._rigid_residuals`,
:mod:`vivjax.calibration._flexible_residuals`).

:func:`window_samples` picks the record samples inside the fitting window, thinned to at
most ``max_samples`` and padded to ``nt`` (the padding continues the times at a given
step and is masked out). :func:`spectral_peak` finds the dominant frequency of a measured
record, the peak of its Hann-windowed periodogram (zero-padded eight-fold), and the band
of +-50 % around it on which the losses' smooth frequency estimate works.
"""

from __future__ import annotations

import numpy as np

__all__ = ["N_FREQUENCIES", "padded_times", "sample_index", "spectral_peak", "window_samples"]

#: Frequencies of the band of the smooth dominant-frequency estimate.
N_FREQUENCIES = 64


def sample_index(
    run, window, max_samples, window_key: str = "calibration.data.window"
) -> tuple[np.ndarray, np.ndarray]:
    """``(time, index)``: the record's times and the indices of the samples a loss uses:
    inside ``window`` (s), thinned to at most ``max_samples`` (every k-th). Raises
    ``ValueError`` for fewer than 4, naming ``window_key``, where the window came from."""
    time = np.asarray(run.time)
    keep = np.ones(time.size, dtype=bool)
    if window is not None:
        keep = (time >= window[0] - 1e-12) & (time <= window[1] + 1e-12)
    index = np.flatnonzero(keep)
    if max_samples is not None and index.size > max_samples:
        index = index[:: int(np.ceil(index.size / max_samples))]
    if index.size < 4:
        raise ValueError(
            f"run {run.name!r}: only {index.size} samples in the window {window}; "
            f"widen {window_key}"
        )
    return time, index


def window_samples(
    run, window, max_samples, nt: int | None, window_key: str
) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    """``(index, ts, nt, mask)`` of a run: the indices and times of the samples a loss
    uses (:func:`sample_index`), the padded length (``nt``, default the sample count) and
    the mask (nt,), 1 on the samples and 0 on the padding. Raises ``ValueError`` for
    ``nt`` below the sample count."""
    time, index = sample_index(run, window, max_samples, window_key)
    ts = time[index]
    nt = index.size if nt is None else nt
    if nt < index.size:
        raise ValueError(f"run {run.name!r}: {index.size} samples but nt = {nt}")
    mask = np.concatenate([np.ones(index.size), np.zeros(nt - index.size)])
    return index, ts, nt, mask


def padded_times(ts: np.ndarray, nt: int, dt: float) -> np.ndarray:
    """The sample times ``ts`` continued at the step ``dt`` to ``nt`` entries."""
    return np.concatenate([ts, ts[-1] + dt * np.arange(1, nt - ts.size + 1)])


def spectral_peak(x: np.ndarray, ts: np.ndarray) -> tuple[float, np.ndarray, bool]:
    """``(f_peak, freq_grid, has_power)`` of a measured record ``x`` (samples,) or
    (samples, columns), mean removed, sampled at ``ts``: the frequency (Hz) of the peak of
    its Hann-windowed periodogram (of a 2-d record, the power summed over the columns),
    at least one over the record's span; the band (N_FREQUENCIES,) of 0.5 to 1.5 times it;
    whether the periodogram has any power above zero frequency (if not, ``f_peak`` is
    1 Hz)."""
    n = x.shape[0]
    n_fft = 8 * int(2 ** np.ceil(np.log2(n)))
    if x.ndim == 1:
        spectrum = np.abs(np.fft.rfft(x * np.hanning(n), n_fft))
    else:
        spectrum = np.sum(
            np.abs(np.fft.rfft(x * np.hanning(n)[:, None], n_fft, axis=0)) ** 2, axis=1
        )
    fr = np.fft.rfftfreq(n_fft, float(np.median(np.diff(ts))))
    spectrum[0] = 0.0
    has_power = bool(np.any(spectrum > 0))
    f_peak = fr[int(np.argmax(spectrum))] if has_power else 1.0
    f_peak = max(f_peak, 1.0 / (ts[-1] - ts[0]))
    return f_peak, np.linspace(0.5 * f_peak, 1.5 * f_peak, N_FREQUENCIES), has_power
