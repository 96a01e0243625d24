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
# # Calibrating a CD(Re) table on a towing-tank record, and using it in a riser run
#
# `vivjax calibrate` fits hydrodynamic coefficient tables to a towing-tank record by
# gradients through the simulation of every run. This notebook goes through the steps a
# user takes, on the synthetic fixed-cylinder record shipped in
# `calibration/rigid_cylinder/fixed.h5`, whose truth is known:
#
# 1. reads the record, prints its metadata and plots the measured drag;
# 2. fits an 8-point CD(Re) table to the mean drag of its 10 runs with the shipped config
#    `calibrate_fixed.toml` (Levenberg-Marquardt, through
#    `vivjax.calibration.calibrate_main`);
# 3. reads the fitted-table file: the table, its Gauss-Newton covariance, the loss history;
# 4. compares the fit with the truth, splitting the error into the part due to the noise of
#    the record (which the covariance describes) and the part due to the table's grid (which
#    it does not);
# 5. runs a 110 m riser in a sheared current once with the fitted table and once with the
#    truth, and explains the difference of its drag load and in-line deflection by the
#    difference of the two tables at the Reynolds numbers its segments see.
#
# **Size.** `VIVJAX_NOTEBOOK_FAST=1` runs the riser for 30 s of simulated time with the
# window from 15 s (the size CI executes); otherwise for 90 s with the window from 30 s.
# The record, the fit and its checks are the same at both sizes. The saved outputs are
# those of the full size. Units are SI throughout.

# %%
import os
import tempfile
import time
import tomllib
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)  # the physics needs float64

import equinox as eqx  # noqa: E402
import h5py  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import vivjax  # noqa: E402
from vivjax.calibration import calibrate_main, read_record, validate_record  # noqa: E402

FAST = os.environ.get("VIVJAX_NOTEBOOK_FAST", "0") == "1"
RISER_DURATION = 30.0 if FAST else 90.0  # s
WINDOW_START = 15.0 if FAST else 30.0  # s
OUTPUT_INTERVAL = 0.05  # s
print(
    f"size: {'fast (VIVJAX_NOTEBOOK_FAST=1)' if FAST else 'full'}: fit of all 10 runs; "
    f"riser run {RISER_DURATION:g} s, window {WINDOW_START:g}-{RISER_DURATION:g} s"
)
started = time.perf_counter()

ROOT = next(p for p in (Path.cwd(), *Path.cwd().parents) if (p / "pyproject.toml").exists())
CAMPAIGN = ROOT / "calibration" / "rigid_cylinder"
RECORD = CAMPAIGN / "fixed.h5"
WORK = Path(tempfile.mkdtemp(prefix="vivjax_calibration_"))  # the fit's output goes here

# %% [markdown]
# ## 1. The record
#
# A record is one HDF5 file per campaign (`docs/records.md`): the model's geometry and
# mass, the water's density and viscosity, and one group per tow with its measured time
# histories. `validate_record` lists every departure from the schema (none here) and
# `read_record` returns the record as a frozen dataclass.

# %%
assert validate_record(RECORD) == []
record = read_record(RECORD)
info = record.model
RHO, NU_TANK = record.water_density, record.kinematic_viscosity
print(f"kind: {record.kind}; dof: {info.dof}; facility: {record.facility}")
print(f"description: {record.description}")
print(
    f"model: D = {info.diameter} m, L = {info.length} m, moving mass {info.mass} kg; "
    f"water: rho = {RHO} kg/m3, nu = {NU_TANK} m2/s"
)
print(f"{len(record.runs)} runs, channels: {sorted(record.runs[0].measured)}")

# %% [markdown]
# The record was synthesised by `vivjax synth synth_fixed.toml -o fixed.h5`: the same model
# of each run that the calibration uses, evaluated with the *true* coefficients of
# `[synth.hydrodynamics]`, plus Gaussian noise of standard deviation `noise` times the RMS
# of each channel, from a fixed seed. Its truth is the built-in table `dnv_smooth`, the
# smooth-cylinder mean-drag curve of DNV-RP-C205 (*Environmental conditions and
# environmental loads*, DNV, edition 2025-04, as digitised in the Marine Systems Simulator
# of T. I. Fossen and T. Perez; `docs/references.md`, "dnv-smooth-drag").

