# ruff: noqa: E501
"""vivjax `synchronisation` lift against MoorDyn v2's VIV model on MoorDyn's own VIV test deck.

The riser is MoorDyn's public VIV regression case, `tests/Mooring/viv/viv.txt` with its
`current_profile.txt` (FloatingArrayDesign/MoorDyn, commit 319ff99771cf, test
`tests/viv.cpp`; BSD-3-Clause, (c) the MoorDyn authors). Its title says "From Thorsen Paper
4 uniform current / Catenary riser in a steady flow from validation paper": a 23.71 m cable
of D = 0.024 m, 0.69 kg/m, EA = 6.66e5 N, EI = 10.5 N m2, 100 segments, from an anchor on
the seabed at (-21.0425, 0, -10) to a fixed top at (0, 0, -1), in 10 m of fresh water with a
uniform 0.2 m/s current along +x (in the riser's plane), so the cross-flow is y. The deck is
reproduced below as test data (trailing spaces dropped; the current table regenerated:
50 rows of 0.2 m/s from z = -11 to 0).

Both codes run the same simulated time (``--duration``, default 40 s; the MoorDyn test runs
15 s and says lock-in is complete after 10 s). Statistics are taken over
[--discard, duration] (default 10 s onwards):
- cross-flow RMS displacement of every node about its mean, over D;
- dominant frequency of the cross-flow motion (node of largest RMS) and of the top tension;
- mean and std of the top and bottom (effective) tension, the support forces, and the
  mean total in-line (x) drag from the end tension vectors.

vivjax: the config is written as TOML (`vivjax_viv.toml`), built, then the initial shedding
phases are set to MoorDyn's (2 pi i / N at node i, here 2 pi (j + 1/2) / N at segment
midpoint j, as MoorDyn's internal nodes lie between vivjax's segment midpoints) with
`eqx.tree_at`, because the config only offers random or correlated phases. Run:

    python experiments/viv_moordyn/compare.py [--duration 40] [--discard 10]
    python experiments/viv_moordyn/compare.py --variant fixed_omega   # after the above
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import ClassVar

import jax

jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
RUN = HERE / "run"

D = 0.024
N_SEG = 100
CL, CF, DF = 0.7, 0.18, 0.08  # deck's Cl; MoorDyn's defaults for dF, cF (not in the deck)
DT_OUT = 0.01

# MoorDyn tests/Mooring/viv/viv.txt (commit 319ff99771cf), reproduced as test data.
DECK = """From Thorsen Paper 4 uniform current
Catenary riser in a steady flow from validation paper
---------------------- LINE DICTIONARY -----------------------------------------------------
LineType  Diam    MassDenInAir   EA     cIntDamp     EI       Cd      Ca    CdAx    CaAx   Cl
(-)       (m)       (kg/m)       (N)     (Pa-s)    (N-m^2)    (-)     (-)    (-)     (-)   (-)
cable     0.024      0.69       6.66e5    -1        10.5      1.2     2.0    0.08   0.08   0.7 #
---------------------- POINTS -----------------------------------------------------
Node      Type        X           Y          Z        M       V      CdA   Ca
(-)       (-)        (m)         (m)        (m)      (kg)    (m^3)   (m2)  ()
1       Fixed       -21.0425      0         -10         0       0      0    0
2       Fixed       0           0          -1         0       0      0    0
---------------------- LINES -----------------------------------------------------
Line     LineType   NodeA     NodeB   UnstrLen  NumSegs   Flags/Outputs
(-)       (-)       (-)       (-)       (m)       (-)         (-)
1        cable      1          2        23.71      100        -
---------------------- SOLVER OPTIONS ----------------------------------------
2        writeLog
Rk4      tScheme
0.0001   dtM          - time step to use in mooring integration
1.5e5    kb           - bottom stiffness
1e4      cb           - bottom damping
0.5      FrictionCoefficient  - seabed friction
20000    FricDamp       - Friction damping coefficient
10       WtrDpth       - water depth
1.0      CdScaleIC       - factor by which to scale drag coefficients during dynamic relaxation IC gen. Need to be 1 becasue of simulation with currents
0.001    threshIC      - threshold for IC convergence
2        dtIC
100      TmaxIC        - threshold for IC convergence
1        ICgenDynamic
0.001    dtOut
1000     WtrDnsty
1        Currents
1        disableOutTime
---------------------- need this line ------------------
"""


def current_profile() -> str:
    z = np.linspace(-11.0, 0.0, 50)
    rows = "\n".join(f"{zi:.15g} 0.2 0 0" for zi in z)
    return (
        "MoorDyn steady currents File ----------------------------------\n"
        "Tabulated file with the water currents components\n"
        "z (m), ux (m/s), uy (m/s), uz (m/s)\n" + rows + "\n"
    )


# The same riser for vivjax. Seabed: MoorDyn's kb, cb are per unit area (times d l), vivjax's
# per unit contact length, so k = kb d, c = cb d. MoorDyn's friction is a saturated damper
# (slope mu FricDamp, cap mu N: slip speed N / FricDamp ~ 3e-5 m/s); vivjax's is smoothed
# below friction_velocity, taken 1e-3 m/s to stay non-stiff. cIntDamp = -1 is MoorDyn's
# "damping ratio 1": BA = l0 sqrt(EA m), the same coefficient as vivjax's
# axial_damping_ratio = 1. gravity 9.80665 as MoorDyn.
TOML = f"""
[environment]
water_depth = 10.0
water_density = 1000.0
gravity = 9.80665

