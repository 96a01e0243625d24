"""Hot spots of ``vivjax post``: the joints, their loads, the stresses around each section
and the damage rates of its points.

The hot spots are the joints of the model: the interior nodes 1 .. N - 1 where two
segments meet (nodes numbered from the bottom), plus the joint at a clamped end. The
stresses are those at the segment ends that meet there: the biaxial bending moment of the
joint (:func:`vivjax.post._stresses.joint_bending` from the node positions, with the model's
EI), the wall tension as the mean of the two segments' wall tensions (the end segment's at
a clamped end), the internal pressure at the joint's arc length (linear between the two
ends, as in the model) and the hydrostatic pressure rho_w g max(-z, 0) at the node.
:func:`case_stresses` evaluates :func:`vivjax.post._stresses.pipe_stresses` at ``n_points``
angles around each hot spot on the wall thinned by the corrosion allowance, and the damage
per year of each point by rainflow counting + Miner
(:func:`vivjax.post._fatigue.history_damage`) and/or Dirlik's spectral estimate
(:func:`vivjax.post._spectral.dirlik_damage_rate_sn`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING

import jax
import numpy as np

from vivjax._io.schema import ConfigError
from vivjax.post._load_cases import CaseWindow

if TYPE_CHECKING:
    from vivjax._model import Model
    from vivjax.post._fatigue import SNCurve

#: the largest number of stress samples (time x hot spots x points) computed at once
_BLOCK_SAMPLES = 4_000_000


def hot_spot_bending(
    model: Model, r: np.ndarray, r_static: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Moments (nt, J, 2) on the section frames, their arc lengths (J,) and the segment
    pair (J, 2) of each joint: interior nodes plus the joint at a clamped end. A clamped
    end is a ghost segment of zero length along the clamp direction, which gives the
    model's clamp joint (length s_0 / 2, stiffness 2 EI / s_0). The section frames are
    fixed to the wall: those of the shape ``r_static`` (N + 1, 3) carried along with each
    joint's tangent (:func:`vivjax.post._stresses.joint_bending` with ``static``)."""
    from vivjax.post._stresses import joint_bending

    sec, bnd = model.section, model.boundary
    s = np.asarray(sec.length, dtype=float)
    ei = np.asarray(sec.bending_stiffness, dtype=float)
    n = s.size
    nodes = np.asarray(model.arc_length, dtype=float)
    pos, ref, lengths, stiff = [r], [r_static], [s], [ei]
    arc = list(nodes[1:-1])
    pairs = [(j - 1, j) for j in range(1, n)]
    if bnd.bottom_clamped:
        d = np.asarray(bnd.bottom_clamp_direction, dtype=float)
        pos.insert(0, r[:, :1] - d * s[0])
        ref.insert(0, r_static[:1] - d * s[0])
        lengths.insert(0, np.zeros(1))
        stiff.insert(0, ei[:1])
        arc.insert(0, nodes[0])
        pairs.insert(0, (0, 0))
    if bnd.top_clamped:
        d = np.asarray(bnd.top_clamp_direction, dtype=float)
        pos.append(r[:, -1:] - d * s[-1])
        ref.append(r_static[-1:] - d * s[-1])
        lengths.append(np.zeros(1))
        stiff.append(ei[-1:])
        arc.append(nodes[-1])
        pairs.append((n - 1, n - 1))
    jb = joint_bending(
        np.concatenate(pos, axis=1),
        np.concatenate(lengths),
        np.concatenate(stiff),
        static=np.concatenate(ref, axis=0),
    )
    return np.asarray(jb.moment), np.asarray(arc, dtype=float), np.asarray(pairs, dtype=int)


def reference_shape(case: CaseWindow) -> np.ndarray:
    """The static shape of the result file, or the mean position over the window where
    the file holds none (nodes, 3): the reference of displacements and section frames."""
    if case.static_position is not None:
        return case.static_position
    return case.data["position"].mean(axis=0)


