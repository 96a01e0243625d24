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
# # Which entries of a fitted Ce and Ca table does a riser's VIV fatigue life depend on?
#
# A frequency-domain VIV prediction (`vivjax viv`, docs/viv.md) turns the excitation
# coefficient Ce(A/D, f D / U) and the added mass Ca(A/D, f D / U) of forced-vibration tests
# into a response amplitude per mode, a stress and a fatigue life along the riser. The
# tables come from a fit with its own uncertainty. This notebook
#
# 1. predicts the VIV fatigue life of the example riser (`experiments/scr_3000m/riser.toml`,
#    a 3000 m steel catenary riser in a 2 m/s sheared current) with the Ce and Ca tables
#    fitted by the forced cross-flow campaign of `calibration/rigid_cylinder`
#    (`reference_fit_forced_response.h5`, 4 x 7 entries each on A/D and f D / U);
# 2. differentiates log10 of the life at the critical point with respect to all 56 table
#    entries, the modal damping ratio and a factor on the current speed in one reverse pass,
#    and checks the largest of them against central differences;
# 3. maps the sensitivities on the tables' grid beside the (A/D, f D / U) that the
#    dominant mode sees along its excitation zone;
# 4. propagates the fit's Gauss-Newton covariance to the life (first order).
#
# The prediction takes the static state and the mode shapes as fixed (docs/viv.md,
# "Limits"): the gradients are those of the power balance, the stresses and the S-N damage
# at that state. **Size.** The notebook has one size; `VIVJAX_NOTEBOOK_FAST=1` changes
# nothing. Units are SI; lives in years.

# %%
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)  # the physics needs float64

import equinox as eqx  # noqa: E402
import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import vivjax  # noqa: E402

ROOT = Path.cwd().resolve()
while not (ROOT / "pyproject.toml").exists():  # the repository root, from notebooks/
    ROOT = ROOT.parent
EXAMPLE = ROOT / "experiments" / "scr_3000m"
FIT = ROOT / "calibration" / "rigid_cylinder" / "reference_fit_forced_response.h5"
started = time.perf_counter()

# %% [markdown]
# ## 1. The riser with the fitted tables
#
# The example's config uses the Strouhal lift and a constant CM = 1. Here its lift model
# becomes the `response` model with the fitted Ce (group `lift` of the fit file) and its
# added mass the fitted Ca(A/D, f D / U) (group `added_mass_normal`): the prediction reads
# both, and iterates Ca and the modal frequencies to consistency at the response amplitude.
# The fatigue config is the example's (curve D in seawater with cathodic protection,
# SCF 1.2, DFF 10, 3 mm corrosion allowance), the modal damping ratio 0.005.

# %%
text = (EXAMPLE / "riser.toml").read_text()
assert "added_mass_normal = 1.0" in text and 'model = "strouhal"' in text
text = text.replace("added_mass_normal = 1.0", f'added_mass_normal = "{FIT}"')
text = text.replace('model = "strouhal"', f'model = "response"\nexcitation = "{FIT}"')
config = vivjax.parse_config(text)
model, _ = vivjax.build_model(config)
static = vivjax.solve_statics(model, vivjax.initial_positions(config))
fatigue = vivjax.load_fatigue_config(EXAMPLE / "fatigue.toml")

pred = vivjax.predict_viv(model, static.position, fatigue=fatigue)
k = pred.dominant
res = pred.response
crit = pred.critical
f_dom = float(res["omega"][k]) / (2 * np.pi)
print(f"{len(pred.modes)} candidate modes; dominant: mode {pred.modes[k] + 1} at {f_dom:.3f} Hz")
print(f"peak A/D of the dominant mode {res['ad'][k].max():.3f}")
print(
    f"critical point {crit['arc_length']:.0f} m from the bottom, "
    f"{np.degrees(crit['theta']):.0f} deg; life {crit['life']:.4g} years"
)
print(f"predicted in {time.perf_counter() - started:.0f} s")

