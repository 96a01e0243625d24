r"""Vessel motion of a riser's hang-off point from displacement RAOs (docs/vessel.md).

A vessel's first-order wave-frequency motion is given by its displacement response
amplitude operators (RAOs): for each of the six degrees of freedom j (surge, sway, heave in
m/m; roll, pitch, yaw in rad/m), a complex transfer function H_j(omega, beta) of the wave
frequency omega and of the wave heading beta relative to the vessel,
H_j = |H_j| e^{i eps_j}, where eps_j is the phase **lead** of the response over the wave
elevation at the vessel reference point.

The waves of :mod:`vivjax._physics.waves` and :mod:`vivjax._physics.irregular_waves` give the
elevation of component k as eta_k = a_k cos(psi_k), with

    psi_k = k_k (x cos beta_k + y sin beta_k) - omega_k t + phi_k.

At the vessel reference point x_ref the elevation is a_k cos(psi0_k), psi0_k = psi_k(x_ref, t),
that is a_k cos(omega_k t - k_k . x_ref - phi_k), and a response leading it by eps_j is

    xi_j = sum_k Re[H_j a_k e^{-i psi0_k}] = sum_k a_k (Re H_j cos psi0_k + Im H_j sin psi0_k),

that is, sum_k |H_j| a_k cos(omega_k t - k_k . x_ref - phi_k + eps_j). The RAO of each
component is interpolated bilinearly, as a complex number (real and imaginary parts), in
omega (held at the end values outside the table) and in the relative heading
beta_k - heading (periodic over 2 pi). A phase *lag* phi_lag (as OrcaFlex gives it) is a
lead eps = -phi_lag.

The hang-off point sits at the lever arm r (vessel axes) from the reference point. With the
small-angle rotation R = I + skew(theta) of linear seakeeping (first order in the motions,
consistent with the superposition of linear components), its displacement in vessel axes
is xi_t + theta x r, with xi_t = (surge, sway, heave) and theta = (roll, pitch, yaw) about
the vessel's x, y and z axes (right-handed, z up). In global axes

    d(t) = f(t) [offset + R_z(heading) (xi_t + theta x r)],

with R_z the vessel heading's rotation about z and f the smooth start-up ramp of
:func:`vivjax._physics.current.ramp_factor` (which also brings the mean offset in).
"""

from __future__ import annotations

import csv
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from vivjax._physics.current import ramp_factor
from vivjax._physics.irregular_waves import IrregularWaves
from vivjax._physics.motion import AbstractMotion
from vivjax._physics.waves import AbstractRegularWaves, AbstractWaves, NoWaves, wavenumber

__all__ = ["DOFS", "VesselMotion", "VesselRAOs", "load_raos", "wave_components"]

#: the six degrees of freedom, in the order of the RAO tables' last axis
DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def _f(x) -> Array:
    return jnp.asarray(x, dtype=jnp.result_type(float))


class VesselRAOs(eqx.Module):
    """Displacement RAOs on a grid: ``omega`` (F,) rad/s strictly increasing, ``heading``
    (H,) rad in [0, 2 pi) strictly increasing (the wave heading relative to the vessel),
    ``amplitude`` (F, H, 6) (m/m for surge, sway, heave; rad/m for roll, pitch, yaw) and
    ``phase`` (F, H, 6) rad, the lead over the wave elevation at the reference point."""

    omega: Float[Array, " freqs"] = eqx.field(converter=_f)
    heading: Float[Array, " headings"] = eqx.field(converter=_f)
    amplitude: Float[Array, "freqs headings 6"] = eqx.field(converter=_f)
    phase: Float[Array, "freqs headings 6"] = eqx.field(converter=_f)

    def __call__(self, omega, heading) -> tuple[Array, Array]:
        """Real and imaginary parts of the RAOs at ``omega`` and relative ``heading`` (rad),
        arrays of one shape (...); each result (..., 6). Bilinear in omega (held at the end
        values outside the table) and in heading (periodic over 2 pi)."""
        omega, heading = jnp.broadcast_arrays(_f(omega), _f(heading))
        i0, i1, s = _bracket(omega, self.omega)
        j0, j1, u = _periodic_bracket(heading, self.heading)
        # real and imaginary parts side by side, (F, H, 12)
        table = jnp.concatenate(
            [self.amplitude * jnp.cos(self.phase), self.amplitude * jnp.sin(self.phase)], -1
        )
        s, u = s[..., None], u[..., None]
        h = (1.0 - s) * ((1.0 - u) * table[i0, j0] + u * table[i0, j1]) + s * (
            (1.0 - u) * table[i1, j0] + u * table[i1, j1]
        )
        return h[..., :6], h[..., 6:]


