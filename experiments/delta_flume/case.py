"""The Delta-flume tension riser and its blind-trial cases as a vivjax model.

Chaplin, Bearman, Huera-Huarte and Pattenden (J. Fluids Struct. 21 (2005) 3-24): 13.12 m
between universal joints, D = 28 mm, EI = 29.9 N m^2, 1.847 kg/m with its internal water
(mass ratio 3.0), in fresh water, a top spring in series; the lower 5.94 m in a uniform
current U, the rest in still water. The case values (speeds, mean top tensions, measured
dominant modes and amplitudes, still-water frequencies) and the properties are those of
docs/references.md#delta-flume-riser. Used by compare.py and tests/test_delta_flume.py.
"""

import numpy as np
from scipy.optimize import brentq

import vivjax

# the riser
LENGTH = 13.12  # m, between the joints
D = 0.028  # m
EI = 29.9  # N m^2
MASS = 1.847  # kg/m, with the internal water
EA = 5.88e6  # N
TOP_SPRING = 11.4e3  # N/m, in series with the riser at the top
LATERAL_SUPPORT = 1.0e6  # N/m: the top joint held laterally (45 N of drag: 45 micrometres)
CURRENT_LENGTH = 5.94  # m, from the lower joint
DAMPING_RATIO = 0.0033  # structural, of critical
CD, CA = 1.2, 1.0
DEPTH = 14.0  # m of water; the lower joint 0.1 m above the bed
Z_BOTTOM = -13.9
SEGMENTS = 64

# the blind-trial cases: speed (m/s), mean top tension (N), dominant cross-flow mode,
# largest cross-flow displacement amplitude over D
CASES = [
    (0.16, 405.0, 2, 0.757),
    (0.21, 407.0, 3, 0.579),
    (0.31, 457.0, 4, 0.779),
    (0.40, 506.0, 5, 0.674),
    (0.54, 598.0, 6, 0.843),
    (0.60, 670.0, 6, 0.709),
    (0.70, 743.0, 7, 0.777),
    (0.85, 923.0, 7, 0.907),
    (0.95, 1002.0, 7, 1.074),
]
# still-water natural frequencies (Hz) of modes 1-7 at five top tensions (N)
STILL_WATER = {
    389.0: [0.405, 0.873, 1.326, 1.804, 2.278, 2.797, 3.389],
    813.0: [0.633, 1.329, 1.954, 2.625, 3.312, 4.028, 4.753],
    1185.0: [0.782, 1.423, 2.394, 3.203, 4.024, 4.875, 5.704],
    1546.0: [0.899, 1.815, 2.741, 3.614, 4.561, 5.525, 6.439],
    1925.0: [1.037, 2.046, 3.084, 4.099, 5.127, 6.222, 7.298],
}


def config_text(pretension: float, speed: float) -> str:
    """The riser from its lower joint (pinned) to a free top node LENGTH above it, held
    laterally by stiff springs and axially by the top spring, whose anchor is
    ``pretension / TOP_SPRING`` above the top node; unstretched length LENGTH / (1 + T/EA)
    for T = ``pretension``. The current U below the top of the towed zone, still water
    above (a 2 cm linear step between them)."""
    unstretched = LENGTH / (1.0 + pretension / EA)
    z_top = Z_BOTTOM + LENGTH
    step = -Z_BOTTOM - CURRENT_LENGTH  # depth of the top of the current zone
    current = (
        f'profile = "table"\ndepths = [0.0, {step - 0.01!r}, {step + 0.01!r}, {DEPTH!r}]\n'
        f"speeds = [0.0, 0.0, {speed!r}, {speed!r}]"
        if speed > 0
        else 'profile = "none"'
    )
    return f"""
description = "Delta-flume tension riser, U = {speed} m/s"
[environment]
water_depth = {DEPTH}
water_density = 1000.0
[environment.current]
{current}
[riser]
length = {unstretched!r}
segments = {SEGMENTS}
outer_diameter = {D}
mass_per_length = {MASS}
axial_stiffness = {EA!r}
bending_stiffness = {EI}
[riser.bottom]
position = [0.0, 0.0, {Z_BOTTOM}]
[riser.top]
position = [0.0, 0.0, {z_top!r}]
condition = "free"
[[riser.supports]]
node = "top"
stiffness = [{LATERAL_SUPPORT!r}, {LATERAL_SUPPORT!r}, {TOP_SPRING!r}]
anchor = [0.0, 0.0, {z_top + pretension / TOP_SPRING!r}]
[hydrodynamics]
drag_normal = {CD}
added_mass_normal = {CA}
"""


