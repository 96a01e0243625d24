"""Modal analysis of flexible-riser responses, as towing-tank experiments do it.

Accelerometers at a few arc lengths s_j measure the cross-flow (and in-line) accelerations
a(s_j, t). Writing the response as a sum of mode shapes, ``a(s_j, t) = sum_k phi_k(s_j)
qdd_k(t)``, the modal accelerations are the least-squares solution ``qdd(t) = P a(t)`` with
``P = pinv(Phi)``, ``Phi`` (sensors, modes) the shapes at the sensors (Lie and Kaasen, J.
Fluids Struct. 22, 2006; Trim et al., J. Fluids Struct. 21, 2005). Mode shapes are

- ``"sine"``: ``sin(k pi s / L)``, k = 1..K, the modes of a pinned-pinned tensioned beam of
  uniform tension (exact for a taut string and a uniform beam; close for a vertical riser
  whose tension varies little), or
- ``"model"``: the cross-flow modes of the model about its rest shape
  (:func:`vivjax._solvers.modes.solve_modes`), interpolated to the sensors.

The modal amplitude of mode k is ``sqrt(2) RMS(q_k)`` over the window (the amplitude of a
sinusoid with that RMS): of the modal acceleration, or of the modal displacement after
double integration in the frequency domain (``X(f) = -A(f) / (2 pi f)^2`` above a cut-off
``f_low``, zero below, which removes the drift that a time-domain double integration of
noisy accelerations gives). Both are phase-free, so they are fit for free vibration. The
dominant mode is the one with the largest amplitude.

Imports :mod:`vivjax._solvers.modes` and :mod:`vivjax.calibration._setups`.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from vivjax._solvers.modes import solve_modes
from vivjax.calibration._setups import interpolation_matrix

__all__ = [
    "MODE_SHAPES",
    "dominant_mode",
    "double_integrate",
    "modal_amplitudes",
    "modal_projector",
    "model_mode_shapes",
    "sine_mode_shapes",
]

MODE_SHAPES = ("sine", "model")


def sine_mode_shapes(arc_length, length: float, count: int) -> np.ndarray:
    """(count, points) pinned-pinned shapes ``sin(k pi s / L)``, k = 1..count."""
    s = np.asarray(arc_length, dtype=np.float64)
    k = np.arange(1, count + 1)[:, None]
    return np.sin(k * np.pi * s[None, :] / length)


def model_mode_shapes(model, arc_length, count: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` lowest cross-flow (y) modes of ``model`` about its rest shape
    (``boundary.anchor``), interpolated to ``arc_length``: ``(shapes (count, points),
    frequencies (count,) Hz)``, each shape scaled to a largest value of 1 at the nodes."""
    modes = solve_modes(model, model.boundary.anchor, count=4 * count + 4)
    cf = np.abs(modes.shape[:, :, 1]).max(axis=1) >= np.abs(modes.shape[:, :, 0]).max(axis=1)
    shapes = modes.shape[cf][:count, :, 1]
    if shapes.shape[0] < count:
        raise ValueError(f"only {shapes.shape[0]} cross-flow modes found; lower the mode count")
    weights = interpolation_matrix(np.asarray(model.arc_length), arc_length)
    return shapes @ weights.T, modes.frequency[cf][:count]


def modal_projector(shapes: np.ndarray) -> np.ndarray:
    """(modes, points) least-squares projector ``pinv(Phi)`` of shapes (modes, points).

    Raises ``ValueError`` when there are fewer sensors than modes or the shapes are not
    independent at the sensors (a sensor on a node of every mode)."""
    phi = np.asarray(shapes, dtype=np.float64).T
    if phi.shape[0] < phi.shape[1]:
        raise ValueError(
            f"{phi.shape[1]} modes from {phi.shape[0]} sensors: use at most as "
            "many modes as sensors"
        )
    if np.linalg.matrix_rank(phi) < phi.shape[1]:
        raise ValueError(
            "the mode shapes are not independent at the sensor positions; use "
            "fewer modes or other sensors"
        )
    return np.linalg.pinv(phi)


def double_integrate(
    acc: Float[Array, "time ..."], mask: Float[Array, " time"], dt, f_low
) -> Float[Array, "time ..."]:
    """Displacement from acceleration in the frequency domain (masked samples are zeroed,
    the mean over the window removed, frequencies below ``f_low`` Hz dropped)."""
    n = acc.shape[0]
    m = mask.reshape((n,) + (1,) * (acc.ndim - 1))
    count = jnp.sum(mask)
    mean = jnp.sum(acc * m, axis=0) / count
    x = (acc - mean) * m
    spec = jnp.fft.rfft(x, axis=0)
    f = jnp.fft.rfftfreq(n, dt)
    keep = f >= f_low
    gain = jnp.where(keep, -1.0 / (2.0 * jnp.pi * jnp.where(keep, f, 1.0)) ** 2, 0.0)
    gain = gain.reshape((-1,) + (1,) * (acc.ndim - 1))
    return jnp.fft.irfft(spec * gain.astype(spec.dtype), n=n, axis=0) * m


def modal_amplitudes(
    signal: Float[Array, "time points"],
    projector: Float[Array, "modes points"],
    mask: Float[Array, " time"],
    dt=None,
    f_low=None,
) -> Float[Array, " modes"]:
    """``sqrt(2) RMS`` over the window of each modal response ``P signal(t)``; with ``dt``
    and ``f_low`` the signal (an acceleration) is double-integrated first (displacement)."""
    q = signal @ projector.T
    if dt is not None:
        q = double_integrate(q, mask, dt, f_low)
    n = jnp.sum(mask)
    mean = jnp.sum(q * mask[:, None], axis=0) / n
    ms = jnp.sum(((q - mean) * mask[:, None]) ** 2, axis=0) / n
    return jnp.where(ms > 0, jnp.sqrt(2.0 * jnp.where(ms > 0, ms, 1.0)), 0.0)


def dominant_mode(amplitudes) -> int:
    """1-based number of the mode with the largest amplitude."""
    return int(np.argmax(np.asarray(amplitudes))) + 1