# %%
synth = tomllib.loads((CAMPAIGN / "synth_fixed.toml").read_text())["synth"]
NOISE = synth["noise"]
print(
    f"truth: drag_normal = {synth['hydrodynamics']['drag_normal']!r}; noise {NOISE} x RMS, "
    f"seed {synth['seed']}, {synth['duration']} s per run every {synth['sample_interval']} s"
)
truth = vivjax.builtin_table("drag_normal", "dnv_smooth")


def cd_of(table, reynolds):
    """A coefficient table at the Reynolds numbers ``reynolds`` (NumPy in, NumPy out)."""
    return np.asarray(table(jnp.asarray(reynolds, dtype=float)))


# %% [markdown]
# A fixed cylinder towed at constant speed U feels the constant mean drag
# $F = \tfrac12\rho\,C_D(Re)\,D\,L\,U^2$ with $Re = UD/\nu$; `force_drag` is that force plus
# the noise. The sample standard deviation over the mean is the relative noise of each run,
# and since the noise samples are independent, the mean over N samples has the standard
# error $s/\sqrt N$: this is how well one run measures its CD.

# %%
names = [r.name for r in record.runs]
speed = np.array([r.tow_speed for r in record.runs])
re_runs = speed * info.diameter / NU_TANK
force = [r.force_drag for r in record.runs]
n_samples = np.array([len(f) for f in force])
mean_drag = np.array([f.mean() for f in force])
rel_noise = np.array([f.std(ddof=1) for f in force]) / mean_drag
std_err = rel_noise / np.sqrt(n_samples)  # relative standard error of each run's mean
q = 0.5 * RHO * info.diameter * info.length * speed**2  # N per unit CD
cd_measured = mean_drag / q
print("run     U [m/s]   Re        N   mean drag [N]  noise/mean  std. error  CD = F/q")
for i, name in enumerate(names):
    print(
        f"{name:6s}  {speed[i]:5.2f}  {re_runs[i]:9.4g}  {n_samples[i]:4d}  {mean_drag[i]:11.1f}"
        f"  {100 * rel_noise[i]:8.2f} %  {100 * std_err[i]:7.3f} %  {cd_measured[i]:.4f}"
    )
SIGMA_MEAN = float(np.sqrt(np.mean(std_err**2)))
print(f"relative standard error of a run's mean drag: {100 * SIGMA_MEAN:.3f} %")
assert abs(np.mean(rel_noise) - NOISE) < 0.25 * NOISE  # the record's noise is the synth's

# %%
fig, ax = plt.subplots(1, 2, figsize=(13, 3.8))
for i in (0, 4, 9):
    r = record.runs[i]
    ax[0].plot(r.time, r.force_drag / 1e3, lw=0.8, label=f"{r.name} (Re = {re_runs[i]:.3g})")
    ax[0].axhline(mean_drag[i] / 1e3, color="k", lw=0.6, ls="--")
ax[0].set(xlabel="t [s]", ylabel="force_drag [kN]", title="measured drag (dashed: mean)")
ax[0].legend(fontsize=8)
ax[1].errorbar(re_runs, mean_drag / 1e3, yerr=2 * std_err * mean_drag / 1e3, fmt="o", ms=4)
ax[1].set(
    xscale="log",
    xlabel="Re = U D / nu",
    ylabel="mean drag [kN]",
    title="mean drag of each run (+-2 standard errors)",
)
for i, name in enumerate(names):
    ax[1].annotate(
        name,
        (re_runs[i], mean_drag[i] / 1e3),
        fontsize=7,
        xytext=(3, -9),
        textcoords="offset points",
    )
fig.tight_layout()
plt.show()