def _bracket(x, xp):
    """Indices i, i + 1 of the interval of xp (increasing) holding x, clamped to the ends,
    and the weight of i + 1."""
    n = xp.shape[0]
    if n == 1:
        zero = jnp.zeros(x.shape, dtype=jnp.int32)
        return zero, zero, jnp.zeros_like(x)
    xc = jnp.clip(x, xp[0], xp[-1])
    i = jnp.clip(jnp.searchsorted(xp, xc, side="right") - 1, 0, n - 2)
    return i, i + 1, (xc - xp[i]) / (xp[i + 1] - xp[i])


def _periodic_bracket(x, xp):
    """As :func:`_bracket` for an angle x on the circle, xp (increasing) in [0, 2 pi)."""
    n = xp.shape[0]
    two_pi = 2.0 * jnp.pi
    ext = jnp.concatenate([xp[-1:] - two_pi, xp, xp[:1] + two_pi])
    b = jnp.mod(x, two_pi)
    j = jnp.clip(jnp.searchsorted(ext, b, side="right") - 1, 0, n)
    return (j - 1) % n, j % n, (b - ext[j]) / (ext[j + 1] - ext[j])


def wave_components(waves: AbstractWaves) -> tuple[Array, Array, Array, Array, Array]:
    """The linear components of a sea as (omega, wavenumber, amplitude, direction, phase),
    each (N,), with eta = sum a cos(k (x cos b + y sin b) - omega t + phase). A regular
    Stokes wave gives its first-order component (the RAOs are linear)."""
    if isinstance(waves, IrregularWaves):
        c = waves.components()
        return c.omega, c.wavenumber, c.amplitude, c.direction, c.phase
    if isinstance(waves, AbstractRegularWaves):
        omega = 2.0 * jnp.pi / waves.period
        k = wavenumber(omega, waves.depth, waves.gravity)
        omega, k, amp, heading, phase = (
            jnp.reshape(v, (1,)) for v in (omega, k, 0.5 * waves.height, waves.heading, waves.phase)
        )
        return omega, k, amp, heading, phase
    if isinstance(waves, NoWaves):
        z = jnp.zeros(0, dtype=jnp.result_type(float))
        return z, z, z, z, z
    raise TypeError(f"vessel motion: waves of type {type(waves).__name__} are not supported")


class VesselMotion(AbstractMotion):
    """The displacement of a hang-off point on a vessel moving by its RAOs in a sea (module
    docstring).

    Fields: ``raos`` (:class:`VesselRAOs`), ``waves`` (the sea), ``reference`` (3,) m the
    global position of the vessel reference point in its mean position (its horizontal
    position sets the wave phase), ``heading`` rad (the vessel's x axis, from +x towards
    +y), ``hang_off`` (3,) m the hang-off point from the reference point in vessel axes,
    ``offset`` (3,) m the mean offset in global axes, ``ramp`` s.
    """

    raos: VesselRAOs
    waves: AbstractWaves
    reference: Float[Array, 3] = eqx.field(converter=_f)
    heading: Float[Array, ""] = eqx.field(converter=_f)
    hang_off: Float[Array, 3] = eqx.field(converter=_f)
    offset: Float[Array, 3] = eqx.field(converter=_f)
    ramp: Float[Array, ""] = eqx.field(default=0.0, converter=_f)

    def vessel_motions(self, t) -> Array:
        """The six motions (surge, sway, heave m; roll, pitch, yaw rad) at time t, (6,)."""
        omega, k, a, direction, phase = wave_components(self.waves)
        t = _f(t)
        x0 = self.reference
        psi0 = k * (x0[0] * jnp.cos(direction) + x0[1] * jnp.sin(direction)) - omega * t + phase
        re, im = self.raos(omega, direction - self.heading)  # (N, 6)
        return jnp.sum(
            a[:, None] * (re * jnp.cos(psi0)[:, None] + im * jnp.sin(psi0)[:, None]), axis=0
        )

    def displacement(self, t) -> Array:
        m = self.vessel_motions(t)
        local = m[:3] + jnp.cross(m[3:], self.hang_off)
        c, s = jnp.cos(self.heading), jnp.sin(self.heading)
        rz = jnp.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=local.dtype)
        return ramp_factor(_f(t), self.ramp) * (self.offset + rz @ local)


