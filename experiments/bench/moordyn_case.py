# ruff: noqa: E501
"""The benchmark riser in MoorDyn (C++ lumped-mass line model, ``pip install moordyn``).

Writes a MoorDyn v2 input file for the line of :mod:`common` (same EA, EI, mass per length
with the contents, diameter, CD, CA, seabed, no current) with a fixed anchor point and a
coupled fairlead point, and runs it through the ``moordyn`` Python package: the fairlead
follows the same harmonic surge as vivjax's ``HarmonicMotion`` (ramped), given to MoorDyn
once per coupling step as the position at the step start and the secant velocity, so the
fairlead is exactly on the law at every step end.

Comparing end forces: the force MoorDyn returns for a coupled point is Fnet of the line's
end node: the top segment's tension plus the end node's half-segment weight, buoyancy,
drag and seabed force, without the end node's inertia. vivjax's ``reaction_top`` is the
support's force on the riser, (M a - F) on the prescribed rows, so

    reaction_top (vivjax)  ~  -F_coupled (MoorDyn) + M_end a_top

MoorDyn's ``FairTen`` / ``GetLineFairTen`` output is the top segment's tension alone, which
leaves out the end node's half-segment weight (about 1% low at 50 segments).

Time step: MoorDyn's default CFL-based step is unstable on this riser; ``dtM`` is set
explicitly. At 12.9 ms (l0 sqrt(m / EA) at 50 segments) RK2 blows up here within a second
(RK2 amplifies undamped oscillations at any step); RK4 at :func:`stable_dt` is used instead.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from common import bench_config, line_properties, surge_kinematics

try:
    import moordyn
except ImportError as err:  # pragma: no cover
    raise SystemExit("pip install moordyn (the optional extra .[bench])") from err


def stable_dt(n_segments: int) -> float:
    """dtM for RK4: 0.98 l0 sqrt(m / EA) (12.6 ms at 50 segments), scaled with l0; about 0.7
    of RK4's stability limit (18 ms at 50 segments, measured). RK2, MoorDyn's default, is
    unstable on this undamped line at any step (see docs/benchmarks.md)."""
    return 0.98 * 12.9e-3 * (50.0 / n_segments)


def write_input(
    path: Path,
    props: dict,
    dtm: float,
    tscheme: str = "RK4",
    thresh_ic: float = 1e-6,
    tmax_ic: float = 600.0,
) -> Path:
    """Write a MoorDyn v2 input file for the benchmark line."""
    p = props
    bx, by, bz = p["bottom"]
    tx, ty, tz = p["top"]
    text = f"""--------------------- MoorDyn Input File ------------------------------------