# %% [markdown]
# ## 2. Every sensitivity in one reverse pass
#
# `pred.log10_critical_life(c)` is $\log_{10} L$ at the critical point as a jax scalar of
# the coefficients `c` (a pytree: `excitation.values` (1, 4, 7), `added_mass.values`
# (1, 4, 7), `damping_ratio`, `speed_scale`). Its gradient is one reverse pass through the
# Ca iteration, the bisection of each mode's power balance (implicit-function derivative,
# docs/viv.md) and the damage. Central differences of the same function check the
# largest entries: step $h = 10^{-5}$ on an entry of order one, so truncation and
# round-off are both far below the tolerance of $10^{-4}$ relative.

# %%
coef = pred.coefficients
log_life = jax.jit(pred.log10_critical_life)
t0 = time.perf_counter()
grad = jax.jit(jax.grad(pred.log10_critical_life))(coef)
print(f"log10 life {float(log_life(coef)):.4f}; gradient in {time.perf_counter() - t0:.0f} s")

g_ce = np.asarray(grad.excitation.values)[0]  # (A/D, f_hat)
g_ca = np.asarray(grad.added_mass.values)[0]
a_grid = np.asarray(coef.excitation.grids[1])
f_grid = np.asarray(coef.excitation.grids[2])


def central(update, h):
    """(f(x + h) - f(x - h)) / 2h with ``update(c, dx)`` moving one input by dx."""
    return float(log_life(update(coef, h)) - log_life(update(coef, -h))) / (2 * h)


def entry(field, idx):
    def update(c, dx):
        return eqx.tree_at(field, c, field(c).at[idx].add(dx))

    return update


checks = []
for name, g, field in [
    ("Ce", g_ce, lambda c: c.excitation.values),
    ("Ca", g_ca, lambda c: c.added_mass.values),
]:
    for flat in np.argsort(np.abs(g).ravel())[::-1][: 3 if name == "Ce" else 2]:
        i, j = np.unravel_index(flat, g.shape)
        fd = central(entry(field, (0, i, j)), 1e-5)
        checks.append((f"{name}(A/D={a_grid[i]:g}, f_hat={f_grid[j]:g})", g[i, j], fd))
for name, field in [
    ("damping ratio", lambda c: c.damping_ratio),
    ("current scale", lambda c: c.speed_scale),
]:
    fd = central(lambda c, dx, field=field: eqx.tree_at(field, c, field(c) + dx), 1e-6)
    checks.append((name, float(field(grad)), fd))

print(f"{'d log10(life) / d':34s} {'reverse':>12s} {'central':>12s} {'rel. diff':>10s}")
for name, g, fd in checks:
    print(f"{name:34s} {g:12.6g} {fd:12.6g} {abs(g - fd) / abs(fd):10.2e}")
    assert abs(g - fd) <= 1e-4 * abs(fd)

# %% [markdown]
# The damping ratio and the current scale read better as elasticities: the percentage
# change of the life for a one per cent change of the input,
# $\partial \ln L / \partial \ln x = \ln 10 \; x \; \partial \log_{10} L / \partial x$.

# %%
zeta = float(coef.damping_ratio)
e_zeta = np.log(10) * zeta * float(grad.damping_ratio)
e_speed = np.log(10) * float(coef.speed_scale) * float(grad.speed_scale)
print(f"life elasticity to the damping ratio: {e_zeta:.2f}")
print(f"life elasticity to the current speed: {e_speed:.2f}")
ce_values = np.asarray(coef.excitation.values)[0]
ca_values = np.asarray(coef.added_mass.values)[0]
e_ce = np.log(10) * ce_values * g_ce  # d ln L / d ln Ce per entry
e_ca = np.log(10) * ca_values * g_ca
print(f"sum over the Ce entries (all scaled together): {e_ce.sum():.2f}")
print(f"sum over the Ca entries (all scaled together): {e_ca.sum():.2f}")