# %% [markdown]
# The mean drag grows with U² except through the drag crisis (Re about 3e5 to 6e5), where
# the boundary layer turns turbulent before separation, the wake narrows and CD falls
# from about 1.2 to about 0.3: the drag of the tows at 1.35 to 1.9 m/s barely grows with
# their speed.
#
# ## 2. The fit
#
# `calibrate_fixed.toml` fits the 8 values of a CD(Re) table on the grid
# Re = 1.5e5 ... 1.2e6, interpolated by PCHIP in log10 Re (the monotone cubic Hermite
# interpolant of F. N. Fritsch and R. E. Carlson, *SIAM J. Numer. Anal.* 17, 1980), each
# value bounded to [0.05, 3] by a sigmoid, from CD = 1 everywhere. The loss is the sum over
# the runs of the squared relative error of the simulated mean drag,
# $\sum_i \big((\bar F_{sim,i} - \bar F_{meas,i})/\bar F_{meas,i}\big)^2$, minimised by
# Levenberg-Marquardt (K. Levenberg, *Q. Appl. Math.* 2, 1944; D. W. Marquardt, *J. SIAM*
# 11, 1963; `optimistix.LevenbergMarquardt`): each iteration takes the residuals and their
# Jacobian (forward-mode differentiation through the model) and a damped Gauss-Newton step
# inside a trust region. After the fit, the command computes the Gauss-Newton
# covariance $s^2 (J^T J)^{-1}$ of the values (J the Jacobian of the residuals,
# $s^2 = \sum r^2/(n - p)$ with n = 10 residuals and p = 8 values) and writes the table,
# the covariance and the loss history to one HDF5 file, which a model config can name as
# its `drag_normal`.

# %%
print((CAMPAIGN / "calibrate_fixed.toml").read_text())
FITTED = WORK / "fitted_fixed.h5"
tic = time.perf_counter()
status = calibrate_main(CAMPAIGN / "calibrate_fixed.toml", FITTED, progress=False)
print(f"fit: {time.perf_counter() - tic:.1f} s wall (compilation included)")
assert status == 0
print("written:", sorted(p.name for p in WORK.iterdir()))

# %% [markdown]
# ## 3. The fitted table and its uncertainty
#
# The file holds the table in the format of `vivjax.save_tables` (`/drag_normal/reynolds`,
# `/drag_normal/values`), its covariance `/drag_normal/covariance` (the standard deviations
# are the square roots of its diagonal) and the group `/fit` with the loss history and the
# optimiser's summary.

# %%
fitted = vivjax.load_table(FITTED, "drag_normal")
with h5py.File(FITTED, "r") as f:
    covariance = f["drag_normal/covariance"][()]
    loss_history = f["fit/loss_history"][()]
    fit_info = dict(f["fit"].attrs)
re_grid = np.asarray(fitted.grids[0])
cd_fit = np.asarray(fitted.values)
sigma = np.sqrt(np.diag(covariance))
correlation = covariance / np.outer(sigma, sigma)
print(
    f"{fit_info['message']} ({fit_info['method']}); loss {loss_history[0]:.4g} -> "
    f"{loss_history[-1]:.4g}; residual variance s^2 = {fit_info['residual_variance']:.3g}"
)
print("correlation of neighbouring values:", np.round(np.diag(correlation, 1), 2))

