"""The record lift model: a measured cl(t), periodic, applied at every segment as
F = 0.5 rho D l |u_n|^2 cl(t + tau_j) along the lift direction."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._io.build import build_model, input_files
from vivjax._io.config import ConfigError, parse_config
from vivjax._physics.dynamics import external_loads
from vivjax._physics.hydrodynamics import segment_flow
from vivjax._physics.lift import NoLift, RecordLift, record_shifts
from vivjax._solvers.simulate import initial_state, simulate

from cases import tensioned_beam

RHO, U, D, N = 1025.0, 0.5, 0.05, 8
#: non-uniform samples starting at t = 2 s, coefficients away from zero
T_REC = 2.0 + np.cumsum([0.0, 0.05, 0.07, 0.04, 0.06, 0.05, 0.08, 0.05, 0.06])
CL_REC = np.array([0.9, 0.4, -0.7, -1.1, -0.3, 0.5, 1.2, 0.6, -0.45])
PERIOD = (T_REC[-1] - T_REC[0]) * T_REC.size / (T_REC.size - 1)


def _text(lift: str) -> str:
    """The tensioned beam (along x) in water, in a uniform current along y."""
    text = tensioned_beam(
        N, f"[hydrodynamics]\ndrag_normal = 1.2\n[hydrodynamics.lift_model]\n{lift}\n"
    )
    text = text.replace("water_density = 0.0", f"water_density = {RHO}")
    current = f'profile = "uniform"\nsurface_speed = {U}\nheading_deg = 90.0'
    return text.replace('profile = "none"', current, 1)


def _write(path, rows, header="t,cl"):
    path.write_text(header + "\n" + "".join(f"{a},{b}\n" for a, b in rows))
    return path


def _model(tmp_path, phases="correlated", seed=3):
    _write(tmp_path / "cl.csv", zip(T_REC, CL_REC, strict=True))
    lift = f'model = "record"\nrecord = "cl.csv"\nphases = "{phases}"\nseed = {seed}'
    cfg = parse_config(_text(lift), base_dir=tmp_path)
    model, settings = build_model(cfg)
    return cfg, model, settings


def _reference(s):
    """cl_p(s) in numpy: linear between samples, back to the first over one mean step."""
    u = np.mod(s, PERIOD)
    t = np.append(T_REC - T_REC[0], PERIOD)
    return np.interp(u, t, np.append(CL_REC, CL_REC[0]))


def _check_force(model, state, expected_cl):
    """The record force and the one the dynamics adds, against 0.5 rho D l U^2 cl e_z."""
    r = model.boundary.anchor
    v = jnp.zeros_like(r)
    flow, _ = segment_flow(model, 0.0, r, v, state)
    length = np.linalg.norm(np.diff(np.asarray(r), axis=0), axis=-1)
    q = 0.5 * RHO * D * length * U**2
    np.testing.assert_allclose(
        np.asarray(flow.lift_direction), np.tile([0, 0, 1.0], (N, 1)), atol=1e-15
    )
    expected = np.zeros((N, 3))
    expected[:, 2] = q * expected_cl
    force = np.asarray(model.lift_model.force(state, flow))
    np.testing.assert_allclose(force, expected, rtol=1e-12, atol=1e-12 * q.max())
    seg, _, _ = external_loads(model, 0.0, r, v, state)
    base = eqx.tree_at(lambda m: m.lift_model, model, NoLift())
    seg0, _, _ = external_loads(base, 0.0, r, v, base.lift_model.initial_state(N))
    np.testing.assert_allclose(np.asarray(seg - seg0), expected, rtol=1e-12, atol=1e-12 * q.max())


def test_correlated_force_at_samples(tmp_path):
    _, model, _ = _model(tmp_path, "correlated")
    lm = model.lift_model
    assert isinstance(lm, RecordLift) and lm.n_states == 1
    assert np.all(np.asarray(lm.shift) == 0.0)
    np.testing.assert_allclose(float(lm.period), PERIOD, rtol=1e-15)
    s0 = lm.initial_state(N)
    for k in range(T_REC.size):
        _check_force(model, s0 + (T_REC[k] - T_REC[0]), np.full(N, CL_REC[k]))
    rate = lm.state_rate(s0, None, None)
    assert np.all(np.asarray(rate) == 1.0)


def test_random_shifts_force_at_samples(tmp_path):
    _, model, _ = _model(tmp_path, "random", seed=7)
    lm = model.lift_model
    tau = np.asarray(lm.shift)
    np.testing.assert_array_equal(tau, np.asarray(record_shifts(N, PERIOD, 7, "random")))
    assert np.all((tau >= 0) & (tau < PERIOD)) and np.unique(tau).size == N
    np.testing.assert_array_equal(np.asarray(lm.initial_state(N))[:, 0], tau)
    # at a common time t, segment j is at record time t + tau_j
    for t in (0.0, 0.013, 0.37, 1.9):
        _check_force(model, lm.initial_state(N) + t, _reference(t + tau))
    # the time at which each segment is at sample k_j of the record, one period on
    k = np.arange(N) % T_REC.size
    t_j = T_REC[k] - T_REC[0] - tau + PERIOD
    _check_force(model, jnp.asarray((tau + t_j)[:, None]), CL_REC[k])


def test_periodic_wrap_around(tmp_path):
    _, model, _ = _model(tmp_path, "correlated")
    lm = model.lift_model
    span = T_REC[-1] - T_REC[0]
    step = PERIOD / T_REC.size
    s = np.linspace(0.0, PERIOD, 41)[:-1]
    base = np.asarray(lm.coefficient(jnp.asarray(s)))
    np.testing.assert_allclose(base, _reference(s), rtol=1e-13, atol=1e-14)
    for m in (1, 2, 5):
        np.testing.assert_allclose(
            np.asarray(lm.coefficient(jnp.asarray(s + m * PERIOD))), base, rtol=1e-12, atol=1e-13
        )
    # from the last sample back to the first over one mean step
    gap = np.asarray(lm.coefficient(jnp.asarray([span, span + 0.5 * step, PERIOD])))
    np.testing.assert_allclose(
        gap, [CL_REC[-1], 0.5 * (CL_REC[-1] + CL_REC[0]), CL_REC[0]], rtol=1e-12
    )


def test_record_config_runs(tmp_path):
    cfg, model, settings = _model(tmp_path, "random", seed=1)
    assert tmp_path / "cl.csv" in input_files(cfg)
    y0 = initial_state(model, model.boundary.anchor)
    traj = simulate(model, y0, 0.2, 0.05, solver="verlet", progress=False)
    assert traj.time.size == 4 and np.all(np.isfinite(traj.position))
    # the state is the record time t + tau_j
    np.testing.assert_allclose(
        traj.lift[:, :, 0],
        traj.time[:, None] + np.asarray(model.lift_model.shift)[None],
        rtol=1e-12,
    )
    # the lift moves the beam out of its plane (z), the current in line (y)
    assert np.max(np.abs(traj.position[-1, 1:-1, 2] - y0.position[1:-1, 2])) > 0


@pytest.mark.parametrize(
    "content",
    [
        None,  # missing file
        "t,x\n0,1\n1,2\n2,3\n3,4\n",
        "t,cl\n0,1\n1,2\n2,3\n",
        "t,cl\n0,1\n1,2\n1,3\n3,4\n",
        "t,cl\n0,1\n1,nan\n2,3\n3,4\n",
        "t,cl\n0,1\n1,a\n2,3\n3,4\n",
    ],
)
def test_bad_record_is_one_line(tmp_path, content):
    if content is not None:
        (tmp_path / "cl.csv").write_text(content)
    cfg = parse_config(_text('model = "record"\nrecord = "cl.csv"'), base_dir=tmp_path)
    with pytest.raises(ConfigError) as err:
        build_model(cfg)
    msg = str(err.value)
    assert "hydrodynamics.lift_model.record" in msg and "\n" not in msg


def test_record_required(tmp_path):
    with pytest.raises(ConfigError, match="hydrodynamics.lift_model.record: required"):
        parse_config(_text('model = "record"'), base_dir=tmp_path)
