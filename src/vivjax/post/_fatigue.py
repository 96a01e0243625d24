"""Fatigue from stress histories: rainflow counting, DNV-RP-C203 S-N curves, Miner's sum, lives.

What lives here:

- :data:`SN_CURVES` and :func:`sn_curve`: S-N curves of DNV-RP-C203 (DNV GL, April 2016
  edition), in air (Table 2-1), in seawater with cathodic protection (Table 2-2) and for
  free corrosion (Table 2-4); :class:`SNCurve` gives cycles to failure, with the thickness
  correction;
- :func:`rainflow_cycles`: ASTM E1049-85 rainflow counting with the ``rainflow`` package;
- :func:`miner_damage`, :func:`history_damage`, :func:`damage_per_year`,
  :func:`fatigue_life`, :func:`section_life`: Palmgren-Miner damage and lives;
- :func:`combined_damage_rate`, :func:`combined_life`: load cases weighted by their
  probabilities of occurrence;
- :func:`fatigue_output` and :data:`FATIGUE_UNITS`: the results as a flat dict of numpy
  arrays, ready to be written to HDF5.

Units: stresses and stress ranges are in Pa everywhere in the API. The S-N parameters are
kept in MPa, as the standard gives them (log a with S in MPa); :meth:`SNCurve.cycles`
converts at its boundary (S_MPa = S_Pa / 1e6). Thicknesses are in m, durations in s, lives
in years of 365.25 days.

This is post-processing on concrete arrays (numpy, not traced). It imports only numpy and
the ``rainflow`` package.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import rainflow

PA_PER_MPA = 1.0e6
SECONDS_PER_YEAR = 365.25 * 24.0 * 3600.0

_SOURCE = "DNVGL-RP-C203, Fatigue design of offshore steel structures, April 2016"

# name: (m1, log a1, log a2, k), m2 = 5. Tables 2-1 (air, slope change at N = 1e7) and
# 2-2 (seawater with cathodic protection, slope change at N = 1e6); k is the thickness
# exponent, the same in both tables (the log a values are checked in the tests against the
# fatigue limits the tables print).
_AIR = {
    "B1": (4.0, 15.117, 17.146, 0.00),
    "B2": (4.0, 14.885, 16.856, 0.00),
    "C": (3.0, 12.592, 16.320, 0.05),
    "C1": (3.0, 12.449, 16.081, 0.10),
    "C2": (3.0, 12.301, 15.835, 0.15),
    "D": (3.0, 12.164, 15.606, 0.20),
    "E": (3.0, 12.010, 15.350, 0.20),
    "F": (3.0, 11.855, 15.091, 0.25),
    "F1": (3.0, 11.699, 14.832, 0.25),
    "F3": (3.0, 11.546, 14.576, 0.25),
    "G": (3.0, 11.398, 14.330, 0.25),
    "W1": (3.0, 11.261, 14.101, 0.25),
    "W2": (3.0, 11.107, 13.845, 0.25),
    "W3": (3.0, 10.970, 13.617, 0.25),
}
_SEAWATER_CP = {
    "B1": (4.0, 14.917, 17.146, 0.00),
    "B2": (4.0, 14.685, 16.856, 0.00),
    "C": (3.0, 12.192, 16.320, 0.05),
    "C1": (3.0, 12.049, 16.081, 0.10),
    "C2": (3.0, 11.901, 15.835, 0.15),
    "D": (3.0, 11.764, 15.606, 0.20),
    "E": (3.0, 11.610, 15.350, 0.20),
    "F": (3.0, 11.455, 15.091, 0.25),
    "F1": (3.0, 11.299, 14.832, 0.25),
    "F3": (3.0, 11.146, 14.576, 0.25),
    "G": (3.0, 10.998, 14.330, 0.25),
    "W1": (3.0, 10.861, 14.101, 0.25),
    "W2": (3.0, 10.707, 13.845, 0.25),
    "W3": (3.0, 10.570, 13.617, 0.25),
}
# Table 2-4, free corrosion: one slope m = 3 for all N; log a and the thickness exponent k
# of that table (larger than in air for C and C1: 0.15 against 0.05 and 0.10).
_FREE_CORROSION = {
    "B1": (12.436, 0.00),
    "B2": (12.262, 0.00),
    "C": (12.115, 0.15),
    "C1": (11.972, 0.15),
    "C2": (11.824, 0.15),
    "D": (11.687, 0.20),
    "E": (11.533, 0.20),
    "F": (11.378, 0.25),
    "F1": (11.222, 0.25),
    "F3": (11.068, 0.25),
    "G": (10.921, 0.25),
    "W1": (10.784, 0.25),
    "W2": (10.630, 0.25),
    "W3": (10.493, 0.25),
}

ENVIRONMENTS = ("air", "seawater_cp", "free_corrosion")


@dataclass(frozen=True)
class SNCurve:
    """A one- or two-slope S-N curve, log N = log a - m log(S_MPa (t / t_ref)^k).

    Slope ``m1``, intercept ``log_a1`` for N <= ``n_switch``; ``m2``, ``log_a2`` above it
    (both None for a one-slope curve). ``k`` is the thickness exponent, applied only for a
    thickness t > ``t_ref`` (m): S -> S (t / t_ref)^k (DNV-RP-C203, 2016, sec. 2.4).
    """

    name: str
    environment: str
    m1: float
    log_a1: float
    m2: float | None = None
    log_a2: float | None = None
    n_switch: float | None = None
    k: float = 0.0
    t_ref: float = 0.025
    source: str = _SOURCE

    @property
    def two_slope(self) -> bool:
        return self.m2 is not None

    @property
    def switch_stress(self) -> float:
        """Stress range (Pa) at the slope change, 10^((log a1 - log N_switch) / m1) MPa."""
        if self.m2 is None:
            return 0.0
        assert self.n_switch is not None, self.name
        return PA_PER_MPA * 10.0 ** ((self.log_a1 - np.log10(self.n_switch)) / self.m1)

    def thickness_factor(self, thickness=None) -> float | np.ndarray:
        """(t / t_ref)^k for t > t_ref, else 1 (no correction below the reference)."""
        if thickness is None:
            return 1.0
        return np.maximum(np.asarray(thickness, dtype=float) / self.t_ref, 1.0) ** self.k

    def cycles(self, stress_range, thickness=None) -> np.ndarray:
        """Cycles to failure N at stress ranges ``stress_range`` (Pa); inf at a zero range."""
        s = np.asarray(stress_range, dtype=float) * self.thickness_factor(thickness)
        s_mpa = s / PA_PER_MPA
        with np.errstate(divide="ignore"):
            log_s = np.log10(s_mpa)
            log_n = self.log_a1 - self.m1 * log_s
            if self.m2 is not None:
                assert self.log_a2 is not None and self.n_switch is not None, self.name
                log_n = np.where(
                    log_n <= np.log10(self.n_switch), log_n, self.log_a2 - self.m2 * log_s
                )
        return np.where(s_mpa > 0, 10.0**log_n, np.inf)


def sn_curve(name: str, environment: str = "air") -> SNCurve:
    """The DNV-RP-C203 (2016) curve ``name`` (B1 .. W3) in ``environment``.

    ``environment``: ``"air"`` (Table 2-1, m1 then m2 = 5 above N = 1e7; m1 = 4 for B1 and
    B2, 3 otherwise), ``"seawater_cp"`` (Table 2-2, seawater with cathodic protection,
    slope change at N = 1e6) or ``"free_corrosion"`` (Table 2-4, m = 3 for all N), each
    with the thickness exponent k of its own table. The values are those of the April 2016
    edition; later editions differ (docs/fatigue.md).
    """
    if environment == "air":
        table, n_switch = _AIR, 1.0e7
    elif environment == "seawater_cp":
        table, n_switch = _SEAWATER_CP, 1.0e6
    elif environment == "free_corrosion":
        if name not in _FREE_CORROSION:
            raise KeyError(f"S-N curve {name!r}: choose one of {sorted(_FREE_CORROSION)}")
        log_a, k = _FREE_CORROSION[name]
        return SNCurve(name, environment, 3.0, log_a, k=k)
    else:
        raise ValueError(f"environment = {environment!r}: choose one of {ENVIRONMENTS}")
    if name not in table:
        raise KeyError(f"S-N curve {name!r}: choose one of {sorted(table)}")
    m1, log_a1, log_a2, k = table[name]
    return SNCurve(name, environment, m1, log_a1, 5.0, log_a2, n_switch, k)


SN_CURVES = {(n, e): sn_curve(n, e) for e in ENVIRONMENTS for n in _AIR}
"""Every curve of the three tables, keyed by (name, environment)."""


def _turning_points(x: np.ndarray) -> np.ndarray:
    """The first and last sample and every reversal of ``x`` (repeated values merged)."""
    x = x[np.concatenate([[True], np.diff(x) != 0])] if x.size else x
    if x.size < 3:
        return x
    d = np.diff(x)
    turn = np.sign(d[1:]) != np.sign(d[:-1])
    return x[np.concatenate([[True], turn, [True]])]


def rainflow_cycles(history) -> tuple[np.ndarray, np.ndarray]:
    """Ranges (units of ``history``) and counts (0.5 or 1) of its rainflow cycles.

    Counting of ASTM E1049-85 (2017) sec. 5.4.4 by ``rainflow.extract_cycles``; the
    reversals are picked out with numpy first, which leaves the count unchanged and makes
    long histories faster. Half cycles are the residue.
    """
    x = _turning_points(np.asarray(history, dtype=float).ravel())
    if x.size < 2:
        return np.zeros(0), np.zeros(0)
    cyc = np.array([(rng, count) for rng, _, count, _, _ in rainflow.extract_cycles(x)])
    if cyc.size == 0:
        return np.zeros(0), np.zeros(0)
    return cyc[:, 0], cyc[:, 1]


def miner_damage(ranges, counts, curve: SNCurve, thickness=None) -> float:
    """Palmgren-Miner sum D = sum_i n_i / N(S_i), ranges in Pa."""
    ranges = np.asarray(ranges, dtype=float)
    if ranges.size == 0:
        return 0.0
    return float(np.sum(np.asarray(counts, dtype=float) / curve.cycles(ranges, thickness)))


def history_damage(stress, curve: SNCurve, thickness=None, time_axis: int = 0) -> np.ndarray:
    """Miner damage of each stress history (Pa) in ``stress``, counted along ``time_axis``.

    Returns an array of the other axes' shape (e.g. (n_joints, n_points) for stress of shape
    (nt, n_joints, n_points)). A Python loop over the histories; ``thickness`` a scalar.
    """
    s = np.moveaxis(np.asarray(stress, dtype=float), time_axis, -1)
    flat = s.reshape(-1, s.shape[-1])
    out = np.empty(flat.shape[0])
    for i, h in enumerate(flat):
        out[i] = miner_damage(*rainflow_cycles(h), curve, thickness)
    return out.reshape(s.shape[:-1])


def damage_per_year(damage, duration) -> np.ndarray:
    """Damage rate (1/year) of a damage accumulated over a simulated ``duration`` (s)."""
    if duration <= 0:
        raise ValueError(f"damage_per_year: duration = {duration} s, need > 0")
    return np.asarray(damage, dtype=float) * (SECONDS_PER_YEAR / duration)


def fatigue_life(damage_rate, dff: float = 1.0) -> np.ndarray:
    """Fatigue life (years) = 1 / (damage per year x DFF); inf where the rate is zero."""
    rate = np.asarray(damage_rate, dtype=float) * dff
    with np.errstate(divide="ignore"):
        return np.where(rate > 0, 1.0 / rate, np.inf)


def section_life(damage_rate, dff: float = 1.0, point_axis: int = -1) -> np.ndarray:
    """Life (years) of each section: the minimum over the points around it (``point_axis``)."""
    return fatigue_life(np.max(np.asarray(damage_rate, dtype=float), axis=point_axis), dff)


def combined_damage_rate(cases) -> np.ndarray:
    """sum_c P_c D_c for ``cases`` = [(damage_rate_per_point, probability), ...].

    Each rate is the damage per year while that load case acts; the probabilities of
    occurrence must lie in [0, 1] and add up to at most 1 (the rest of the time does no
    damage).
    """
    cases = list(cases)
    if not cases:
        raise ValueError("combined_damage_rate: no load cases")
    probs = np.array([float(p) for _, p in cases])
    if np.any(probs < 0) or np.any(probs > 1) or probs.sum() > 1.0 + 1e-9:
        raise ValueError(f"probabilities {probs.tolist()}: need each in [0, 1], sum <= 1")
    total = sum(p * np.asarray(d, dtype=float) for (d, _), p in zip(cases, probs, strict=True))
    return np.asarray(total, dtype=float)


def combined_life(cases, dff: float = 1.0) -> np.ndarray:
    """Fatigue life (years) per point of load cases [(damage_rate_per_point, probability)].

    L = 1 / (DFF sum_c P_c D_c); :func:`section_life` on the weighted rate gives the life
    along the riser.
    """
    return fatigue_life(combined_damage_rate(cases), dff)


FATIGUE_UNITS = {
    "arc_length": "m",
    "theta": "rad",
    "damage_per_year": "1/year",
    "life_per_point": "year",
    "life": "year",
    "critical_theta": "rad",
    "dff": "1",
    "scf": "1",
    "thickness": "m",
    "sn_m1": "1",
    "sn_log_a1": "log10(MPa^m1)",
    "sn_m2": "1",
    "sn_log_a2": "log10(MPa^m2)",
    "sn_n_switch": "cycles",
    "sn_k": "1",
    "sn_t_ref": "m",
}
"""Units of the arrays of :func:`fatigue_output` (string attributes for an HDF5 writer)."""


def fatigue_output(
    arc_length,
    theta,
    damage_rate,
    curve: SNCurve,
    dff: float = 1.0,
    scf: float = 1.0,
    thickness=None,
) -> dict:
    """Fatigue results as a flat dict of numpy arrays (units in :data:`FATIGUE_UNITS`).

    ``damage_rate`` (n_sections, n_points) in 1/year at arc lengths (n_sections,) and
    angles (n_points,). Keys: ``arc_length``, ``theta``, ``damage_per_year``,
    ``life_per_point`` and ``life`` (minimum over the points, both with the DFF),
    ``critical_theta`` (the point of the minimum), the scalars ``dff``, ``scf``,
    ``thickness`` (NaN when not given; one per section where it changes along the riser)
    and the curve ``sn_*`` (m2, log a2 and the switch NaN for a one-slope curve), and
    ``sn_curve`` and ``sn_environment`` as numpy bytes.
    """
    rate = np.asarray(damage_rate, dtype=float)
    nan = np.float64(np.nan)

    def num(x):
        return nan if x is None else np.float64(x)

    return {
        "arc_length": np.asarray(arc_length, dtype=float),
        "theta": np.asarray(theta, dtype=float),
        "damage_per_year": rate,
        "life_per_point": fatigue_life(rate, dff),
        "life": section_life(rate, dff),
        "critical_theta": np.asarray(theta, dtype=float)[np.argmax(rate, axis=-1)],
        "dff": np.float64(dff),
        "scf": np.float64(scf),
        "thickness": nan if thickness is None else np.asarray(thickness, dtype=float),
        "sn_m1": np.float64(curve.m1),
        "sn_log_a1": np.float64(curve.log_a1),
        "sn_m2": num(curve.m2),
        "sn_log_a2": num(curve.log_a2),
        "sn_n_switch": num(curve.n_switch),
        "sn_k": np.float64(curve.k),
        "sn_t_ref": np.float64(curve.t_ref),
        "sn_curve": np.bytes_(curve.name),
        "sn_environment": np.bytes_(curve.environment),
    }