# %% [markdown]
# ## 3. Where on the tables the life is decided
#
# The maps show $\partial \log_{10} L / \partial C$ for every entry, on the tables' grid.
# The dots are the (A/D, f D / U) of the dominant mode at the segments of its excitation
# zone (where it takes power in): the Ce read there sets that mode's amplitude, so the
# entries around them carry the largest sensitivities. The tables are interpolated by PCHIP
# (docs/tables.md), whose value in an interval depends on the four nearest entries of each
# axis, so an entry also acts one interval beyond the points that read it.

# %%
zone = np.asarray(res["zone"][k]) > 0
ad_zone, f_zone = np.asarray(res["ad"][k])[zone], np.asarray(res["fhat"][k])[zone]
fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
for ax, g, title in [(axes[0], g_ce, "Ce"), (axes[1], g_ca, "Ca")]:
    lim = np.abs(g).max()
    im = ax.pcolormesh(f_grid, a_grid, g, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="nearest")
    ax.plot(f_zone, ad_zone, "k.", ms=4, label="dominant mode, excitation zone")
    for i, a in enumerate(a_grid):
        for j, f in enumerate(f_grid):
            ax.text(f, a, f"{g[i, j]:.2g}", ha="center", va="center", fontsize=7)
    ax.set_xlabel("f D / U")
    ax.set_ylabel("A/D")
    ax.set_title(f"d log10(life) / d {title}")
    fig.colorbar(im, ax=ax)
axes[0].legend(loc="upper right", fontsize=8)
plt.show()

top = np.unravel_index(np.argmax(np.abs(g_ce)), g_ce.shape)
print(
    f"largest Ce sensitivity at A/D = {a_grid[top[0]]:g}, f D / U = {f_grid[top[1]]:g}; "
    f"the zone spans A/D {ad_zone.min():.2f} to {ad_zone.max():.2f}, "
    f"f D / U {f_zone.min():.3f} to {f_zone.max():.3f}"
)
# the most influential Ce entry lies within one grid interval of what the zone reads
i_lo, i_hi = np.searchsorted(a_grid, [ad_zone.min(), ad_zone.max()])
j_lo, j_hi = np.searchsorted(f_grid, [f_zone.min(), f_zone.max()])
assert i_lo - 2 <= top[0] <= i_hi + 1 and j_lo - 2 <= top[1] <= j_hi + 1

# %% [markdown]
# ## 4. The fit's uncertainty, carried to the life
#
# The fit file holds the Gauss-Newton covariance $\Sigma$ of each fitted table
# (docs/calibration.md, "Uncertainty"). To first order the variance of $\log_{10} L$ from
# a table is $g^\top \Sigma\, g$, with $g$ the gradient above. The file keeps a covariance
# per table, not the cross-covariance of Ce and Ca, so the two contributions are given
# separately; their sum would be exact only for uncorrelated estimates. This is the
# uncertainty from the fit's noise alone: the twin campaign's record is noisy synthetic
# data from the same model family, so it says nothing of how well a forced-test table
# transfers to a flexible riser.

# %%
with h5py.File(FIT, "r") as f:
    cov_ce = f["lift/covariance"][()]
    cov_ca = f["added_mass_normal/covariance"][()]
sd_ce = float(np.sqrt(g_ce.ravel() @ cov_ce @ g_ce.ravel()))
sd_ca = float(np.sqrt(g_ca.ravel() @ cov_ca @ g_ca.ravel()))
print(f"sd of log10(life) from the Ce fit: {sd_ce:.3g} (a factor {10**sd_ce:.3f} on the life)")
print(f"sd of log10(life) from the Ca fit: {sd_ca:.3g} (a factor {10**sd_ca:.3f} on the life)")
# for comparison: a damping ratio with a standard deviation of 20 % of its value (an
# illustrative spread, not a published one)
sd_zeta = abs(float(grad.damping_ratio)) * 0.2 * zeta
print(f"sd of log10(life) from a damping ratio of sd 20 %: {sd_zeta:.3g}")
print(f"notebook ran in {time.perf_counter() - started:.0f} s")
