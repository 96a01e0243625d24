"""The Gauss-Newton uncertainty against the closed forms of linear least squares."""

from pathlib import Path

import numpy as np
import pytest

from vivjax.calibration import _commands as commands
from vivjax.calibration import build_problem, load_calibration_config
from vivjax.calibration._covariance import _entry_names, gauss_newton_uncertainty, per_key

N = 12
SIGMA = 0.05


def line_fit(columns):
    """Least squares of y = 0.7 x + 0.3 + noise on the design ``columns`` of x: the
    residuals at the optimum and their Jacobian (-X)."""
    x = np.linspace(0.0, 2.0, N)
    y = 0.7 * x + 0.3 + SIGMA * np.random.default_rng(1).standard_normal(N)
    X = np.column_stack([c(x) for c in columns])
    theta = np.linalg.lstsq(X, y, rcond=None)[0]
    return x, y - X @ theta, -X


def textbook(x, r):
    """var(a), var(b), cov(a, b) of y = a x + b: s^2/Sxx, s^2 (1/n + xm^2/Sxx), -xm s^2/Sxx."""
    s2 = r @ r / (x.size - 2)
    sxx = np.sum((x - x.mean()) ** 2)
    return s2 / sxx, s2 * (1 / x.size + x.mean() ** 2 / sxx), -x.mean() * s2 / sxx, s2


def test_straight_line_covariance_is_the_textbook_one():
    x, r, J = line_fit([lambda x: x, np.ones_like])
    u = gauss_newton_uncertainty(r, J, N, ["a", "b"])
    var_a, var_b, cov_ab, s2 = textbook(x, r)
    assert u.degrees_of_freedom == N - 2
    assert u.residual_variance == pytest.approx(s2, rel=1e-12)
    np.testing.assert_allclose(u.covariance, [[var_a, cov_ab], [cov_ab, var_b]], rtol=1e-10)
    assert u.identified.tolist() == [True, True]
    assert u.combinations == () and u.warnings == ()
    # singular values of the column-scaled J: sqrt(1 +- cos) of the angle between columns
    cos = x.sum() / (np.linalg.norm(x) * np.sqrt(N))
    np.testing.assert_allclose(u.singular_values, np.sqrt([1 + cos, 1 - cos]), rtol=1e-12)


def test_units_of_an_entry_do_not_change_identification():
    """a in units 1e-6 (column x 1e6): var(a) scales by 1e-12, the singular values do not."""
    x, r, J = line_fit([lambda x: x, np.ones_like])
    ref = gauss_newton_uncertainty(r, J, N, ["a", "b"])
    u = gauss_newton_uncertainty(r, J * [1e6, 1.0], N, ["a", "b"])
    np.testing.assert_allclose(u.covariance[0, 0], ref.covariance[0, 0] * 1e-12, rtol=1e-9)
    np.testing.assert_allclose(u.covariance[1, 1], ref.covariance[1, 1], rtol=1e-9)
    np.testing.assert_allclose(u.singular_values, ref.singular_values, rtol=1e-12)


def test_zero_column_is_not_identified_and_leaves_the_rest():
    x, r, J = line_fit([lambda x: x, np.ones_like, np.zeros_like])
    u = gauss_newton_uncertainty(r, J, N, ["a", "b", "inclination"])
    var_a, var_b, cov_ab, _ = textbook(x, r)
    assert u.identified.tolist() == [True, True, False]
    assert u.degrees_of_freedom == N - 3
    s2 = r @ r / (N - 3)  # one value more, one degree of freedom less
    scale = s2 / (r @ r / (N - 2))
    np.testing.assert_allclose(
        u.covariance[:2, :2], scale * np.array([[var_a, cov_ab], [cov_ab, var_b]]), rtol=1e-10
    )
    assert np.isnan(u.covariance[2]).all() and np.isnan(u.covariance[:, 2]).all()
    assert u.combinations == ("1 inclination",)
    assert u.warnings == ("not identified: inclination (no residual depends on it)",)


def test_identical_columns_are_not_identified_with_their_difference():
    x, r, J = line_fit([lambda x: x, np.ones_like, np.ones_like])
    u = gauss_newton_uncertainty(r, J, N, ["a", "CD[2]", "CD[3]"])
    var_a, _, _, _ = textbook(x, r)
    assert u.identified.tolist() == [True, False, False]
    assert u.combinations == ("0.71 CD[2] - 0.71 CD[3]",)
    assert u.warnings == ("not identified: 0.71 CD[2] - 0.71 CD[3] (the data do not determine it)",)
    assert u.singular_values[-1] < u.rtol * u.singular_values[0]
    # a stays estimable: its variance is the straight line's, with N - 3 degrees of freedom
    assert u.covariance[0, 0] == pytest.approx(var_a * (N - 2) / (N - 3), rel=1e-9)
    assert np.isnan(u.covariance[1:]).all() and np.isnan(u.covariance[:, 1:]).all()