# %% [markdown]
# **Which part of the error the covariance describes.** For a fixed cylinder the simulated
# mean drag is exactly $q_i\,C_D^{fit}(Re_i)$, and the measured one is
# $q_i\,C_D^{true}(Re_i)(1 + \epsilon_i)$ with $\epsilon_i$ the noise of the run's mean. So
# the residual is $C_D^{fit}(Re_i)/(C_D^{true}(Re_i)(1 + \epsilon_i)) - 1$, and the fit is
# a least-squares fit of the 8-point PCHIP table to the truth at the 10 runs' Re. Two
# things separate it from the truth:
#
# - the **noise**: the values move by the least-squares response to $\epsilon$, whose
#   covariance is $\sigma_m^2 (J^TJ)^{-1}$ with $\sigma_m$ the standard error of a run's
#   mean (0.2 %, section 1);
# - the **grid**: 8 PCHIP points cannot follow the truth, which has 14 points in the same
#   range, through the crisis, even without noise.
#
# The noise-free fit (the best table on this grid) is computed below directly, by
# Gauss-Newton on $r_i(v) = C_D(v; Re_i)/C_D^{true}(Re_i) - 1$, without the simulator. The
# difference between it and the truth is the grid error; the difference between the fitted
# table and it is the noise error, which the Gauss-Newton covariance should cover.


# %%
def table_with(values):
    return vivjax.CoefficientTable(
        ("reynolds",), (jnp.asarray(re_grid),), values, "", "drag_normal"
    )


cd_true_runs = cd_of(truth, re_runs)


def relative_residuals(values):
    return table_with(values)(jnp.asarray(re_runs)) / jnp.asarray(cd_true_runs) - 1.0


gn = jax.jit(lambda v: (relative_residuals(v), jax.jacfwd(relative_residuals)(v)))
cd_best = jnp.asarray(cd_fit)
for _ in range(30):
    res, jac = gn(cd_best)
    cd_best = cd_best - jnp.linalg.lstsq(jac, res)[0]
res, jac = (np.asarray(a) for a in gn(cd_best))
cd_best = np.asarray(cd_best)
grid_loss = float(np.sum(res**2))  # the loss the grid alone leaves, without noise
sigma_noise = SIGMA_MEAN * np.sqrt(np.diag(np.linalg.inv(jac.T @ jac)))
cd_true_grid = cd_of(truth, re_grid)
print(f"loss of the best table on this grid (no noise): {grid_loss:.3g}")
print(
    "Re        CD fitted  sigma    CD best   CD truth | fit - best  grid error | sigma from sigma_m"
)
for j in range(len(re_grid)):
    print(
        f"{re_grid[j]:8.3g}  {cd_fit[j]:.4f}   {sigma[j]:.4f}   {cd_best[j]:.4f}    "
        f"{cd_true_grid[j]:.4f}  | {cd_fit[j] - cd_best[j]:+.4f}     "
        f"{cd_best[j] - cd_true_grid[j]:+.4f}    |  {sigma_noise[j]:.4f}"
    )

# %%
re_dense = np.geomspace(1.0e5, 1.5e6, 600)
cd_true_dense, cd_fit_dense = cd_of(truth, re_dense), cd_of(fitted, re_dense)
cd_best_dense = cd_of(table_with(jnp.asarray(cd_best)), re_dense)
cd_fit_runs = cd_of(fitted, re_runs)

fig, ax = plt.subplots(1, 3, figsize=(16, 4.2))
ax[0].plot(re_dense, cd_true_dense, "k-", lw=1.2, label="truth (DNV-RP-C205, dnv_smooth)")
ax[0].plot(re_dense, cd_fit_dense, "C0-", lw=1, label="fitted table (PCHIP)")
ax[0].errorbar(
    re_grid,
    cd_fit,
    yerr=2 * sigma,
    fmt="o",
    color="C0",
    ms=4,
    capsize=3,
    label="fitted values +-2 sigma",
)
ax[0].plot(re_runs, cd_measured, "x", color="C3", label="measured F / q of each run")
ax[0].set(xscale="log", xlabel="Re", ylabel="CD", title="CD(Re): fit against truth")
ax[0].legend(fontsize=8)
zoom = (re_dense > 1.4e5) & (re_dense < 1.25e6)  # the runs' range and a little more
ax[1].plot(re_dense[zoom], 100 * (cd_fit_dense / cd_true_dense - 1)[zoom], "C0-", label="fitted")
ax[1].plot(
    re_dense[zoom],
    100 * (cd_best_dense / cd_true_dense - 1)[zoom],
    "C2--",
    label="best table on this grid (no noise)",
)
ax[1].plot(
    re_runs,
    100 * (cd_fit_runs / cd_true_runs - 1),
    "o",
    color="C0",
    ms=4,
    label="fitted, at the runs' Re",
)
ax[1].fill_between(
    re_dense[zoom],
    -200 * SIGMA_MEAN,
    200 * SIGMA_MEAN,
    color="0.85",
    label="+-2 standard errors of a run",
)
for x in re_grid:
    ax[1].axvline(x, color="0.6", lw=0.5, ls=":")