def static_state(speed: float, top_tension: float):
    """Model and equilibrium whose effective tension in the top segment is top_tension:
    the top spring's pretension solved for it (brentq)."""

    def build(pretension):
        config = vivjax.parse_config(config_text(pretension, speed))
        model, _ = vivjax.build_model(config)
        static = vivjax.solve_statics(model, vivjax.initial_positions(config), tolerance=1e-10)
        tension = vivjax.static_results(model, static.position)["effective_tension"]
        return model, static, float(np.asarray(tension)[-1])

    def miss(pretension):
        return build(pretension)[2] - top_tension

    pretension = brentq(miss, 0.5 * top_tension, 1.5 * top_tension, xtol=1e-6)
    return build(pretension)


def sine_mode_number(shape_y: np.ndarray, s: np.ndarray) -> int:
    """The pinned-pinned sine sin(n pi s / L) with the largest projection of a shape."""
    n = np.arange(1, 31)
    basis = np.sin(np.outer(n, np.pi * s / s[-1]))
    return int(n[np.argmax(np.abs(basis @ shape_y))])


def transverse_frequencies(speed: float, top_tension: float, count: int = 30) -> dict:
    """{n: frequency (Hz)} of the lowest transverse mode of each sine number n."""
    model, static, _ = static_state(speed, top_tension)
    modes = vivjax.solve_modes(model, static.position, count=count)
    r = np.asarray(static.position)
    s = np.linalg.norm(r - r[0], axis=1)
    found = {}
    for f, shape in zip(modes.frequency, np.asarray(modes.shape), strict=True):
        transverse = shape[:, :2]
        if np.abs(transverse).max() < np.abs(shape[:, 2]).max():
            continue  # an axial mode
        # the x and y twins of a transverse mode are degenerate: take its own plane
        direction = np.linalg.svd(transverse, full_matrices=False)[2][0]
        found.setdefault(sine_mode_number(transverse @ direction, s), float(f))
    return found


def predict_case(speed: float, top_tension: float) -> dict:
    """``vivjax.predict_viv`` of one case (the built-in synthetic Ce, CA = 1, the measured
    structural damping): the dominant mode's sine number, frequency (Hz), largest A/D
    along the riser, the static top tension (N), the number of candidate modes and the
    largest power ratio of another candidate."""
    model, static, top = static_state(speed, top_tension)
    modes = vivjax.solve_modes(model, static.position, count=60)
    pred = vivjax.predict_viv(
        model, static.position, modes=modes, structural_damping_ratio=DAMPING_RATIO
    )
    k = pred.dominant
    if k is None:
        return dict(mode=0, frequency=np.nan, peak_ad=0.0, top_tension=top)
    r = np.asarray(static.position)
    s = np.linalg.norm(r - r[0], axis=1)
    res = pred.response
    ratio = np.delete(np.asarray(res["power_ratio"]), k)
    return dict(
        mode=sine_mode_number(np.asarray(modes.shape[pred.modes[k]])[:, 1], s),
        frequency=float(res["omega"][k]) / (2 * np.pi),
        peak_ad=float(np.max(res["ad"][k])),
        top_tension=top,
        candidates=len(pred.modes),
        next_power_ratio=float(ratio.max()) if ratio.size else 0.0,
    )
