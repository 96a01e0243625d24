"""What ``vivjax viv`` writes and prints: the prediction's file and its summary.

The command itself is :mod:`vivjax._cli.viv`. The model config is that of ``vivjax run``:
statics, the wet modes, then
:func:`vivjax.viv._predict.predict_viv` with the config's response lift model's
``excitation`` table (the built-in ``"synthetic"`` for any other lift model) and the
fatigue config of ``vivjax post``. The modal structural damping ratio is ``--damping-ratio``,
else ``riser.damping.modal`` where the config has it, else 0.005. The output (default
``CONFIG stem + .viv.h5`` in the current folder) is checked before any work (not a folder,
not an input) and written atomically; every dataset has a ``units`` attribute, arc lengths
are its dimension scales. Layout: docs/viv.md.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

UNITS = {
    "frequency": ("Hz", "response frequency of the mode (added mass at its amplitude)"),
    "frequency_rest": ("Hz", "wet natural frequency at rest (solve_modes)"),
    "mode_index": ("1", "index of the mode in the list of solve_modes (0 = lowest)"),
    "amplitude": ("m", "modal amplitude A: largest displacement amplitude in its direction"),
    "peak_ad": ("1", "largest amplitude A/D along the riser"),
    "status": ("1", "0 no response, 1 power balance solved, 2 capped at Ce's largest A/D"),
    "power_in": ("W", "power input over the excitation zone"),
    "power_out": ("W", "power dissipated: fluid damping outside the zone + structural"),
    "power_ratio": ("1", "power input over the largest power input of the modes"),
    "time_fraction": ("1", "fraction of the time the mode responds (competition rule)"),
    "cross_flow_share": ("1", "share of the modal mass moving cross-flow (in-line in /inline)"),
}


def _put(g, name, data, units, long_name, scale=None):
    ds = g.create_dataset(name, data=np.asarray(data))
    ds.attrs["units"] = units
    ds.attrs["long_name"] = long_name
    if scale is not None:
        ds.dims[len(ds.shape) - 1 if scale[0] == -1 else scale[0]].attach_scale(scale[1])
    return ds


def _put_lives(g, life_pt, joints, critical, problem, critical_what: str) -> None:
    """The life along the riser (the shortest around each section), the critical point and
    the fatigue settings, in group ``g`` of a result file."""
    _put(g, "life", life_pt.min(axis=-1), "year", "shortest life around the section", (0, joints))
    _put(g, "critical_arc_length", critical["arc_length"], "m", "critical joint")
    _put(g, "critical_angle", critical["theta"], "rad", "critical point's angle")
    _put(g, "critical_life", critical["life"], "year", critical_what)
    _put(g, "dff", problem.dff, "1", "design fatigue factor")
    _put(g, "scf", problem.scf, "1", "stress concentration factor")
    _put(g, "thickness", problem.thickness, "m", "S-N thickness")
    g.attrs["sn_curve"] = problem.curve.name
    g.attrs["sn_environment"] = problem.curve.environment


def _put_modes(m, pred, s) -> None:
    """The candidate modes of ``pred`` in group ``m`` (``s`` the segments' scale)."""
    res = pred.response
    freq = res["omega"] / (2 * np.pi)
    values = dict(
        frequency=freq,
        frequency_rest=pred.frequency_rest,
        mode_index=pred.modes,
        amplitude=res["amplitude"],
        peak_ad=res["ad"].max(axis=-1, initial=0.0),
        status=res["status"],
        power_in=res["power_in"],
        power_out=res["power_out"],
        power_ratio=res["power_ratio"],
        time_fraction=res["time_fraction"],
        cross_flow_share=pred.cross_flow_share,
    )
    for name, v in values.items():
        _put(m, name, v, *UNITS[name])
    _put(m, "ad", res["ad"], "1", "amplitude A/D of each mode at its amplitude", (1, s))
    _put(
        m,
        "excitation_zone",
        res["zone"].astype(np.int8),
        "1",
        "1 where Ce(A/D, f D / U) > 0 at the mode's amplitude",
        (1, s),
    )
    _put(m, "reduced_frequency", res["fhat"], "1", "f D / U of the mode", (1, s))


def write_viv(path: Path, pred, config_text: str = "") -> None:
    """The prediction as HDF5 (layout in docs/viv.md), atomically."""
    import h5py

    from vivjax._io.files import atomic_write
    from vivjax._version import __version__

    res = pred.response

    def write(tmp):
        with h5py.File(tmp, "w") as f:
            f.attrs["vivjax_version"] = __version__
            f.attrs["config"] = config_text
            for k, v in pred.settings.items():
                f.attrs[k] = v
            f.attrs["excitation_source"] = pred.excitation_source
            f.attrs["dominant_mode"] = -1 if pred.dominant is None else int(pred.dominant)
            s = _put(
                f,
                "arc_length_segments",
                pred.arc_segments,
                "m",
                "unstretched arc length of the segment midpoints from the bottom end",
            )
            s.make_scale("arc_length_segments")
            j = _put(
                f,
                "arc_length_joints",
                pred.arc_joints,
                "m",
                "unstretched arc length of the joints from the bottom end",
            )
            j.make_scale("arc_length_joints")
            th = _put(
                f,
                "theta",
                pred.theta,
                "rad",
                "angle around the section from e1 towards e2 (as vivjax post)",
            )
            th.make_scale("theta")
            _put(
                f,
                "current_speed",
                pred.speed,
                "m/s",
                "normal current speed at full current",
                (0, s),
            )
            _put_modes(f.create_group("modes"), pred, s)
            if pred.inline is not None:
                il = f.create_group("inline")
                il.attrs["excitation_source"] = pred.inline.excitation_source
                il.attrs["dominant_mode"] = (
                    -1 if pred.inline.dominant is None else int(pred.inline.dominant)
                )
                _put_modes(il.create_group("modes"), pred.inline, s)
                ir = il.create_group("response")
                _put(ir, "rms_ad", pred.inline.response["rms_ad"], "1", "RMS in-line A/D", (0, s))
                _put(
                    ir,
                    "rms_curvature",
                    pred.inline.response["rms_curvature"],
                    "1/m",
                    "RMS curvature of the in-line response",
                    (0, j),
                )
            r = f.create_group("response")
            _put(r, "rms_ad", res["rms_ad"], "1", "RMS cross-flow A/D", (0, s))
            _put(r, "rms_curvature", res["rms_curvature"], "1/m", "RMS curvature", (0, j))
            st = _put(
                r,
                "stress_range",
                2 * np.sqrt(2) * res["stress_rms"],
                "Pa",
                "2 sqrt(2) x RMS bending stress (with SCF): the range of a sinusoid of that RMS",
                (0, j),
            )
            st.dims[1].attach_scale(th)
            if "damage_per_year" in res:
                g = f.create_group("fatigue")
                dpy = pred.damage_per_year  # cross-flow, plus in-line with pred.inline
                with np.errstate(divide="ignore"):
                    life_pt = np.where(dpy > 0, 1.0 / (pred.problem.dff * dpy), np.inf)
                for name, data, units, what in (
                    ("damage_per_year", dpy, "1/year", "narrow-band damage per year"),
                    ("life_per_point", life_pt, "year", "fatigue life with the DFF"),
                ):
                    ds = _put(g, name, data, units, what, (0, j))
                    ds.dims[1].attach_scale(th)
                _put_lives(g, life_pt, j, pred.critical, pred.problem, "life at the critical point")

    atomic_write(path, write)


def summary_lines(pred) -> list[str]:
    """The one-screen summary: dominant mode, frequency, peak A/D, critical location, life."""
    res = pred.response
    lines = [
        f"excitation band (Ce > 0 at A/D = 0): f D / U = {pred.band[0]:.3g} to {pred.band[1]:.3g}"
        f"; {len(pred.modes)} candidate cross-flow mode(s); competition "
        f"{pred.settings['competition']}; structural damping ratio "
        f"{pred.settings['structural_damping_ratio']:g}"
    ]
    if pred.dominant is None:
        lines.append("no cross-flow mode responds")
        lines.extend(_critical_lines(pred))
        return lines
    k = pred.dominant
    f = res["omega"][k] / (2 * np.pi)
    p = np.cumsum(res["power_in_segment"][k])
    lo, hi = np.searchsorted(p, [0.05 * p[-1], 0.95 * p[-1]])
    hi = min(hi, p.size - 1)
    zone_length = float(np.sum(np.asarray(pred.problem.segments.length) * res["zone"][k]))
    lines.append(
        f"dominant mode: {int(pred.modes[k]) + 1} of the modes ({f:.4g} Hz; "
        f"{pred.frequency_rest[k]:.4g} Hz at rest), peak A/D {res['ad'][k].max():.3g}; "
        f"excitation zone (Ce > 0) {zone_length:.4g} m of the riser, 90 % of the power input "
        f"between arc lengths {pred.arc_segments[lo]:.6g} and {pred.arc_segments[hi]:.6g} m"
        + (" (capped at the table's largest A/D)" if res["status"][k] == 2 else "")
    )
    share = np.flatnonzero(res["time_fraction"] > 0)
    if len(share) > 1:
        parts = ", ".join(
            f"{int(pred.modes[i]) + 1} ({res['time_fraction'][i]:.2f})" for i in share
        )
        lines.append(f"time sharing: modes (time fraction) {parts}")
    i = int(np.argmax(res["rms_ad"]))
    lines.append(
        f"largest RMS A/D {res['rms_ad'][i]:.3g} at arc length {pred.arc_segments[i]:.6g} m"
    )
    lines.extend(_critical_lines(pred))
    return lines


def _inline_lines(pred) -> list[str]:
    il = pred.inline
    res = il.response
    lines = [
        f"in-line: excitation band (Ce_IL > 0 at A/D = 0): f D / U = {il.band[0]:.3g} to "
        f"{il.band[1]:.3g}; {len(il.modes)} candidate in-line mode(s)"
    ]
    if il.dominant is None:
        lines.append("in-line: no mode responds")
        return lines
    k = il.dominant
    lines.append(
        f"in-line dominant mode: {int(il.modes[k]) + 1} of the modes "
        f"({res['omega'][k] / (2 * np.pi):.4g} Hz), peak A/D {res['ad'][k].max():.3g}"
        + (" (capped at the table's largest A/D)" if res["status"][k] == 2 else "")
    )
    return lines


def _critical_lines(pred) -> list[str]:
    lines = [] if pred.inline is None else _inline_lines(pred)
    c = pred.critical
    if c is None:
        lines.append("no fatigue config (--fatigue): no damage or life")
        return lines
    life = "infinite" if not math.isfinite(c["life"]) else f"{c['life']:.4g} years"
    pc = pred.problem
    what = "narrow band" if pred.inline is None else "narrow band, cross-flow + in-line damage"
    lines.append(
        f"critical location: arc length {c['arc_length']:.6g} m from the bottom, angle "
        f"{math.degrees(c['theta']):.4g} deg; fatigue life {life} (DFF {pc.dff:g}, "
        f"curve {pc.curve.name} {pc.curve.environment}, {what})"
    )
    return lines


def write_viv_profiles(path: Path, sweep, config_text: str = "") -> None:
    """The prediction over current profiles as HDF5 (layout in docs/viv.md), atomically."""
    import h5py

    from vivjax._io.files import atomic_write
    from vivjax._version import __version__

    res = sweep.response
    n = sweep.probability.size
    live = sweep.dominant >= 0
    pick = np.where(live, sweep.dominant, 0)
    rows = np.arange(n)
    has_modes = res["amplitude"].shape[-1] > 0
    dominant_index = np.where(live, sweep.modes[pick] if has_modes else -1, -1)
    freq = np.where(live, res["omega"][rows, pick] / (2 * np.pi) if has_modes else 0.0, 0.0)
    peak = np.where(live, res["ad"].max(axis=2, initial=0.0)[rows, pick] if has_modes else 0.0, 0.0)

    def write(tmp):
        with h5py.File(tmp, "w") as f:
            f.attrs["vivjax_version"] = __version__
            f.attrs["config"] = config_text
            for k, v in sweep.settings.items():
                f.attrs[k] = v
            f.attrs["excitation_source"] = sweep.excitation_source
            s = _put(
                f,
                "arc_length_segments",
                sweep.arc_segments,
                "m",
                "unstretched arc length of the segment midpoints from the bottom end",
            )
            s.make_scale("arc_length_segments")
            j = _put(
                f,
                "arc_length_joints",
                sweep.arc_joints,
                "m",
                "unstretched arc length of the joints from the bottom end",
            )
            j.make_scale("arc_length_joints")
            th = _put(f, "theta", sweep.theta, "rad", "angle around the section (as vivjax post)")
            th.make_scale("theta")
            m = f.create_group("modes")
            _put(m, "mode_index", sweep.modes, *UNITS["mode_index"])
            _put(m, "frequency_rest", sweep.frequency_rest, *UNITS["frequency_rest"])
            g = f.create_group("profiles")
            g.attrs["names"] = [str(x) for x in sweep.names]
            _put(g, "probability", sweep.probability, "1", "probability of the profile")
            _put(
                g,
                "current_speed",
                sweep.speed,
                "m/s",
                "normal current speed at full current",
                (1, s),
            )
            _put(
                g,
                "active",
                sweep.active.astype(np.int8),
                "1",
                "1 where the mode (of /modes) is a candidate of the profile",
            )
            _put(
                g,
                "dominant_mode",
                dominant_index,
                "1",
                "index in the list of solve_modes of the mode of largest power input (-1: none)",
            )
            _put(g, "frequency", freq, "Hz", "response frequency of the dominant mode (0: none)")
            _put(g, "peak_ad", peak, "1", "largest amplitude A/D of the dominant mode (0: none)")
            _put(g, "rms_ad", res["rms_ad"], "1", "RMS cross-flow A/D", (1, s))
            _put(g, "amplitude", res["amplitude"], *UNITS["amplitude"])
            _put(g, "time_fraction", res["time_fraction"], *UNITS["time_fraction"])
            if sweep.damage_per_year is not None:
                dpy = res["damage_per_year"]
                d = _put(g, "damage_per_year", dpy, "1/year", "narrow-band damage per year", (1, j))
                d.dims[2].attach_scale(th)
                _put(g, "critical_life", sweep.critical_life, "year", "life at its critical point")
                _put(g, "critical_arc_length", sweep.critical_arc_length, "m", "critical joint")
                _put(g, "critical_angle", sweep.critical_theta, "rad", "critical point's angle")
                lt = f.create_group("long_term")
                comb = sweep.damage_per_year
                with np.errstate(divide="ignore"):
                    life_pt = np.where(comb > 0, 1.0 / (sweep.problem.dff * comb), np.inf)
                d = _put(
                    lt,
                    "damage_per_year",
                    comb,
                    "1/year",
                    "probability-weighted sum of the profiles' damage per year (Miner)",
                    (0, j),
                )
                d.dims[1].attach_scale(th)
                d = _put(
                    lt, "life_per_point", life_pt, "year", "long-term life with the DFF", (0, j)
                )
                d.dims[1].attach_scale(th)
                what = "long-term life at the critical point"
                _put_lives(lt, life_pt, j, sweep.critical, sweep.problem, what)

    atomic_write(path, write)


def profiles_summary_lines(sweep, rows: int = 12) -> list[str]:
    """One screen: per profile (the ``rows`` of largest share of the long-term damage)
    dominant mode, frequency, peak A/D and life; then the long-term damage and life."""
    res = sweep.response
    n = sweep.probability.size
    lines = [
        f"{n} current profile(s), one static state and one set of wet modes; "
        f"{len(sweep.modes)} candidate cross-flow mode(s) over all profiles; competition "
        f"{sweep.settings['competition']}; structural damping ratio "
        f"{sweep.settings['structural_damping_ratio']:g}"
    ]
    dpy = res.get("damage_per_year")
    share = None
    if dpy is not None:
        worst = np.asarray(sweep.damage_per_year)
        jj, qq = np.unravel_index(int(np.argmax(worst)), worst.shape)
        part = sweep.probability * dpy[:, jj, qq]
        total = part.sum()
        share = part / total if total > 0 else np.zeros(n)
    order = np.argsort(-share if share is not None else -sweep.probability, kind="stable")
    lines.append(
        f"{'profile':<16} {'prob.':>8} {'mode':>5} {'f (Hz)':>8} {'peak A/D':>9} "
        f"{'life (years)':>13} {'share of D':>10}"
    )
    for i in order[:rows]:
        k = int(sweep.dominant[i])
        mode = "-" if k < 0 else str(int(sweep.modes[k]) + 1)
        f = "-" if k < 0 else f"{res['omega'][i, k] / (2 * np.pi):.4g}"
        peak = 0.0 if k < 0 else float(res["ad"][i, k].max(initial=0.0))
        life = "-" if sweep.critical_life is None else f"{sweep.critical_life[i]:.4g}"
        sh = "-" if share is None else f"{share[i]:.3g}"
        lines.append(
            f"{str(sweep.names[i])[:16]:<16} {sweep.probability[i]:>8.4g} {mode:>5} {f:>8} "
            f"{peak:>9.3g} {life:>13} {sh:>10}"
        )
    if n > rows:
        lines.append(f"... {n - rows} more profile(s) in the output file")
    c = sweep.critical
    if c is None:
        lines.append("no fatigue config (--fatigue): no damage or life")
    else:
        life = "infinite" if not math.isfinite(c["life"]) else f"{c['life']:.4g} years"
        pc = sweep.problem
        lines.append(
            f"long-term (probability-weighted Miner sum): critical location arc length "
            f"{c['arc_length']:.6g} m from the bottom, angle {math.degrees(c['theta']):.4g} "
            f"deg; damage {c['damage_per_year']:.4g} per year; fatigue life {life} "
            f"(DFF {pc.dff:g}, curve {pc.curve.name} {pc.curve.environment}, narrow band)"
        )
    return lines


def config_profiles(config, model):
    """(currents, probabilities, names) of the config's [[viv.profiles]]: a ``scale``
    times the config's current table, or ``depths`` and ``speeds`` towards
    ``environment.current.heading_deg``, each with the config's ramp."""
    import jax.numpy as jnp

    from vivjax._physics.current import DepthProfileCurrent

    cur_cfg = config.data["environment"]["current"]
    base = model.environment.current
    heading = math.radians(cur_cfg["heading_deg"])
    ramp = float(cur_cfg["ramp"])
    currents, prob, names = [], [], []
    for i, p in enumerate(config.data["viv"]["profiles"]):
        if p["scale"] is not None:
            if isinstance(base, DepthProfileCurrent):
                cur = DepthProfileCurrent(
                    depths=base.depths,
                    speeds=p["scale"] * base.speeds,
                    headings=base.headings,
                    ramp=base.ramp,
                )
            else:  # no current: every scale gives still water
                cur = DepthProfileCurrent(
                    depths=jnp.zeros(1),
                    speeds=jnp.zeros(1),
                    headings=jnp.full(1, heading),
                    ramp=jnp.asarray(ramp),
                )
        else:
            d = np.asarray(p["depths"], dtype=float)
            cur = DepthProfileCurrent(
                depths=jnp.asarray(d),
                speeds=jnp.asarray(p["speeds"], dtype=float),
                headings=jnp.full(d.size, heading),
                ramp=jnp.asarray(ramp),
            )
        currents.append(cur)
        prob.append(p["probability"])
        names.append(
            p["name"] or (f"scale {p['scale']:g}" if p["scale"] is not None else f"profile {i}")
        )
    return currents, prob, names