ax[1].set(
    xscale="log", xlabel="Re (dotted: grid)", ylabel="CD / CD_truth - 1 [%]", title="relative error"
)
ax[1].legend(fontsize=8)
ax[2].semilogy(loss_history, "o-", ms=3)
ax[2].axhline(grid_loss, color="C2", ls="--", label="grid error alone")
ax[2].set(xlabel="Levenberg-Marquardt iteration", ylabel="loss", title="loss history")
ax[2].legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# The fitted curve goes through the measured CD of every run to within the noise, but
# between the runs in the crisis it departs from the truth by a few percent, and the
# noise-free best table on the same grid does the same: that part is the grid's. Beyond
# the last grid point (Re = 1.2e6) the table is constant (PCHIP tables are clamped at
# their ends), while the truth keeps rising: a fitted table holds within the Re range of
# its runs only. The loss falls by six orders of magnitude in 9 iterations and then
# stays at the level the noise and the grid leave (the last iterations are trial steps the
# trust region rejects, until the fit counts as converged).
#
# ## 4. Fit against truth
#
# Four checks, each with its tolerance:
#
# 1. **The loss fell by orders of magnitude**: by at least 1e4 (from CD = 1 everywhere).
# 2. **At the 10 runs' Re, where the record constrains CD directly**, the fitted table is
#    within 1 % of the truth. The standard error of a run's mean is 0.2 % (2 % noise,
#    101 samples); 1 % is 5 of them, and the grid error at the runs (the residuals of the
#    noise-free best table) is about half a percent.
# 3. **At the grid points, the fitted values differ from the best table on the grid by no
#    more than 3 sigma** (sigma from the file's covariance): the noise part of the error is
#    within its error bars. The covariance's $s^2$ is estimated from n - p = 2 degrees of
#    freedom and contains the grid residuals too, so it is only roughly $\sigma_m^2$: the
#    two standard deviations, from $s^2$ and from $\sigma_m^2$, agree within a factor of 3.
# 4. **At the grid points, the fitted values are within 4 % of the truth.** The noise-free
#    best table on this grid is itself up to 2.6 % off (at Re = 5e5), and the noise adds
#    up to 3 sigma (about 1 %: sigma is 0.2 % to 0.35 % of CD). In the crisis the grid
#    error is several sigma: there the truth lies outside the fit's ±2 sigma error bars,
#    because a covariance from the noise says nothing about the table's grid. A finer
#    grid needs more runs (10 runs constrain at most 10 values) or a `smoothness` penalty.