def _column_names(header: list[str], path) -> tuple[str, dict]:
    """The frequency column and, per DOF, (amplitude column, scale to SI, phase column)."""
    name = str(path)
    if not header or header[0] not in ("period_s", "frequency_rad_s"):
        raise ValueError(
            f"{name}: the first column must be period_s or frequency_rad_s, got "
            f"{header[0] if header else 'no header'!r}"
        )
    if len(header) < 2 or header[1] != "heading_deg":
        raise ValueError(f"{name}: the second column must be heading_deg")
    cols = {}
    for dof in DOFS:
        if dof in DOFS[:3]:
            amp = [(f"{dof}_amp", 1.0)]
        else:
            amp = [(f"{dof}_amp_deg", np.pi / 180.0), (f"{dof}_amp_rad", 1.0)]
        found = [(c, s) for c, s in amp if c in header]
        if len(found) != 1:
            allowed = " or ".join(c for c, _ in amp)
            raise ValueError(f"{name}: needs exactly one column {allowed}")
        if f"{dof}_phase_deg" not in header:
            raise ValueError(f"{name}: needs the column {dof}_phase_deg")
        cols[dof] = (*found[0], f"{dof}_phase_deg")
    expected = 2 + 2 * len(DOFS)
    if len(header) != expected or len(set(header)) != len(header):
        raise ValueError(
            f"{name}: the header must have {expected} distinct columns (frequency, "
            f"heading_deg, then amplitude and phase of each of {', '.join(DOFS)}), got "
            f"{len(header)}"
        )
    return header[0], cols


def load_raos(path) -> VesselRAOs:
    """Displacement RAOs from a CSV file (format in docs/vessel.md).

    Header: ``period_s`` or ``frequency_rad_s``, ``heading_deg``, then for each of surge,
    sway, heave ``<dof>_amp`` (m/m) and ``<dof>_phase_deg``, and for each of roll, pitch, yaw
    ``<dof>_amp_deg`` (deg/m) or ``<dof>_amp_rad`` (rad/m) and ``<dof>_phase_deg``; the
    phase is the lead over the wave elevation at the vessel reference point. Rows give every
    (frequency, heading) pair of a grid once, in any order; lines starting with ``#`` are
    comments.

    **Raises:** ``ValueError`` (one line naming the file): not found, another header, a
    row that is no numbers, non-finite values, a period or frequency <= 0, an amplitude < 0,
    a grid with a missing or repeated pair.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: file not found")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (UnicodeDecodeError, OSError):
        raise ValueError(f"{path}: not a CSV text file (UTF-8)") from None
    lines = [(i + 1, line) for i, line in enumerate(text.splitlines()) if line.strip()]
    lines = [(i, line) for i, line in lines if not line.lstrip().startswith("#")]
    rows = [
        (i, row)
        for i, row in zip(
            [i for i, _ in lines], csv.reader([line for _, line in lines]), strict=True
        )
    ]
    if not rows:
        raise ValueError(f"{path}: empty")
    header = [h.strip() for h in rows[0][1]]
    first, cols = _column_names(header, path)
    values = []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise ValueError(f"{path}: line {line} has {len(row)} cells, the header {len(header)}")
        try:
            values.append([float(x) for x in row])
        except ValueError:
            raise ValueError(f"{path}: line {line}: {row!r} is not a row of numbers") from None
    data = np.asarray(values, dtype=float).reshape(-1, len(header))
    if data.shape[0] == 0:
        raise ValueError(f"{path}: no data rows")
    if not np.all(np.isfinite(data)):
        raise ValueError(f"{path}: every value must be a finite number")
    if np.any(data[:, 0] <= 0):
        raise ValueError(f"{path}: {first} must be > 0")
    omega_rows = 2.0 * np.pi / data[:, 0] if first == "period_s" else data[:, 0]
    heading_rows = np.mod(np.deg2rad(data[:, 1]), 2.0 * np.pi)
    omegas = np.unique(omega_rows)
    headings = np.unique(np.round(heading_rows, 12))
    amp = np.full((omegas.size, headings.size, 6), np.nan)
    phase = np.full_like(amp, np.nan)
    index = {h: j for j, h in enumerate(headings)}
    for r, (w, b) in enumerate(zip(omega_rows, np.round(heading_rows, 12), strict=True)):
        i, j = int(np.searchsorted(omegas, w)), index[b]
        if not np.isnan(amp[i, j, 0]):
            raise ValueError(
                f"{path}: {first} = {data[r, 0]:g}, heading_deg = {data[r, 1]:g} is given twice"
            )
        for d, dof in enumerate(DOFS):
            a_col, scale, p_col = cols[dof]
            amp[i, j, d] = data[r, header.index(a_col)] * scale
            phase[i, j, d] = np.deg2rad(data[r, header.index(p_col)])
    if np.any(amp < 0):
        raise ValueError(f"{path}: the amplitudes must be >= 0")
    if np.any(np.isnan(amp)):
        raise ValueError(
            f"{path}: the rows must give every pair of the {omegas.size} frequencies and "
            f"{headings.size} headings (a full grid)"
        )
    return VesselRAOs(omega=_f(omegas), heading=_f(headings), amplitude=_f(amp), phase=_f(phase))
