# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # A batched sweep over the flow speed: response curves against U_r and Re
#
# A response curve, the amplitude of vortex-induced vibration against the flow speed, takes
# tens of runs of one model that differ in one number. The sweep API (`vivjax.sweep`,
# [docs/sweep.md](../docs/sweep.md)) runs them as a batch: a sweep config names a base
# model and the keys to vary, `parse_sweep` (or `load_sweep` for a file) validates it and
# builds the cases, and `run_sweep` integrates the cases in chunks, each chunk one
# compiled, vmapped function that reduces every case's states to responses (RMS and
# largest A/D, dominant frequency, force coefficients, tensions, ...) inside the compiled
# code. The results go to one HDF5 file with the swept values as coordinates. This notebook
#
# 1. sweeps a spring-mounted rigid cylinder with a wake-oscillator lift model over the
#    reduced velocity $U_r = U/(f_n D)$ at several mass ratios, and draws A/D and
#    $f/f_n$ against $U_r$ and the Reynolds number $Re = UD/\nu$;
# 2. sweeps a 3000 m steel catenary riser over the surface speed of its sheared current
#    and draws the RMS cross-flow A/D along its length and the Reynolds numbers its
#    segments see;
# 3. checks the key numbers against closed forms and the Strouhal law, so that a broken
#    result fails the run.
#
# **Size.** `VIVJAX_NOTEBOOK_FAST=1` runs two mass ratios at 21 reduced velocities for
# 150 s and the riser at 5 current speeds for 150 s (the size CI executes); otherwise
# three mass ratios at 41 reduced velocities for 300 s and the riser at 9 speeds for 300 s.
# The saved outputs are those of the full size. Units are SI throughout.

# %%
import math
import os
import tempfile
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)  # the physics needs float64

import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import vivjax  # noqa: E402
import vivjax.sweep  # noqa: E402

FAST = os.environ.get("VIVJAX_NOTEBOOK_FAST", "0") == "1"
MASS_RATIOS = (10.0, 250.0) if FAST else (2.0, 10.0, 250.0)
N_UR = 21 if FAST else 41  # reduced velocities 2 .. 12
CYL_DURATION = 150.0 if FAST else 300.0  # s
CYL_WINDOW = (100.0, 150.0) if FAST else (200.0, 300.0)  # s
N_SPEEDS = 5 if FAST else 9  # riser surface speeds 0.5 .. 2.5 m/s
RISER_DURATION = 150.0 if FAST else 300.0  # s
print(
    f"size: {'fast (VIVJAX_NOTEBOOK_FAST=1)' if FAST else 'full'}: cylinder m* = "
    f"{', '.join(f'{m:g}' for m in MASS_RATIOS)}, {N_UR} reduced velocities, "
    f"{CYL_DURATION:g} s, window {CYL_WINDOW[0]:g}-{CYL_WINDOW[1]:g} s; riser "
    f"{N_SPEEDS} current speeds, {RISER_DURATION:g} s, window "
    f"{RISER_DURATION / 2:g}-{RISER_DURATION:g} s"
)
started = time.perf_counter()
workdir = tempfile.TemporaryDirectory(prefix="vivjax_reynolds_sweep_")
OUT = Path(workdir.name)  # the sweep result files go here