# %%
decrease = loss_history[0] / loss_history[-1]
err_runs = cd_fit_runs / cd_true_runs - 1
noise_err = cd_fit - cd_best
grid_err = cd_best - cd_true_grid
total_err = cd_fit - cd_true_grid
print(f"1. loss decrease: {decrease:.3g} (10^{np.log10(decrease):.1f})")
print(
    f"2. at the runs' Re: largest |CD_fit / CD_truth - 1| = {100 * np.abs(err_runs).max():.3f} %"
    f" (run {names[np.abs(err_runs).argmax()]}); tolerance 1 %; the best table on the grid"
    f" (no noise): {100 * np.abs(res).max():.3f} %"
)
print(f"3. |fit - best| / sigma: {np.round(np.abs(noise_err) / sigma, 2)}; tolerance 3")
rel_grid = total_err / cd_true_grid
inside = (re_dense >= re_runs.min()) & (re_dense <= re_runs.max())
print(f"4. fit / truth - 1 at the grid [%]: {np.round(100 * rel_grid, 2)}; tolerance 4 %")
print(f"   best table / truth - 1 [%]:      {np.round(100 * grid_err / cd_true_grid, 2)}")
print(
    f"   |grid error| / sigma up to {np.abs(grid_err / sigma).max():.1f}; between the runs "
    f"(Re {re_runs.min():.3g} to {re_runs.max():.3g}) the fitted curve is within "
    f"{100 * np.abs(cd_fit_dense / cd_true_dense - 1)[inside].max():.2f} % of the truth"
)
assert fit_info["converged"]
assert decrease > 1e4
assert np.all(np.abs(err_runs) < 0.01)
assert np.all(np.abs(noise_err) < 3 * sigma)
assert np.all(np.abs(rel_grid) < 0.04)
# the file's sigma and the one from the record's noise agree within a factor of 3
assert np.all((sigma / sigma_noise > 1 / 3) & (sigma / sigma_noise < 3))

# %% [markdown]
# ## 5. The fitted table in a riser run
#
# The riser of `notebooks/sensitivity.py`: 110 m of 0.30 m / 0.26 m steel pipe, pinned at
# both ends between 120 m and 10 m depth, in a current linear in depth (1.5 m/s at the
# surface, zero at 250 m depth, ramped in over 10 s), with Strouhal lift (default CL(Re)
# and St(Re) tables, random shedding phases from a fixed seed). Its segments see
# Re = UD/ν from about 2.4e5 to 4.3e5: the crisis, where the fitted table is least
# accurate. The same config is run twice, with `drag_normal` set to the fitted-table file
# and to `"dnv_smooth"`, by velocity Verlet at a constant step (`integrate_fixed_step`).
#
# Over the window after the start-up transient: the mean in-line load on the riser (the
# negative sum of the in-line reactions at its two ends; averaged over the window, the
# riser's inertial force is small), the mean in-line deflection along the riser, and the
# RMS cross-flow amplitude.

# %%
D = 0.3  # m
NU = 1.0e-6  # m2/s


def riser_config(drag_normal):
    return vivjax.parse_config(f"""
description = "110 m top-tensioned riser in a sheared current"
[environment]
water_depth = 120.0
kinematic_viscosity = {NU}
[environment.current]
profile = "linear"
surface_speed = 1.5
zero_depth = 250.0
ramp = 10.0
[riser]
length = 109.97
segments = 16
outer_diameter = {D}
inner_diameter = 0.26
[riser.bottom]
position = [0.0, 0.0, -120.0]
[riser.top]
position = [0.0, 0.0, -10.0]
[hydrodynamics]
drag_normal = "{drag_normal}"
lift = "default"
strouhal = "default"
[hydrodynamics.lift_model]
model = "strouhal"
seed = 0
phases = "random"
""")


n_out = int(round(RISER_DURATION / OUTPUT_INTERVAL))
times = OUTPUT_INTERVAL * np.arange(1, n_out + 1)
first = int(np.searchsorted(times, WINDOW_START))


def segment_flow(model, t, r, v):
    """Relative normal velocity of each segment (current at the midpoint minus the mean
    velocity of its nodes, normal to the segment), its Re, and the segment lengths."""
    tangent = r[1:] - r[:-1]
    length = jnp.linalg.norm(tangent, axis=-1)
    tangent = tangent / length[:, None]
    u = model.environment.current.velocity(t, 0.5 * (r[1:] + r[:-1])) - 0.5 * (v[1:] + v[:-1])
    u_n = u - jnp.sum(u * tangent, axis=-1, keepdims=True) * tangent
    return u_n, jnp.linalg.norm(u_n, axis=-1) * D / NU, length


def riser_model(drag_normal):
    config = riser_config(drag_normal)
    model, _ = vivjax.build_model(config)
    return config, model