def hot_spot_loads(
    case: CaseWindow, pairs: np.ndarray, arc: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Wall tension (nt, J), internal (J,) and external (nt, J) pressure at the joints."""
    model = case.model
    tw = case.data["wall_tension"]
    tw_j = 0.5 * (tw[:, pairs[:, 0]] + tw[:, pairs[:, 1]])
    fl = model.fluid
    length = float(np.asarray(model.arc_length)[-1])
    p_b, p_t = float(fl.pressure_bottom), float(fl.pressure_top)
    p_i = p_b + (p_t - p_b) * arc / length
    nodes = np.asarray(model.arc_length, dtype=float)
    node_of = np.array([int(np.argmin(np.abs(nodes - a))) for a in arc])
    env = model.environment
    z = case.data["position"][:, node_of, 2]
    p_o = float(env.water_density) * float(env.gravity) * np.maximum(-z, 0.0)
    return tw_j, p_i, p_o


def _nperseg(nt: int) -> int:
    """Welch segment: the largest power of two <= nt / 2 (at least 8, at most nt)."""
    return min(nt, max(8, 2 ** int(math.floor(math.log2(max(nt // 2, 1))))))


@partial(jax.jit, static_argnames=("nperseg", "curve", "thickness"))
def _spectral_rates(sigma, dt, nperseg: int, curve, thickness: float):
    """Damage per second of each history (time on axis 0): Dirlik with the S-N curve,
    the narrow-band (Rayleigh) estimate with its first slope (used where Dirlik's
    parameters are not finite: a pure tone), and m0."""
    from vivjax.post import _spectral as spectral

    f, g = spectral.psd_welch(sigma, dt, nperseg)
    mom = spectral.spectral_moments(f, g)
    dirlik = spectral.dirlik_damage_rate_sn(mom, curve, thickness)
    log_a = curve.log_a1 - curve.m1 * math.log10(float(curve.thickness_factor(thickness)))
    narrow = spectral.narrow_band_damage_rate(mom, curve.m1, log_a)
    return dirlik, narrow, mom.m0


@dataclass
class StressSettings:
    n_points: int
    scf: float
    corrosion_allowance: float
    curve: SNCurve | None  # None: no fatigue
    thickness: float | None
    method: str


def case_stresses(case: CaseWindow, st: StressSettings) -> dict:
    """Per-time stresses at the hot spots (reduced around the section) and damage rates."""
    from vivjax.post import _fatigue as fat
    from vivjax.post._stresses import joint_pipe_walls, pipe_section, pipe_stresses

    moment, arc, pairs = hot_spot_bending(case.model, case.data["position"], reference_shape(case))
    expect = case.arc["joints"]
    if expect.shape != arc.shape or not np.allclose(expect, arc, atol=1e-9 * arc.max()):
        raise ConfigError(f"{case.path}: its joints do not match the model's joints")
    # the pipe wall of each joint (not a buoyancy module's diameter); joints of one wall
    # are computed together
    od_j, id_j = joint_pipe_walls(case.model.section, pairs)
    walls = sorted(set(zip(od_j.tolist(), id_j.tolist(), strict=True)))
    groups = []
    for od, idm in walls:
        wall = 0.5 * (od - idm)
        try:
            section = pipe_section(od, wall, st.corrosion_allowance)
        except ValueError:
            raise ConfigError(
                f"fatigue.corrosion_allowance = {st.corrosion_allowance:g} m: "
                f"leaves no wall (wall thickness {wall:g} m)"
            ) from None
        thickness = st.thickness if st.thickness is not None else wall
        index = np.flatnonzero((od_j == od) & (id_j == idm))
        groups.append((section, float(thickness), index))
    tw, p_i, p_o = hot_spot_loads(case, pairs, arc)
    nt, nj = tw.shape
    n = st.n_points
    thickness_j = np.empty(nj)
    duration = float(case.time[-1] - case.time[0])
    dt = duration / (nt - 1)
    want_rf = st.curve is not None and st.method in ("rainflow", "both")
    want_dk = st.curve is not None and st.method in ("dirlik", "both")
    if want_dk:
        steps = np.diff(case.time)
        if not np.allclose(steps, dt, rtol=1e-6):
            raise ConfigError(
                f"{case.path}: the outputs are not equally spaced in the "
                "window; method = 'dirlik' needs a constant output interval"
            )
        if nt < 16:
            raise ConfigError(
                f"{case.path}: {nt} samples in the window; method = 'dirlik' needs at least 16"
            )
    out = {k: np.empty((nt, nj)) for k in ("von_mises", "longitudinal", "hoop")}
    rf = np.zeros((nj, n)) if want_rf else None
    dk = np.zeros((nj, n)) if want_dk else None
    fallback = 0
    block = max(1, _BLOCK_SAMPLES // (nt * n))
    blocks = [
        (section, thickness, index[b0 : b0 + block])
        for section, thickness, index in groups
        for b0 in range(0, index.size, block)
    ]
    for section, thickness, b in blocks:
        thickness_j[b] = thickness
        surfaces = ("outer", "inner") if section.inner_radius > 0 else ("outer",)
        res = pipe_stresses(
            tw[:, b], moment[:, b], section, p_i[b], p_o[:, b], n_points=n, scf=st.scf, time_axis=0
        )
        vm = np.max([np.asarray(res[f"von_mises_{s}"]) for s in surfaces], axis=0)
        out["von_mises"][:, b] = vm.max(axis=-1)
        sl = np.asarray(res["axial"])[..., None] + np.asarray(res["bending_outer"])
        out["longitudinal"][:, b] = sl.max(axis=-1)
        out["hoop"][:, b] = np.asarray(res[f"hoop_{surfaces[-1]}"])[..., 0]
        sigma = np.asarray(res["fatigue_outer"])  # (nt, Jb, n)
        if rf is not None and st.curve is not None:  # want_rf
            rf[b] = fat.damage_per_year(fat.history_damage(sigma, st.curve, thickness), duration)
        if dk is not None:  # want_dk
            rate, nb, m0 = _spectral_rates(sigma, dt, _nperseg(nt), st.curve, float(thickness))
            rate, nb, m0 = np.asarray(rate), np.asarray(nb), np.asarray(m0)
            bad = (m0 > 0) & ~np.isfinite(rate)  # Dirlik degenerates for a pure tone
            fallback += int(bad.sum())
            rate = np.where(m0 > 0, np.where(bad, nb, rate), 0.0)
            dk[b] = rate * fat.SECONDS_PER_YEAR
    uniform = np.ptp(thickness_j) == 0.0
    return dict(
        arc=arc,
        thickness=float(thickness_j[0]) if uniform else thickness_j,
        rainflow=rf,
        dirlik=dk,
        dirlik_fallback=fallback,
        **out,
    )