# %% [markdown]
# ## 1. A spring-mounted rigid cylinder
#
# One vertical segment of length L = 1 m and diameter D = 0.1 m, both ends free and held
# by springs at its two nodes, no gravity, in a uniform current U along x. Across the
# flow (y) it is a mass-spring-damper per unit length,
#
# $$ (m + m_a)\,\ddot y + c\,\dot y + k\,y = F_D + F_L ,\qquad
#    m_a = C_M\,\rho\,\pi D^2/4 ,\qquad
#    f_n = \frac{1}{2\pi}\sqrt{\frac{k}{m + m_a}} ,$$
#
# with the mass ratio $m^* = m/(\rho\pi D^2/4)$, $C_M = 1$, the spring k set for
# $f_n = 1$ Hz in still water (added mass included) and the damper c for a structural
# damping ratio $\zeta = 0.003$ in vacuum, $c = 2\zeta\sqrt{k m}$. Half of each spring and
# damper sits at each node; the in-line and axial springs are 100 times stiffer, so the
# cylinder moves across the flow. $F_D$ is the Morison drag on the relative velocity
# ($C_D = 2$), $F_L$ the lift of the wake oscillator of Facchinetti, de Langre and Biolley
# (2004, *J. Fluids Struct.* 19(2), 123-140), acceleration coupling:
#
# $$ \ddot q + \varepsilon\,\Omega_f\,(q^2 - 1)\,\dot q + \Omega_f^2\,q = \frac{A}{D}\,\ddot y,
#    \qquad F_L = \tfrac12\rho D U^2\,\tfrac{C_{L0}}{2}\,q ,\qquad
#    \Omega_f = 2\pi\,St\,\frac{U}{D} ,$$
#
# with that paper's A = 12, $\varepsilon$ = 0.3, $C_{L0}$ = 0.3, St = 0.2; linearised, the
# drag on the relative velocity is their fluid damping $\gamma = C_D/(4\pi St) = 0.8$.
# The wake alone oscillates at the Strouhal frequency $f_s = St\,U/D$, which reaches
# $f_n$ at $U_r = 1/St = 5$.
#
# The sweep varies `environment.current.surface_speed` from 0.2 to 1.2 m/s, i.e.
# $U_r$ = 2 to 12. With $\nu = 10^{-6}$ m2/s that is $Re = U_r f_n D^2/\nu$ = 2e4 to
# 1.2e5, the subcritical range, where St of a smooth cylinder is about 0.2 (R. D. Blevins,
# *Flow-Induced Vibration*, 2nd ed., Van Nostrand Reinhold, 1990).
#
# The sweep config is TOML text: `[sweep]` with the swept key and its range, which
# responses to keep over which window, the chunk size, and the base model inline under
# `[sweep.model]` (the same tables as a model config file, [docs/config.md](../docs/config.md)).
# Velocity Verlet at 5 ms; the responses are taken over a window after the transient.

# %%
D, L = 0.1, 1.0  # m
RHO, NU = 1000.0, 1.0e-6  # kg/m3, m2/s
F_N, ZETA, CM, ST = 1.0, 0.003, 1.0, 0.2  # Hz, -, -, -


def cylinder_springs(mass_ratio):
    """Mass per length (kg/m), cross-flow spring k (N/m per m) and damper c (N s/m per m)."""
    displaced = RHO * math.pi * D**2 / 4.0
    m = mass_ratio * displaced
    k = (2.0 * math.pi * F_N) ** 2 * (m + CM * displaced)
    c = 2.0 * ZETA * math.sqrt(k * m)
    return m, k, c


def cylinder_sweep(mass_ratio):
    """The sweep config text of the cylinder of mass ratio ``mass_ratio``."""
    m, k, c = cylinder_springs(mass_ratio)
    ky, cy, stiff = 0.5 * k * L, 0.5 * c * L, 50.0 * k * L  # per node
    return f"""
[sweep]
combine = "product"

[[sweep.parameters]]
key = "environment.current.surface_speed"
range = {{start = {2.0 * F_N * D}, stop = {12.0 * F_N * D}, num = {N_UR}}}

[sweep.responses]
window = [{CYL_WINDOW[0]}, {CYL_WINDOW[1]}]
keep = ["max_ad_cf", "rms_ad_cf", "dominant_frequency", "normal_current_speed"]

[sweep.execution]
chunk_cases = {N_UR}

[sweep.model.environment]
water_depth = 100.0
water_density = {RHO}
kinematic_viscosity = {NU}
gravity = 0.0

[sweep.model.environment.current]
profile = "uniform"
surface_speed = 0.5
heading_deg = 0.0

[sweep.model.riser]
length = {L}
segments = 1
outer_diameter = {D}
mass_per_length = {m!r}
axial_stiffness = {100.0 * k * L**2!r}
bending_stiffness = 1.0

[sweep.model.riser.bottom]
position = [0.0, 0.0, -2.0]
condition = "free"

[sweep.model.riser.top]
position = [0.0, 0.0, -1.0]
condition = "free"

[[sweep.model.riser.supports]]
node = "bottom"
stiffness = [{stiff!r}, {ky!r}, {stiff!r}]
damping = [0.0, {cy!r}, 0.0]

[[sweep.model.riser.supports]]
node = "top"
stiffness = [{stiff!r}, {ky!r}, {stiff!r}]
damping = [0.0, {cy!r}, 0.0]

[sweep.model.hydrodynamics]
drag_normal = 2.0
added_mass_normal = {CM}
strouhal = {ST}

[sweep.model.hydrodynamics.lift_model]
model = "wake_oscillator"
a = 12.0
epsilon = 0.3
cl0 = 0.3
seed = 0

[sweep.model.simulation]
duration = {CYL_DURATION}
output_interval = 0.05
solver = "verlet"
time_step = 0.005
"""