# the current is ramped in from zero, so the static state (still water) is the same for
# both tables: both runs start from it
config, model = riser_model("dnv_smooth")
static = vivjax.solve_statics(model, vivjax.initial_positions(config), tolerance=1e-10)
y0 = vivjax.initial_state(model, static.position)
steps_per_output = int(np.ceil(OUTPUT_INTERVAL / float(vivjax.stable_time_step(model))))
dt = OUTPUT_INTERVAL / steps_per_output


@eqx.filter_jit
def riser_run(model):
    """The run from the still-water state, and per output the in-line load (minus the sum
    of the in-line end reactions), the segments' relative normal velocity, Re and length."""
    ys = vivjax.integrate_fixed_step(model, y0, 0.0, dt, n_out, steps_per_output, "verlet")
    tj = jnp.asarray(times)

    def per_output(t, r, v, lift):
        res = vivjax.dynamic_results(model, t, r, v, lift)
        return -(res["reaction_bottom"][0] + res["reaction_top"][0]), *segment_flow(model, t, r, v)

    load_il, u_n, reynolds, seg_len = jax.vmap(per_output)(tj, ys.position, ys.velocity, ys.lift)
    return dict(position=ys.position, load_il=load_il, u_n=u_n, reynolds=reynolds, seg_len=seg_len)


runs = {}
for label, spec in (("truth", "dnv_smooth"), ("fitted", FITTED.as_posix())):
    tic = time.perf_counter()
    _, m = riser_model(spec)
    runs[label] = {k: np.asarray(v) for k, v in riser_run(m).items()}
    runs[label]["model"] = m
    y = runs[label]["position"][first:, :, 1]
    runs[label]["a_rms"] = np.sqrt(np.mean((y - y.mean(axis=0)) ** 2, axis=0)) / D
    print(
        f"{label:6s} table: {n_out * steps_per_output} Verlet steps of {dt * 1e3:.3f} ms, "
        f"{time.perf_counter() - tic:.1f} s wall (compilation included)"
    )
assert isinstance(runs["fitted"]["model"].hydrodynamics.drag_normal, vivjax.CoefficientTable)
assert np.allclose(runs["fitted"]["model"].hydrodynamics.drag_normal.values, cd_fit)

# %% [markdown]
# **What the table difference predicts.** The drag on a segment is
# $\tfrac12\rho\,C_D(Re)\,D\,l\,|u_n|\,u_n$, so at the relative velocities of the truth run
# the fitted table changes the mean in-line drag load by
#
# $$\frac{\Delta F_x}{F_x} \approx
#   \frac{\sum_{t,j}\,(C_D^{fit} - C_D^{true})(Re_j)\,l_j\,|u_{n,j}|\,u_{n,x,j}}
#        {\sum_{t,j}\,C_D^{true}(Re_j)\,l_j\,|u_{n,j}|\,u_{n,x,j}}$$
#
# over the window's outputs t and the segments j, a drag-weighted mean of the table
# difference at the Re the segments actually see. It neglects that the riser's motion, and
# so $u_n$, changes a little with the drag; the deflection follows the load, so it should
# change by about the same fraction.

# %%
w = slice(first, None)
base = runs["truth"]
u_n, re_seg, seg_len = base["u_n"][w], base["reynolds"][w], base["seg_len"][w]
weight = seg_len * np.linalg.norm(u_n, axis=-1) * u_n[..., 0]
dcd = cd_of(fitted, re_seg) - cd_of(truth, re_seg)
predicted = float(np.sum(dcd * weight) / np.sum(cd_of(truth, re_seg) * weight))
re_lo, re_hi = np.percentile(re_seg, [0, 100])
band = (re_dense >= re_lo) & (re_dense <= re_hi)
worst = np.abs(cd_fit_dense / cd_true_dense - 1)[band].max()