[environment.current]
profile = "uniform"
surface_speed = 0.2
heading_deg = 0.0

[environment.seabed]
stiffness = {1.5e5 * D}
damping = {1.0e4 * D}
friction = 0.5
friction_velocity = 1e-3

[riser]
length = 23.71
segments = {N_SEG}
outer_diameter = {D}
mass_per_length = 0.69
axial_stiffness = 6.66e5
bending_stiffness = 10.5
axial_damping_ratio = 1.0

[riser.bottom]
position = [-21.0425, 0.0, -10.0]
condition = "pinned"

[riser.top]
position = [0.0, 0.0, -1.0]
condition = "pinned"

[hydrodynamics]
drag_normal = 1.2
drag_tangential = 0.08
added_mass_normal = 2.0

[hydrodynamics.lift_model]
model = "synchronisation"
cf = {CF}
df = {DF}
cl = {CL}

[simulation]
duration = DURATION
output_interval = {DT_OUT}
solver = "dopri5"
rtol = 1e-6
atol = 1e-8
chunk_outputs = 100
"""


def dominant_frequency(x, dt):
    """Peak of the Hann-windowed, zero-padded spectrum of x (mean removed), Hz."""
    x = np.asarray(x) - np.mean(x)
    n = len(x)
    nfft = 16 * int(2 ** np.ceil(np.log2(n)))
    spec = np.abs(np.fft.rfft(x * np.hanning(n), nfft))
    f = np.fft.rfftfreq(nfft, dt)
    spec[f < 0.1] = 0.0
    return float(f[np.argmax(spec)])


def statistics(t, pos, t_top, t_bot, discard):
    """Common statistics from node positions (nt, nodes, 3) and the end segments' tension
    vectors (nt, 3), each pointing from the end into the line (MoorDyn's T[0] and -T[N-1])."""
    t_top, t_bot = np.asarray(t_top), np.asarray(t_bot)
    keep = t >= discard - 1e-9
    y = pos[keep, :, 1]
    rms = np.sqrt(np.mean((y - y.mean(axis=0)) ** 2, axis=0)) / D
    k = int(np.argmax(rms))
    dt = float(t[1] - t[0])
    # the supports hold the line with -(end tension vectors); they balance the x drag (the
    # end nodes' own half-segment loads, ~1 % of it, left out)
    drag = t_top[keep, 0] + t_bot[keep, 0]
    tt, tb = np.linalg.norm(t_top, axis=-1), np.linalg.norm(t_bot, axis=-1)
    return dict(
        rms_y_over_D=rms.tolist(),
        max_rms_y_over_D=float(rms.max()),
        node_of_max=k,
        mean_rms_y_over_D=float(rms[1:-1].mean()),
        cross_flow_frequency_hz=dominant_frequency(y[:, k], dt),
        top_tension_frequency_hz=dominant_frequency(tt[keep], dt),
        mean_top_tension=float(np.mean(tt[keep])),
        std_top_tension=float(np.std(tt[keep])),
        mean_bottom_tension=float(np.mean(tb[keep])),
        std_bottom_tension=float(np.std(tb[keep])),
        mean_top_support_force=(-np.mean(t_top[keep], axis=0)).tolist(),
        mean_bottom_support_force=(-np.mean(t_bot[keep], axis=0)).tolist(),
        mean_inline_drag=float(np.mean(drag)),
        mean_y=float(np.mean(pos[keep, k, 1])),
    )


def run_moordyn(duration):
    import moordyn

    RUN.mkdir(exist_ok=True)
    (RUN / "viv.txt").write_text(DECK)
    (RUN / "current_profile.txt").write_text(current_profile())
    t0 = time.time()
    s = moordyn.Create(str(RUN / "viv.txt"))
    moordyn.Init(s, [], [])
    line = moordyn.GetLine(s, 1)
    n = moordyn.GetLineNumberNodes(line)
    nt = int(round(duration / DT_OUT))
    pos = np.empty((nt + 1, n, 3))
    tt, tb = np.empty((nt + 1, 3)), np.empty((nt + 1, 3))

    def sample(j):
        pos[j] = [moordyn.GetLineNodePos(line, i) for i in range(n)]
        # end segment tension + internal damping, T[N-1] + Td[N-1] and T[0] + Td[0], each
        # along its segment from node i to i + 1 (MoorDyn's tension is effective tension:
        # buoyancy is a body force)
        tt[j] = -np.asarray(moordyn.GetLineNodeTen(line, n - 1))
        tb[j] = np.asarray(moordyn.GetLineNodeTen(line, 0))

    sample(0)
    t = 0.0
    for j in range(1, nt + 1):
        moordyn.Step(s, [], [], t, DT_OUT)
        t = j * DT_OUT
        sample(j)
    moordyn.Close(s)
    times = np.arange(nt + 1) * DT_OUT
    return times, pos, tt, tb, time.time() - t0


def fixed_omega_lift(model, omega):
    """A copy of vivjax's SynchronisationLift with the cross-flow phase estimated at a fixed
    angular frequency omega (here MoorDyn's response frequency) instead of
    omega_hat = 2 pi cF U / D: phi_y = atan2(-y'' / omega, y'). A sensitivity test only."""
    from vivjax import AbstractLiftModel

    def dynamic_pressure_area(flow):
        """0.5 rho D l |u_n|^2 (N), the scale of the lift (as vivjax's lift models)."""
        return 0.5 * flow.water_density * flow.diameter * flow.wetted_length * flow.normal_speed**2

    def cross_flow(flow, vector):
        """The component of a per-segment vector along the lift direction."""
        return jnp.sum(vector * flow.lift_direction, axis=-1)

    class FixedOmegaSync(AbstractLiftModel):
        cf: jax.Array
        df: jax.Array
        cl: jax.Array
        initial_phase: jax.Array
        omega: float
        n_states: ClassVar[int] = 1

        def initial_state(self, n_segments):
            return self.initial_phase[:, None]

        def force(self, state, flow):
            mag = dynamic_pressure_area(flow) * self.cl * jnp.cos(state[:, 0])
            return mag[:, None] * flow.lift_direction

        def state_rate(self, state, flow, structure_acceleration):
            phi = state[:, 0]
            scale = 2.0 * jnp.pi * flow.normal_speed / flow.diameter
            yd = cross_flow(flow, flow.structure_velocity)
            ydd = cross_flow(flow, structure_acceleration)
            s, c = -ydd / self.omega, yd
            moving = s * s + c * c > 0
            phi_y = jnp.arctan2(jnp.where(moving, s, 0.0), jnp.where(moving, c, 1.0))
            pull = jnp.where(moving, jnp.sin(phi_y - phi), 0.0)
            return (scale * (self.cf + self.df * pull))[:, None]

    lm = model.lift_model
    new = FixedOmegaSync(
        cf=lm.cf, df=lm.df, cl=lm.cl, initial_phase=lm.initial_phase, omega=float(omega)
    )
    return eqx.tree_at(lambda m: m.lift_model, model, new)


def run_vivjax(duration, variant="moordyn_phases"):
    from vivjax import (
        batched_dynamic_results,
        build_model,
        initial_positions,
        initial_state,
        parse_config,
        simulate,
        solve_statics,
    )

    text = TOML.replace("DURATION", repr(float(duration)))
    (HERE / "vivjax_viv.toml").write_text(text)
    t0 = time.time()
    config = parse_config(text)
    model, st = build_model(config)
    # MoorDyn: phi = 2 pi i / N at internal node i; vivjax: per segment midpoint
    phase = 2.0 * np.pi * (np.arange(N_SEG) + 0.5) / N_SEG
    if variant != "random":  # "random": the config's seeded random phases (seed 0)
        model = eqx.tree_at(lambda m: m.lift_model.initial_phase, model, jnp.asarray(phase))
    if variant == "fixed_omega":
        model = fixed_omega_lift(model, 2.0 * np.pi * 1.04)
    sol = solve_statics(
        model,
        initial_positions(config),
        tolerance=st.statics_tolerance,
        max_iterations=st.statics_max_iterations,
        load_steps=st.statics_load_steps,
    )
    y0 = initial_state(model, jnp.asarray(sol.position))
    traj = simulate(
        model,
        y0,
        duration,
        st.output_interval,
        solver=st.solver,
        rtol=st.rtol,
        atol=st.atol,
        chunk_outputs=st.chunk_outputs,
        progress=False,
    )
    times = np.concatenate([[0.0], traj.time])
    pos = np.concatenate([np.asarray(y0.position)[None], traj.position])
    vel = np.concatenate([np.asarray(y0.velocity)[None], traj.velocity])
    lift = np.concatenate([np.asarray(y0.lift)[None], traj.lift])
    q = batched_dynamic_results(
        model, jnp.asarray(times), jnp.asarray(pos), jnp.asarray(vel), jnp.asarray(lift)
    )
    # effective tension (wall tension + p_o A_o: vivjax applies buoyancy as pressure, so its
    # wall tension is ~44 N below MoorDyn's tension here), along the end segments
    te = np.asarray(q["effective_tension"])
    e_top = pos[:, -1] - pos[:, -2]
    e_bot = pos[:, 1] - pos[:, 0]
    e_top /= np.linalg.norm(e_top, axis=-1, keepdims=True)
    e_bot /= np.linalg.norm(e_bot, axis=-1, keepdims=True)
    return (
        times,
        pos,
        -te[:, -1, None] * e_top,
        te[:, 0, None] * e_bot,
        time.time() - t0,
        traj.steps,
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=40.0)
    ap.add_argument("--discard", type=float, default=10.0)
    ap.add_argument("--skip-vivjax", action="store_true")
    ap.add_argument(
        "--variant",
        choices=["random", "fixed_omega"],
        default=None,
        help="only a vivjax sensitivity run, compared with the MoorDyn numbers "
        "in results.json; written to results_<variant>.json",
    )
    args = ap.parse_args()
    if args.variant:
        *vj, vj_wall, steps = run_vivjax(args.duration, args.variant)
        base = json.loads((HERE / "results.json").read_text())
        r = statistics(*vj, args.discard)
        r.update(
            wall_s=vj_wall,
            solver_steps=steps,
            duration_s=args.duration,
            window_s=[args.discard, args.duration],
        )
        md = base["moordyn"]
        r["ratio_vivjax_over_moordyn"] = {
            k: r[k] / md[k]
            for k, v in r.items()
            if isinstance(v, float) and k in md and md[k] != 0 and k not in ("wall_s", "mean_y")
        }
        (HERE / f"results_{args.variant}.json").write_text(json.dumps(r, indent=1))
        print(
            args.variant, json.dumps({k: v for k, v in r.items() if k != "rms_y_over_D"}, indent=1)
        )
        return

    out = dict(
        deck="FloatingArrayDesign/MoorDyn tests/Mooring/viv/viv.txt @ 319ff99771cf",
        duration_s=args.duration,
        window_s=[args.discard, args.duration],
        cl=CL,
        cf=CF,
        df=DF,
        diameter=D,
        current=0.2,
        shedding_frequency_cf_U_over_D_hz=CF * 0.2 / D,
        moordyn_test_target_cf_frequency_hz=1.04,
    )

    *md, md_wall = run_moordyn(args.duration)
    out["moordyn"] = statistics(*md, args.discard)
    out["moordyn"]["wall_s"] = md_wall
    import moordyn

    out["moordyn"]["version"] = getattr(moordyn, "__version__", "2.x")
    np.savez_compressed(
        RUN / "moordyn_y.npz",
        t=md[0],
        y=md[1][:, :, 1],
        x=md[1][:, :, 0],
        z=md[1][:, :, 2],
        top=md[2],
    )
    print(f"MoorDyn: {md_wall:.0f} s wall", flush=True)

    if not args.skip_vivjax:
        *vj, vj_wall, steps = run_vivjax(args.duration)
        out["vivjax"] = statistics(*vj, args.discard)
        out["vivjax"]["wall_s"] = vj_wall
        out["vivjax"]["solver_steps"] = steps
        np.savez_compressed(
            RUN / "vivjax_y.npz",
            t=vj[0],
            y=vj[1][:, :, 1],
            x=vj[1][:, :, 0],
            z=vj[1][:, :, 2],
            top=vj[2],
        )
        print(f"vivjax: {vj_wall:.0f} s wall, {steps} steps", flush=True)
        scalar = [
            k
            for k, v in out["vivjax"].items()
            if isinstance(v, float) and k not in ("wall_s", "mean_y")
        ]
        out["ratio_vivjax_over_moordyn"] = {
            k: out["vivjax"][k] / out["moordyn"][k] for k in scalar if out["moordyn"][k] != 0
        }
        md_rms = np.asarray(out["moordyn"]["rms_y_over_D"])
        vj_rms = np.asarray(out["vivjax"]["rms_y_over_D"])
        out["ratio_vivjax_over_moordyn"]["rms_y_profile_l2"] = float(
            np.linalg.norm(vj_rms) / np.linalg.norm(md_rms)
        )

    (HERE / "results.json").write_text(json.dumps(out, indent=1))
    for code in ("moordyn", "vivjax"):
        if code not in out:
            continue
        r = out[code]
        prof = np.asarray(r["rms_y_over_D"])
        print(
            f"\n{code}: max RMS y/D {r['max_rms_y_over_D']:.4f} at node {r['node_of_max']}, "
            f"mean {r['mean_rms_y_over_D']:.4f}; f_y {r['cross_flow_frequency_hz']:.3f} Hz, "
            f"f_T {r['top_tension_frequency_hz']:.3f} Hz; top T {r['mean_top_tension']:.3f} "
            f"(std {r['std_top_tension']:.4f}) N, bottom T {r['mean_bottom_tension']:.3f} N, "
            f"in-line drag {r['mean_inline_drag']:.3f} N (std T top {r['std_top_tension']:.3f}, "
            f"bottom {r['std_bottom_tension']:.3f} N)"
        )
        print("  RMS y/D at nodes 0,5,..,100:", np.round(prof[::5], 3).tolist())
    if "ratio_vivjax_over_moordyn" in out:
        print("\nvivjax / MoorDyn:", json.dumps(out["ratio_vivjax_over_moordyn"], indent=1))


if __name__ == "__main__":
    main()