sweeps = {
    ms: vivjax.sweep.parse_sweep(cylinder_sweep(ms), "toml", OUT, f"m* = {ms:g}")
    for ms in MASS_RATIOS
}
first = sweeps[MASS_RATIOS[0]]
print(
    f"{first.n_cases} cases per mass ratio in {first.n_chunks} chunk(s); swept: "
    f"{first.parameters[0].name} [{first.parameters[0].unit}]"
)
print("case 0:", first.describe(0), "; last case:", first.describe(first.n_cases - 1))

# %% [markdown]
# `run_sweep(sweep, path)` runs the cases here, in this process (`workers=N` would start
# a local Dask cluster of N processes, `scheduler=...` use a running one). Every case
# starts from its own static equilibrium; the file is written as `path.partial` chunk by
# chunk and renamed when complete, so an interrupted sweep resumes with `resume=True`.

# %%
paths = {}
for ms, sweep in sweeps.items():
    paths[ms] = OUT / f"cylinder_m{ms:g}.sweep.h5"
    outcome = vivjax.sweep.run_sweep(sweep, paths[ms], progress=False)
    print(
        f"m* = {ms:g}: {outcome.n_cases} cases, {len(outcome.failed)} failed, "
        f"f_n = {outcome.natural_frequency:.5f} Hz, {outcome.wall:.1f} s wall"
    )

# %% [markdown]
# ### The results file
#
# One dataset per response, its last axis the node (or segment) of the riser, its first
# the swept key, which is also a dataset (a dimension scale); `case_ok` says which cases
# ran, `natural_frequency_cf` is the base case's first cross-flow natural frequency from
# `solve_modes` (Hz), and the root attributes hold the sweep and base config texts.
# `xarray.open_dataset(path, engine="h5netcdf")` opens it with named dimensions; plain
# `h5py` is enough here.

# %%
with h5py.File(paths[MASS_RATIOS[0]], "r") as f:
    for name, ds in f.items():
        if isinstance(ds, h5py.Dataset):
            print(
                f"{name:38s} {str(ds.shape):10s} {ds.attrs.get('units', '')!s:5s} "
                f"{ds.attrs.get('long_name', '')}"
            )


def read_sweep(path):
    with h5py.File(path, "r") as f:
        return {name: ds[()] for name, ds in f.items() if isinstance(ds, h5py.Dataset)}


cyl = {}
for ms in MASS_RATIOS:
    r = read_sweep(paths[ms])
    f_n = float(r["natural_frequency_cf"])
    u = r["environment.current.surface_speed"]
    cyl[ms] = dict(
        u=u,
        f_n=f_n,
        ur=u / (f_n * D),
        re=u * D / NU,
        ad=np.nanmax(r["max_ad_cf"], axis=-1),  # largest over the window and the two nodes
        ad_rms=np.nanmax(r["rms_ad_cf"], axis=-1),
        ratio=r["dominant_frequency"] / f_n,
        u_n=r["normal_current_speed"][:, 0],
        ok=r["case_ok"],
    )

# %%
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.3), layout="constrained")
for i, ms in enumerate(MASS_RATIOS):
    c = cyl[ms]
    ax1.plot(c["ur"], c["ad"], "-o", ms=3, color=f"C{i}", label=f"m* = {ms:g}")
    ax2.plot(c["ur"], c["ratio"], "-o", ms=3, color=f"C{i}", label=f"m* = {ms:g}")