load = {k: r["load_il"][w].mean() for k, r in runs.items()}
mid = base["position"].shape[1] // 2
x0 = {k: r["position"][w, :, 0].mean(axis=0) for k, r in runs.items()}
observed_load = load["fitted"] / load["truth"] - 1
observed_defl = x0["fitted"][mid] / x0["truth"][mid] - 1
print(
    f"segments' Re over the window: {re_lo:.3g} to {re_hi:.3g}; largest |CD_fit / CD_truth"
    f" - 1| in that range: {100 * worst:.2f} %"
)
print(
    f"mean in-line load: truth {load['truth'] / 1e3:.3f} kN, fitted {load['fitted'] / 1e3:.3f}"
    f" kN: {100 * observed_load:+.3f} % (predicted from the tables {100 * predicted:+.3f} %)"
)
print(
    f"mean in-line deflection at mid-length: truth {x0['truth'][mid]:.4f} m, fitted "
    f"{x0['fitted'][mid]:.4f} m: {100 * observed_defl:+.3f} %"
)
print(
    f"largest RMS cross-flow A/D: truth {base['a_rms'].max():.4f}, "
    f"fitted {runs['fitted']['a_rms'].max():.4f}"
)

# %%
s_nodes = np.concatenate([[0.0], np.cumsum(np.asarray(base["model"].section.length))])
fig, ax = plt.subplots(1, 3, figsize=(15, 3.8))
for k, style in (("truth", "k-"), ("fitted", "C0--")):
    ax[0].plot(times, runs[k]["load_il"] / 1e3, style, lw=0.9, label=k)
    ax[1].plot(x0[k], s_nodes, style, label=k)
ax[0].axvline(WINDOW_START, color="0.5", ls=":")
ax[0].set(xlabel="t [s]", ylabel="kN", title="in-line load on the riser (dotted: window start)")
ax[0].legend()
ax[1].set(
    xlabel="mean in-line deflection [m]",
    ylabel="arc length from the bottom [m]",
    title="mean deflection over the window",
)
ax[1].legend()
ax[2].hist(re_seg.ravel() / 1e5, bins=40, color="0.75")
ax2 = ax[2].twinx()
re_band = re_dense[band]
ax2.plot(re_band / 1e5, 100 * (cd_fit_dense[band] / cd_true_dense[band] - 1), "C0-")
ax2.axhline(100 * predicted, color="C3", ls="--", label="drag-weighted mean")
ax2.set_ylabel("CD_fit / CD_truth - 1 [%]")
ax2.legend(fontsize=8)
ax[2].set(xlabel="Re / 1e5", ylabel="segment-outputs", title="Re of the segments and table error")
fig.tight_layout()
plt.show()

# %% [markdown]
# Checks: the relative change of the mean in-line load agrees with the prediction from the
# tables to within 0.3 percentage points (the prediction holds the relative velocities
# fixed), the deflection changes by the same fraction to within 0.5 percentage points,
# and both are bounded by the largest table error in the Re range the segments see.

# %%
print(
    f"load: observed - predicted = {100 * (observed_load - predicted):+.3f} points; "
    f"deflection - load = {100 * (observed_defl - observed_load):+.3f} points"
)
assert abs(observed_load - predicted) < 0.003
assert abs(observed_defl - observed_load) < 0.005
assert abs(observed_load) <= worst and abs(observed_defl) <= worst
print(f"total: {time.perf_counter() - started:.0f} s wall")

# %% [markdown]
# ## Summary
#
# - The 8-value CD(Re) table fitted to the mean drag of the 10 tows reproduces the
#   record's mean drag to the noise of the record: at the runs' Re it is within 1 % of the
#   truth (the standard error of one run is 0.2 %), and the loss fell by six orders of
#   magnitude.
# - The Gauss-Newton standard deviations in the fitted-table file describe the noise
#   part of the error only. In the drag crisis the table's grid is too coarse to follow
#   the truth between the runs, and there the truth lies outside the ±2 sigma error
#   bars; between the runs the fitted curve is off by up to 4.5 %.
# - A riser run with the fitted table differs from the run with the truth by the
#   drag-weighted table error at the Re its segments see (predicted from the tables
#   alone); the in-line deflection follows the load.