vivjax benchmark: {p["length"]:g} m riser, {p["segments"]} segments
---------------------- LINE TYPES ----------------------------------------------------------
TypeName   Diam    Mass/m     EA     BA/-zeta    EI    Cd     Ca     CdAx    CaAx
(name)     (m)     (kg/m)     (N)    (N-s/-)  (N-m^2)  (-)    (-)    (-)     (-)
riser  {p["diameter"]!r}  {p["mass_per_length"]!r}  {p["ea"]!r}  {p["ba"]!r}  {p["ei"]!r}  {p["cd"]!r}  {p["ca"]!r}  {p["cdt"]!r}  0.0
---------------------- POINTS ---------------------------------------
ID   Attachment  X       Y     Z      Mass   Volume  CdA    Ca
(#)   (word/ID) (m)     (m)   (m)    (kg)   (m^3)   (m^2)  (-)
1     Fixed   {bx!r}  {by!r}  {bz!r}  0  0  0  0
2     Coupled {tx!r}  {ty!r}  {tz!r}  0  0  0  0
---------------------- LINES --------------------------------------
ID   LineType   AttachA  AttachB  UnstrLen  NumSegs  LineOutputs
(#)  (name)     (#)      (#)      (m)       (-)      (-)
1    riser      1        2        {p["length"]!r}   {p["segments"]}   -
---------------------- OPTIONS -----------------------------------------
0              writeLog
{dtm!r}        dtM
{tscheme}      tScheme
{p["g"]!r}     g
{p["rho"]!r}   rho
{p["depth"]!r} WtrDpth
{p["kbot"]!r}  kBot
{p["cbot"]!r}  cBot
{thresh_ic!r}  threshIC
{tmax_ic!r}    TmaxIC
1              disableOutput
1              disableOutTime
------------------------- OUTPUTS --------------------------------
FairTen1
--------------------- need this line ------------------
"""
    path.write_text(text)
    return path


@contextlib.contextmanager
def quiet_fd(fd: int = 1):
    """Send what C code writes to ``fd`` (MoorDyn's banner and set-up report) to /dev/null."""
    import sys

    sys.stdout.flush()
    saved = os.dup(fd)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, fd)
    try:
        yield
    finally:
        os.dup2(saved, fd)
        os.close(null)
        os.close(saved)


class MoorDynCase:
    """One MoorDyn system for the benchmark line; ``statics`` on creation."""

    def __init__(
        self,
        n_segments: int = 50,
        cd: float | None = None,
        dtm: float | None = None,
        tscheme: str = "RK4",
        workdir: Path | None = None,
        **deck,
    ):
        self.data = bench_config(n_segments=n_segments, cd=cd, **deck).data
        self.props = line_properties(self.data)
        self.n = n_segments
        self.dtm = stable_dt(n_segments) if dtm is None else dtm
        self.workdir = Path(workdir or tempfile.mkdtemp(prefix="md_bench_"))
        self.file = write_input(
            self.workdir / f"riser_{n_segments}.dat", self.props, self.dtm, tscheme
        )
        self.top0 = np.asarray(self.props["top"], dtype=float)
        cwd = os.getcwd()
        os.chdir(self.workdir)  # MoorDyn writes its outputs next to the working directory
        try:
            with quiet_fd():
                self.system = moordyn.Create(str(self.file))
                moordyn.SetVerbosity(self.system, moordyn.LEVEL_ERR)
                t = time.perf_counter()
                err = moordyn.Init(self.system, self.top0.tolist(), [0.0, 0.0, 0.0])
                self.statics_time = time.perf_counter() - t
        finally:
            os.chdir(cwd)
        if err != 0:
            raise RuntimeError(f"MoorDyn Init failed with error {err}")
        self.line = moordyn.GetLine(self.system, 1)
        self.point = moordyn.GetPoint(self.system, 2)
        self.t = 0.0

    def node_positions(self) -> np.ndarray:
        return np.array([moordyn.GetLineNodePos(self.line, i) for i in range(self.n + 1)])

    def end_mass(self) -> np.ndarray:
        return np.asarray(moordyn.GetLineNodeM(self.line, self.n))

    def coupled_force(self) -> np.ndarray:
        return np.asarray(moordyn.GetPointForce(self.point))

    def fair_tension(self) -> float:
        return float(moordyn.GetLineFairTen(self.line))

    def top_reaction(self, acc_top) -> np.ndarray:
        """Support force on the riser at the top, comparable with vivjax's reaction_top."""
        return -self.coupled_force() + self.end_mass() @ np.asarray(acc_top)

    def run(self, duration: float, output_interval: float, coupling_dt: float | None = None):
        """Prescribed surge from the current time; returns times, top reactions (nt, 3),
        fair tensions (nt,), wall time (s) of the stepping loop alone."""
        dt = self.dtm if coupling_dt is None else coupling_dt
        n_steps = int(round(duration / dt))
        every = max(1, int(round(output_interval / dt)))
        t_out, react, fairten = [], [], []
        t0 = self.t
        x = self.top0.copy()
        wall = 0.0
        for k in range(n_steps):
            ta = t0 + k * dt
            tb = ta + dt
            da = surge_kinematics(ta)[0]
            db = surge_kinematics(tb)[0]
            pos = [self.top0[0] + float(da), self.top0[1], self.top0[2]]
            vel = [float(db - da) / dt, 0.0, 0.0]
            w = time.perf_counter()
            moordyn.Step(self.system, pos, vel, ta, dt)
            wall += time.perf_counter() - w
            if (k + 1) % every == 0:
                _, _, acc = surge_kinematics(tb)
                t_out.append(tb)
                react.append(self.top_reaction([float(acc), 0.0, 0.0]))
                fairten.append(self.fair_tension())
        self.t = t0 + n_steps * dt
        x[0] += float(surge_kinematics(self.t)[0])
        return np.asarray(t_out), np.asarray(react), np.asarray(fairten), wall

    def time_steps(self, duration: float) -> float:
        """Wall time of ``duration`` simulated seconds with surge and no sampling (s),
        the Python call per coupling step (= dtM) included."""
        n_steps = int(round(duration / self.dtm))
        ts = self.t + self.dtm * np.arange(n_steps + 1)
        d = surge_kinematics(ts)[0]
        xs = (self.top0[0] + d).tolist()
        vs = (np.diff(d) / self.dtm).tolist()
        y0, z0 = float(self.top0[1]), float(self.top0[2])
        step = moordyn.Step
        sys_ = self.system
        dt = self.dtm
        w = time.perf_counter()
        for k in range(n_steps):
            step(sys_, [xs[k], y0, z0], [vs[k], 0.0, 0.0], float(ts[k]), dt)
        wall = time.perf_counter() - w
        self.t = float(ts[-1])
        return wall

    def close(self):
        moordyn.Close(self.system)


if __name__ == "__main__":
    case = MoorDynCase(50)
    print("statics (s):", case.statics_time)
    print(
        "top node:",
        case.node_positions()[-1],
        "coupled force:",
        case.coupled_force(),
        "fairten:",
        case.fair_tension(),
    )
    print("reaction_top (static):", case.top_reaction([0.0, 0.0, 0.0]))
    t, r, ft, wall = case.run(5.0, 0.5)
    print("5 s of surge in", wall, "s wall;", r[-1])
    case.close()