ur_line = np.array([2.0, 12.0])
ax2.plot(ur_line, ST * ur_line, ":", color="0.3", label=f"Strouhal, f = St U / D (St = {ST})")
ax2.axhline(1.0, color="0.6", lw=0.8)
ax1.set(ylabel="largest cross-flow A/D over the window", yscale="log")
ax2.set(ylabel="dominant frequency f / f_n")
to_re = (lambda ur: ur * F_N * D**2 / NU, lambda re: re * NU / (F_N * D**2))
for ax in (ax1, ax2):
    ax.set_xlabel("U_r = U / (f_n D)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    top = ax.secondary_xaxis("top", functions=to_re)
    top.set_xlabel("Re = U D / nu")
fig.suptitle(
    f"spring-mounted cylinder, wake oscillator (A = 12, eps = 0.3, CL0 = 0.3), zeta = {ZETA}"
)
plt.show()


def lock_in(c):
    """U_r range where f is within 5 % of f_n and A/D above 0.2 of its peak (or None)."""
    locked = (np.abs(c["ratio"] - 1.0) < 0.05) & (c["ad"] > 0.2 * np.nanmax(c["ad"]))
    return (c["ur"][locked].min(), c["ur"][locked].max()) if locked.any() else None


print(" m*    peak A/D  at U_r  (Re)     f/f_n there  sqrt(2) RMS A/D  lock-in U_r")
for ms in MASS_RATIOS:
    c = cyl[ms]
    k = int(np.nanargmax(c["ad"]))
    band = lock_in(c)
    band_text = f"{band[0]:.2f} - {band[1]:.2f}" if band else "none"
    print(
        f"{ms:4g}  {c['ad'][k]:8.4f}  {c['ur'][k]:6.2f}  ({c['re'][k]:.2e})  "
        f"{c['ratio'][k]:9.3f}  {math.sqrt(2) * c['ad_rms'][k]:13.4f}    {band_text}"
    )

# %% [markdown]
# ### Reading the curves
#
# - **The Strouhal branch.** Away from $U_r \approx 5$ the heavy cylinder (m* = 250)
#   barely moves (A/D of $10^{-4}$ to $10^{-3}$, the log axis) and vibrates at the wake's
#   own frequency: its points lie on the dotted line $f/f_n = St\,U_r$, i.e.
#   $f = St\,U/D$. Below lock-in the lighter cylinders follow the same line; above it they
#   keep larger amplitudes (A/D 0.08 at m* = 2, $U_r$ = 12) and vibrate below the line,
#   the wake still partly held by the motion.
# - **Lock-in.** Near $U_r = 1/St = 5$ the wake frequency comes close to $f_n$, the
#   structure's motion pulls the wake oscillator to its own frequency, and the response
#   jumps by one to two orders of magnitude: over the lock-in range $f/f_n \approx 1$ (the
#   flat part of the right panel) instead of following the Strouhal line.
# - **The mass ratio.** The lighter the cylinder, the more the fluid forces move it
#   relative to its inertia: the peak grows (about 0.07 at m* = 250 and 0.2 at
#   m* = 10 here) and the lock-in range widens, from a narrow band near $U_r \approx 5$ at
#   m* = 250 to $U_r$ = 4.25 to 6.25 at m* = 10 (table above); the same trend that Khalak and
#   Williamson (1999, *J. Fluids Struct.* 13(7-8), 813-851) measured, the extent of
#   synchronisation growing as the mass ratio falls. At m* = 2 the frequency drifts above
#   $f_n$ through the response instead of staying at it: the part of the fluid force in
#   phase with the acceleration acts as a change of the added mass, which counts more the
#   lighter the cylinder (their measurements show $f/f_n$ well above 1 at low m*).
#   Their A/D near 1 on the upper branch at low mass-damping is beyond a single wake
#   oscillator with these parameters, which peaks near 0.2; that is what calibrating A,
#   $\varepsilon$ and $C_{L0}$ against measurements is for
#   ([docs/calibration.md](../docs/calibration.md)).
# - **Re.** The whole curve lies at Re = 2e4 to 1.2e5 (top axis), where the Strouhal number
#   is about constant, so the one St = 0.2 of the model holds throughout; for a cylinder
#   whose lock-in reaches the drag crisis (Re of a few 1e5), St and the force coefficients
#   would change along the curve (the tables of [docs/tables.md](../docs/tables.md)).
# - The $\sqrt2\times$ RMS A/D at the peak equals the largest A/D: the window holds a
#   steady, nearly sinusoidal oscillation, not a transient.

# %% [markdown]
# ### Checks
#
# 1. **Natural frequency.** The sweep file's `natural_frequency_cf` (from `solve_modes` of
#    the base case, the lumped-mass model's eigenproblem) against the closed form
#    $f_n = \sqrt{k/(m+m_a)}/(2\pi)$ computed from the config's springs and masses: within
#    $10^{-3}$ relative.
# 2. **Re.** The `normal_current_speed` response of the segment equals the swept speed U
#    (a vertical cylinder in a horizontal current), so $Re = UD/\nu$ on the top axis is the
#    Reynolds number the load model sees: within $10^{-9}$ relative.
# 3. **Strouhal law off lock-in.** At m* = 250, for $|U_r - 5| \ge 1.5$, the dominant
#    frequency is $St\,U/D$ within 3 % (the wake's frequency, slightly shifted by the
#    coupling to the structure, about 1 %).
# 4. **Where the peak is.** The largest A/D of every mass ratio lies at $U_r$ between 4
#    and 7, around $1/St = 5$.
# 5. **Lock-in frequency.** For m* = 10 and 250, at every $U_r$ where A/D is at least
#    half its peak, $f/f_n$ is 1 within 10 %.
# 6. **The mass ratio.** The peak A/D at m* = 10 is more than twice that at m* = 250, and
#    its lock-in range (as in the table above) is wider.
# 7. Every case ran (`case_ok = 1`) and the window holds a steady oscillation at the peak
#    ($\sqrt2$ RMS within 5 % of the largest A/D).

# %%
for ms in MASS_RATIOS:
    c = cyl[ms]
    m, k, _ = cylinder_springs(ms)
    config = sweeps[ms].base.data  # the validated base model config
    sup = config["riser"]["supports"]
    k_total = sum(s["stiffness"][1] for s in sup)  # N/m, both nodes
    mass = (
        config["riser"]["mass_per_length"]
        + config["hydrodynamics"]["added_mass_normal"] * RHO * math.pi * D**2 / 4
    ) * L
    f_closed = math.sqrt(k_total / mass) / (2 * math.pi)
    assert abs(c["f_n"] / f_closed - 1) < 1e-3, (ms, c["f_n"], f_closed)  # 1
    assert np.allclose(c["u_n"], c["u"], rtol=1e-9, atol=0), ms  # 2
    assert np.all(c["ok"] == 1), ms  # 7
    kpk = int(np.nanargmax(c["ad"]))
    assert 4.0 <= c["ur"][kpk] <= 7.0, (ms, c["ur"][kpk])  # 4
    assert abs(math.sqrt(2) * c["ad_rms"][kpk] / c["ad"][kpk] - 1) < 0.05, ms  # 7
    if ms >= 10:
        big = c["ad"] >= 0.5 * c["ad"][kpk]
        assert np.all(np.abs(c["ratio"][big] - 1) < 0.10), (ms, c["ratio"][big])  # 5
    print(
        f"m* = {ms:g}: f_n {c['f_n']:.6f} Hz, closed form {f_closed:.6f} Hz; "
        f"peak at U_r {c['ur'][kpk]:.2f}"
    )

heavy = cyl[250.0]
off = np.abs(heavy["ur"] - 5.0) >= 1.5
strouhal = heavy["ratio"][off] * heavy["f_n"] / (ST * heavy["u"][off] / D)
print(f"m* = 250 off lock-in: f / (St U / D) from {strouhal.min():.4f} to {strouhal.max():.4f}")
assert np.all(np.abs(strouhal - 1) < 0.03)  # 3
light = cyl[10.0]
assert np.nanmax(light["ad"]) > 2 * np.nanmax(heavy["ad"])  # 6
(lo10, hi10), (lo250, hi250) = lock_in(light), lock_in(heavy)
assert hi10 - lo10 > hi250 - lo250, ((lo10, hi10), (lo250, hi250))  # 6
print("cylinder checks passed")

# %% [markdown]
# ## 2. A flexible riser in a sheared current
#
# The steel catenary riser of `experiments/scr_3000m/riser.toml` (3000 m of 0.5 m / 0.4 m
# pipe from the seabed at 2500 m depth to a pinned top 1300 m away, internal fluid and
# pressure) with 25 segments of 120 m, in a linear shear current along x, from the surface
# speed $U_s$ to zero at 1000 m depth (ramped in over 20 s). Drag follows the smooth
# cylinder CD(Re) of DNV-RP-C205 (*Environmental conditions and environmental loads*,
# `dnv_smooth`), the lift the CICIND RMS lift curve (`default`), with one shedding phase
# per segment, drawn at random, advancing at $2\pi\,St(Re)\,|u_n|/D$
# ([docs/lift_models.md](../docs/lift_models.md)). Dopri5 (adaptive); the responses over
# the second half of the run.
#
# The sweep varies $U_s$ from 0.5 to 2.5 m/s. Each segment sees its own normal current
# speed $|u_n|$, so one case covers a range of Re, from 0 below 1000 m depth to about
# $0.93\,U_s D/\nu$ at the top segment; `normal_current_speed` per segment gives it.

# %%
DR = 0.5  # m, riser outer diameter
ZERO_DEPTH = 1000.0  # m
RISER_SWEEP = f"""
[sweep]
[[sweep.parameters]]
key = "environment.current.surface_speed"
range = {{start = 0.5, stop = 2.5, num = {N_SPEEDS}}}

[sweep.responses]
window = [{RISER_DURATION / 2}, {RISER_DURATION}]
keep = ["rms_ad_cf", "max_ad_cf", "dominant_frequency", "normal_current_speed",
        "mean_cd", "rms_cl"]

[sweep.execution]
chunk_cases = {3 if N_SPEEDS % 3 == 0 else N_SPEEDS}

[sweep.model.environment]
water_depth = 2500.0
water_density = 1025.0
kinematic_viscosity = {NU}
gravity = 9.81

[sweep.model.environment.current]
profile = "linear"
surface_speed = 2.0
zero_depth = {ZERO_DEPTH}
heading_deg = 0.0
ramp = 20.0

[sweep.model.environment.seabed]
stiffness = 1.0e5
damping = 1.0e3

[sweep.model.riser]
length = 3000.0
segments = 25
outer_diameter = {DR}
inner_diameter = 0.4
youngs_modulus = 2.0e11
density = 7850.0

[sweep.model.riser.bottom]
position = [0.0, 0.0, -2500.0]
condition = "pinned"

[sweep.model.riser.top]
position = [1300.0, 0.0, 0.0]
condition = "pinned"

[sweep.model.riser.internal_fluid]
density = 800.0
flow_rate = 0.02
pressure_bottom = 80.0e6
pressure_top = 70.0e6

[sweep.model.hydrodynamics]
drag_normal = "dnv_smooth"
drag_tangential = 0.01
added_mass_normal = 1.0
lift = "default"
strouhal = "default"

[sweep.model.hydrodynamics.lift_model]
model = "strouhal"
seed = 0
phases = "random"

[sweep.model.simulation]
duration = {RISER_DURATION}
output_interval = 0.5
solver = "dopri5"
rtol = 1.0e-6
atol = 1.0e-8
"""
riser_sweep = vivjax.sweep.parse_sweep(RISER_SWEEP, "toml", OUT, "riser current sweep")
riser_path = OUT / "riser_current.sweep.h5"
outcome = vivjax.sweep.run_sweep(riser_sweep, riser_path, progress=False)
print(
    f"{outcome.n_cases} cases in {outcome.n_chunks} chunks, {len(outcome.failed)} failed, "
    f"first cross-flow mode {outcome.natural_frequency:.5f} Hz, {outcome.wall:.1f} s wall"
)

rr = read_sweep(riser_path)
speeds = rr["environment.current.surface_speed"]
s_node, s_seg = rr["node_arc_length"], rr["segment_arc_length"]
rms_cf = rr["rms_ad_cf"]  # (speeds, nodes)
re_seg = rr["normal_current_speed"] * DR / NU  # (speeds, segments)
cd_seg, cl_seg = rr["mean_cd"], rr["rms_cl"]

# %% [markdown]
# Where along the riser the current acts: the still-water static shape (the statics of
# the base case, the current being ramped in from zero) gives each segment's depth.

# %%
riser_model, _ = vivjax.build_model(riser_sweep.base)
static = vivjax.solve_statics(riser_model, vivjax.initial_positions(riser_sweep.base))
r0 = np.asarray(static.position)
mid = 0.5 * (r0[1:] + r0[:-1])
tangent = np.diff(r0, axis=0)
tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
s_current = s_seg[mid[:, 2] > -ZERO_DEPTH]
print(
    f"segments in the current (midpoint above {ZERO_DEPTH:g} m depth): s = "
    f"{s_current.min():.0f} to {s_current.max():.0f} m of {s_node[-1]:.0f} m"
)

s_top_current = s_current.min() - 0.5 * (s_seg[1] - s_seg[0])  # where the current starts
RE_MIN = 1.0e4  # the force coefficients of the segment at 1000 m depth (U near 0) are not shown
cd_table, cl_table = riser_model.hydrodynamics.drag_normal, riser_model.hydrodynamics.lift
re_curve = np.logspace(4.0, 6.3, 200)
fig, ax = plt.subplots(2, 2, figsize=(12, 8.5), layout="constrained")
colors = plt.cm.viridis(np.linspace(0, 0.9, len(speeds)))
du = speeds[1] - speeds[0]
ds = s_node[1] - s_node[0]
mesh = ax[0, 0].pcolormesh(
    np.append(speeds - du / 2, speeds[-1] + du / 2),
    np.append(s_node - ds / 2, s_node[-1] + ds / 2),
    rms_cf.T,
    cmap="magma_r",
)
fig.colorbar(mesh, ax=ax[0, 0], label="RMS cross-flow A/D")
ax[0, 0].plot(speeds, s_node[np.argmax(rms_cf, axis=1)], "c*", ms=9, label="largest")
ax[0, 0].axhline(s_top_current, color="C0", ls="--", label=f"{ZERO_DEPTH:g} m depth")
ax[0, 0].set(
    xlabel="surface current speed U_s [m/s]",
    ylabel="arc length s from the bottom [m]",
    title="RMS cross-flow A/D along the riser",
)
ax[0, 0].legend(fontsize=8, loc="upper center")
for i, us in enumerate(speeds):
    shown = re_seg[i] > RE_MIN
    ax[0, 1].plot(
        re_seg[i][shown], s_seg[shown], "-o", ms=3, color=colors[i], label=f"U_s = {us:.2f} m/s"
    )
    ax[1, 0].plot(re_seg[i][shown], cd_seg[i][shown], "o", ms=4, color=colors[i])
    ax[1, 1].plot(re_seg[i][shown], cl_seg[i][shown], "o", ms=4, color=colors[i])
ax[0, 1].axhline(s_top_current, color="C0", ls="--")
ax[0, 1].set(
    xlabel="Re = |u_n| D / nu",
    ylabel="arc length s [m]",
    xscale="log",
    title="Reynolds number of the segments in the current",
)
ax[0, 1].legend(fontsize=7)
ax[1, 0].plot(
    re_curve, np.asarray(cd_table(re_curve)), color="0.3", lw=1, label="dnv_smooth CD(Re) table"
)
ax[1, 0].set(
    xlabel="Re", ylabel="mean C_D", xscale="log", title="mean in-line force coefficient per segment"
)
ax[1, 1].plot(
    re_curve, np.asarray(cl_table(re_curve)), color="0.3", lw=1, label="CICIND RMS CL(Re) table"
)
ax[1, 1].set(
    xlabel="Re",
    ylabel="RMS C_L",
    xscale="log",
    title="RMS cross-flow force coefficient per segment",
)
for a in ax[1]:
    a.legend(fontsize=8)
for a in ax.ravel()[1:]:
    a.grid(alpha=0.3)
plt.show()

print(" U_s [m/s]  Re, top segment  max RMS A/D  at s [m]  dominant f [Hz]")
for i, us in enumerate(speeds):
    j = int(np.argmax(rms_cf[i]))
    print(
        f"{us:9.2f}  {re_seg[i, -1]:15.3e}  {rms_cf[i, j]:11.3f}  {s_node[j]:8.0f}  "
        f"{rr['dominant_frequency'][i]:15.3f}"
    )

# %% [markdown]
# The frequencies the mesh can carry: the cross-flow (out-of-plane, y) natural modes of
# the 25-segment base case about its static shape (`vivjax.solve_modes`, all of them),
# against the response's dominant frequency and the Strouhal frequency
# $St(Re)\,|u_n|/D$ of the top segment.

# %%
n_dof = 3 * (riser_sweep.base.data["riser"]["segments"] - 1)  # the free nodes' DOFs
modes = vivjax.solve_modes(riser_model, static.position, n_dof)
freq, shape = np.asarray(modes.frequency), np.asarray(modes.shape)  # (modes,), (modes, nodes, 3)
f_cf = freq[(shape[..., 1] ** 2).sum(axis=-1) / (shape**2).sum(axis=(-2, -1)) > 0.5]
f_dom = rr["dominant_frequency"]
st_top = np.asarray(riser_model.hydrodynamics.strouhal(re_seg[:, -1]))
f_shed_top = st_top * rr["normal_current_speed"][:, -1] / DR
print(
    f"{len(f_cf)} cross-flow modes, {f_cf[0]:.4f} to {f_cf[-1]:.4f} Hz (the file's "
    f"natural_frequency_cf: {float(rr['natural_frequency_cf']):.4f} Hz)"
)
print("U_s [m/s]            ", np.array2string(speeds, precision=2))
print("dominant f [Hz]      ", np.array2string(f_dom, precision=3))
print("St |u_n| / D, top [Hz]", np.array2string(f_shed_top, precision=3))

# %% [markdown]
# ### Reading the riser sweep
#
# - **Which Re.** The current reaches the upper 1000 m of depth, the upper third of the
#   riser (above the dashed line). There each segment sees $Re = |u_n| D/\nu$ of its own
#   normal speed, falling from the top segment's, about $0.93\,U_s D/\nu$ (2.3e5 at
#   0.5 m/s to 1.16e6 at 2.5 m/s), to near 0 at 1000 m depth; below it Re = 0. The sweep
#   over $U_s$ therefore moves the upper segments through the drag crisis of the
#   `dnv_smooth` table: the top segment's mean force coefficient falls from 1.2 at
#   Re = 2.3e5 to 0.29 at 7e5 and rises again to 0.41 at 1.16e6, on the table's curve
#   (bottom left), and its RMS lift falls from about 0.6 to the CICIND curve's 0.2 from
#   Re = 5e5 (bottom right).
# - **Where the response is.** The RMS cross-flow A/D is 0.1 to 0.25 at its largest and
#   spread over the whole length, not confined to the current: at most speeds the largest
#   value (stars) lies below 1000 m depth, at s = 100 to 1700 m. The pipe carries the
#   vibration that the upper segments excite down to the still water. It is not a lock-in
#   curve: the Strouhal lift does not feel the motion, and each segment sheds with its own
#   random phase, so the largest A/D has no trend with $U_s$.
# - **Which frequencies.** The dominant frequency (0.10 to 0.23 Hz) lies within the 24
#   cross-flow modes of this 25-segment mesh, 0.0138 to 0.30 Hz, while the top segment
#   sheds at $St\,|u_n|/D$ = 0.19 Hz at 0.5 m/s up to 1.15 Hz at 2.5 m/s. Above
#   about 0.75 m/s the shedding is faster than any mode that 120 m segments can carry, and
#   the node-to-node zigzag of the profiles is the shortest wave the mesh has: the response
#   is the mesh's upper modes driven off resonance. Mode n of this riser is near
#   $n f_1$, so a response at 1 Hz is near the 70th mode, a half-wave of about 40 m;
#   resolving it takes segments of the order of 10 m (a few hundred), which is where a VIV
#   design study of this riser would start. The 25-segment riser shows how a sweep is set
#   up and read, at a size small enough to run as a test.

# %% [markdown]
# ### Checks
#
# 1. **The Reynolds numbers.** An independent estimate of each segment's normal current
#    speed: the linear profile $U_s\,\max(0, 1 + z/1000)$ at the midpoint of the
#    still-water static shape, times $\sqrt{1 - t_x^2}$ for the unit tangent t (the
#    component normal to the segment of a current along x). The sweep's
#    `normal_current_speed`, taken about the mean shape over the window (which the current
#    moves a little), agrees within 1 % of $U_s$ for every segment and speed, so the Re
#    range is $U D/\nu$ of the local normal speed, up to the top segment's.
# 2. **Below the current** (midpoint deeper than 1000 m by more than half a segment's
#    vertical extent) the segments see no current: Re = 0.
# 3. **The drag coefficient follows its table** where the segment's own motion is small
#    next to the current: for the top segment (the fastest current) the mean in-line force
#    coefficient is the `dnv_smooth` value at its Re within 10 % (the mean of the drag on
#    the relative velocity of a vibrating segment is not exactly that of the mean flow).
# 4. Every case ran, and the riser moves across the flow (largest RMS A/D above 0.01) at
#    every speed.
# 5. **The response frequency lies in the mesh's cross-flow spectrum**: the dominant
#    frequency of every case is at most the highest cross-flow mode of the base case
#    (5 % margin for the mean shape, which the current changes a little), and below the
#    top segment's Strouhal frequency.

# %%
assert np.all(rr["case_ok"] == 1)  # 4
assert np.all(rms_cf.max(axis=1) > 0.01)  # 4
profile = np.clip(1.0 + mid[:, 2] / ZERO_DEPTH, 0.0, None)
normal_part = np.sqrt(1.0 - tangent[:, 0] ** 2)
worst = 0.0
for i, us in enumerate(speeds):
    estimate = us * profile * normal_part  # m/s
    err = np.max(np.abs(rr["normal_current_speed"][i] - estimate)) / us
    worst = max(worst, err)
    assert err < 0.01, (us, err)  # 1
print(f"normal current speed against the static-shape estimate: worst {worst:.2e} of U_s")
dz = np.abs(np.diff(r0[:, 2]))
deep = mid[:, 2] + 0.5 * dz < -ZERO_DEPTH
assert np.all(re_seg[:, deep] == 0.0)  # 2
print(f"{deep.sum()} segments below the current see Re = 0")
cd_top = cd_seg[:, -1]
cd_ref = np.asarray(cd_table(re_seg[:, -1]))
print(
    "top segment: Re",
    np.array2string(re_seg[:, -1], precision=3),
    "\n  mean CD",
    np.array2string(cd_top, precision=3),
    "\n  table  ",
    np.array2string(cd_ref, precision=3),
)
assert np.all(np.abs(cd_top / cd_ref - 1) < 0.10)  # 3
assert np.all(f_dom <= 1.05 * f_cf[-1]) and np.all(f_dom < f_shed_top), f_dom  # 5
print(f"riser checks passed; notebook ran in {time.perf_counter() - started:.0f} s")
workdir.cleanup()