def test_proportional_columns_give_the_direction_in_the_entries_units():
    """Columns x and 2x: the residuals do not change along (2, -1)/sqrt(5)."""
    _, r, J = line_fit([lambda x: x, lambda x: 2 * x, np.ones_like])
    u = gauss_newton_uncertainty(r, J, N, ["p", "q", "b"])
    assert u.identified.tolist() == [False, False, True]
    assert u.combinations == ("0.89 p - 0.45 q",)
    assert np.isfinite(u.covariance[2, 2]) and u.covariance[2, 2] > 0


def test_as_many_values_as_residuals_has_no_error_bars():
    X = np.array([[1.0, 0.0], [1.0, 1.0]])  # y = a + b x through two points: r = 0
    u = gauss_newton_uncertainty(np.zeros(2), -X, 2, ["a", "b"])
    assert u.degrees_of_freedom == 0
    assert np.isnan(u.residual_variance)
    assert np.isnan(u.covariance).all()  # never 0 +- 0
    assert u.identified.tolist() == [True, True]
    assert u.warnings == (
        "the error bars are not defined: 2 residuals for 2 values (0 degrees of freedom)",
    )


def test_residuals_without_data_do_not_count_as_degrees_of_freedom():
    """A padding row adds a residual but no datum: dof = n_data - p."""
    x, r, J = line_fit([lambda x: x, np.ones_like])
    u = gauss_newton_uncertainty(np.append(r, 0.0), np.vstack([J, [0.0, 0.0]]), N, ["a", "b"])
    assert u.degrees_of_freedom == N - 2
    assert u.residual_variance == pytest.approx(r @ r / (N - 2), rel=1e-12)
    assert u.rtol == np.sqrt(np.finfo(float).eps) * N  # padding rows do not loosen it


def test_names_must_match_the_columns():
    with pytest.raises(ValueError, match="1 names for 2 Jacobian columns"):
        gauss_newton_uncertainty(np.zeros(3), np.ones((3, 2)), 3, ["a"])


def test_command_line_shows_why_an_entry_has_no_error_bar():
    """The ``vivjax calibrate`` line per entry: +- sd, or the reason there is none."""
    x, r, J = line_fit([lambda x: x, np.ones_like, np.ones_like])
    u = gauss_newton_uncertainty(r, J, N, ["a", "CD[2]", "CD[3]"])
    sd = np.sqrt(u.covariance[0, 0])
    assert commands._shown(0.7, sd, u, True) == f"0.7 +- {sd:.2g}"
    assert commands._shown(1.25, np.nan, u, False) == "1.25 (not identified)"
    none = gauss_newton_uncertainty(np.zeros(2), -np.eye(2), 2, ["a", "b"])
    assert commands._shown(0.7, np.nan, none, True) == "0.7 (no degrees of freedom)"
    assert commands._shown(0.7, np.nan, None, True) == "0.7 +- nan"  # --no-covariance


def test_non_finite_jacobian_gives_no_error_bars():
    J = np.array([[1.0, np.nan], [0.0, 1.0], [1.0, 1.0]])
    u = gauss_newton_uncertainty(np.zeros(3), J, 3, ["a", "b"])
    assert np.isnan(u.covariance).all() and not u.identified.any()
    assert u.warnings == ("the residuals or their Jacobian are not finite: no error bars",)


def test_shipped_rough_table_has_no_degrees_of_freedom():
    """calibrate_fixed_rough.toml: 12 x 3 CD(Re, k/D) entries from 36 mean drags."""
    here = Path(__file__).resolve().parents[1] / "calibration" / "rigid_cylinder"
    problem = build_problem(load_calibration_config(here / "calibrate_fixed_rough.toml"))
    names = _entry_names(problem.parameters)
    assert names[:4] == ["drag_normal[0, 0]", "drag_normal[0, 1]", "drag_normal[0, 2]",
                         "drag_normal[1, 0]"]  # fmt: skip
    p = len(names)
    u = gauss_newton_uncertainty(np.zeros(p), np.eye(p), problem.n_residuals, names)
    assert u.warnings == (
        "the error bars are not defined: 36 residuals for 36 values (0 degrees of freedom)",
    )
    # per key, the free entries in table order: the name's grid index is the entry's place
    cov = per_key(problem, np.diag(np.arange(p, dtype=float)), 0.0)["drag_normal"]
    shape = problem.parameters.specs[0].shape
    assert shape == (12, 3)
    assert np.diag(cov).reshape(shape)[11, 2] == names.index("drag_normal[11, 2]")
