"""Unit tests of the PCAC pieces (Eqs. 42-61 of papers/000), no simulator needed."""

import numpy as np
import pytest
import scipy.stats

from interaction_bench.controllers.spacecraft.pcac import bocf, forgetting, mpc, rls


# --------------------------------------------------------------------------- F-test (50)-(52)
@pytest.mark.parametrize("tau_n,tau_d", [(40, 200), (10, 50), (3, 12)])
def test_f_test_constants_for_one_output_reduce_to_b_tau_d_and_c_tau_n_over_tau_d(tau_n, tau_d):
    constants = forgetting.f_test_constants(1, tau_n, tau_d, 0.001)
    assert constants.b == pytest.approx(tau_d, rel=1e-12)
    assert constants.c == pytest.approx(tau_n / tau_d, rel=1e-12)
    assert constants.threshold == pytest.approx(scipy.stats.f.ppf(0.999, tau_n, tau_d), rel=1e-12)


def test_f_test_degree_of_freedom_b_is_not_truncated():
    constants = forgetting.f_test_constants(5, 40, 200, 0.001)
    assert constants.b != int(constants.b)
    assert constants.threshold == pytest.approx(scipy.stats.f.ppf(0.999, 200, constants.b), rel=1e-12)


def test_f_test_constants_reject_too_short_denominator_window():
    with pytest.raises(ValueError):
        forgetting.f_test_constants(5, 5, 8, 0.001)


def test_lawley_hotelling_statistic_is_about_one_under_no_change():
    """T / c ~ F(p tau_n, b) has mean ~1: g stays below zero for stationary errors."""
    rng = np.random.default_rng(0)
    constants = forgetting.f_test_constants(5, 40, 200, 0.001)
    values = []
    for _ in range(200):
        errors = rng.normal(size=(201, 5)) * [1e-3, 2e-3, 1e-4, 1e-4, 3.0]
        sigma_d = forgetting.sample_covariance(errors)
        sigma_n = forgetting.sample_covariance(errors[-41:])
        g = forgetting.forgetting_statistic(sigma_n, sigma_d, constants)
        values.append((g + np.sqrt(constants.threshold)) ** 2)
    assert np.mean(values) == pytest.approx(1.0, abs=0.15)


def test_window_covariances_running_sums_equal_direct_computation_with_large_mean():
    rng = np.random.default_rng(1)
    window = forgetting.WindowCovariances(5, 40, 200, refresh_interval=150)
    history = []
    for k in range(700):
        error = 1e4 + rng.normal(size=5) * [1e-3, 1.0, 10.0, 1e-2, 1e2]
        window.push(error)
        history.append(error)
    history = np.array(history)
    np.testing.assert_allclose(window.denominator_errors(), history[-201:])
    np.testing.assert_allclose(
        window.denominator_covariance(), forgetting.sample_covariance(history[-201:]), rtol=1e-6, atol=1e-12
    )
    np.testing.assert_allclose(
        window.numerator_covariance(), forgetting.sample_covariance(history[-41:]), rtol=1e-6, atol=1e-12
    )


# --------------------------------------------------------------------------- RLS (42)-(49)
def _random_data(steps, p=5, m=2, order=1, seed=0):
    rng = np.random.default_rng(seed)
    regressors = rng.normal(size=(steps, order * (p + m)))
    outputs = rng.normal(size=(steps, p))
    return regressors, outputs


def test_rls_without_forgetting_equals_batch_least_squares_with_the_prior():
    p, r = 5, 7
    regressors, outputs = _random_data(30)
    rng = np.random.default_rng(3)
    w0 = rng.normal(size=p * r)
    p0 = 10.0 * np.eye(p * r)
    w, cov = w0.copy(), p0.copy()
    for a, y in zip(regressors, outputs):
        w, cov = rls.rls_update(w, cov, rls.regressor_matrix(a, p), y, 1.0)
    information = np.linalg.inv(p0)
    moment = information @ w0
    for a, y in zip(regressors, outputs):
        phi = rls.regressor_matrix(a, p)
        information += phi.T @ phi
        moment += phi.T @ y
    np.testing.assert_allclose(w, np.linalg.solve(information, moment), rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(cov, np.linalg.inv(information), rtol=1e-8, atol=1e-12)


def test_structured_kronecker_rls_equals_general_rls_with_forgetting():
    p, r = 5, 7
    regressors, outputs = _random_data(40, seed=4)
    factors = np.random.default_rng(5).uniform(0.5, 1.0, 40)
    theta = np.random.default_rng(6).normal(size=(p, r))
    w, cov = rls.coefficients_to_vector(theta), np.kron(10.0 * np.eye(r), np.eye(p))
    cov_bar = 10.0 * np.eye(r)
    for a, y, lam in zip(regressors, outputs, factors):
        w, cov = rls.rls_update(w, cov, rls.regressor_matrix(a, p), y, lam)
        theta, cov_bar = rls.structured_rls_update(theta, cov_bar, a, y, lam)
    np.testing.assert_allclose(rls.coefficients_to_vector(theta), w, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(np.kron(cov_bar, np.eye(p)), cov, rtol=1e-9, atol=1e-12)


def test_regressor_matrix_times_w_is_the_io_model_42():
    rng = np.random.default_rng(7)
    f1, g1 = rng.normal(size=(5, 5)), rng.normal(size=(5, 2))
    y_prev, tau_prev = rng.normal(size=5), rng.normal(size=2)
    w = rls.coefficients_to_vector(np.hstack([f1, g1]))
    phi = rls.regressor_matrix(rls.regressor_vector(y_prev[None], tau_prev[None]), 5)
    np.testing.assert_allclose(phi @ w, -f1 @ y_prev + g1 @ tau_prev)


# --------------------------------------------------------------------------- forgetting on data
def _identify(outputs_fn, steps, seed=0):
    """Run Algorithm 1 on a scalar-input plant; return the forgetting factors."""
    from interaction_bench.controllers.spacecraft.pcac.identifier import Identifier

    rng = np.random.default_rng(seed)
    ident = Identifier(output_dim=2, input_dim=1, order=1, initial_coefficients=np.zeros((2, 3)))
    y_prev, u_prev = np.zeros(2), np.zeros(1)
    factors = []
    for k in range(steps):
        u = rng.normal(size=1)
        y = outputs_fn(k, y_prev, u_prev, rng)
        ident.update(y, rls.regressor_vector(y_prev[None], u_prev[None]))
        factors.append(ident.forgetting_factor)
        y_prev, u_prev = y, u
    return np.array(factors)


def _plant(change_step):
    a1, b1 = np.array([[0.9, 0.1], [0.0, 0.8]]), np.array([1.0, 0.5])
    a2, b2 = np.array([[0.2, -0.3], [0.4, 0.1]]), np.array([-3.0, 2.0])

    def step(k, y_prev, u_prev, rng):
        a, b = (a1, b1) if k < change_step else (a2, b2)
        return a @ y_prev + b * u_prev[0] + 0.01 * rng.normal(size=2)

    return step


def test_forgetting_factor_drops_below_one_when_the_plant_changes_abruptly():
    factors = _identify(_plant(change_step=1500), 2500)
    assert factors[1500:1600].min() < 0.95
    assert np.all(factors[1300:1500] == 1.0)


def test_forgetting_factor_stays_one_on_stationary_noise():
    factors = _identify(_plant(change_step=10**9), 3000, seed=2)
    assert np.mean(factors[400:] == 1.0) > 0.995


# --------------------------------------------------------------------------- BOCF (53)-(57)
@pytest.mark.parametrize("order", [1, 2, 3])
def test_bocf_one_step_prediction_equals_the_io_model_42_with_robust_gain(order):
    rng = np.random.default_rng(order)
    p, m = 5, 2
    f_coef = rng.normal(size=(order, p, p)) * 0.3
    g_coef = rng.normal(size=(order, p, m))
    gain = np.hstack([np.zeros((m, 2)), rng.normal(size=(m, 3))])  # Kbar = [0 K]
    ys = rng.normal(size=(order + 1, p))  # rows y_k, y_{k-1}, ..., y_{k-n}
    taus = rng.normal(size=(order + 1, m))  # rows tau_k (unused), tau_{k-1}, ...
    u_aug = rng.normal(size=m)
    tau_k = gain @ ys[0] + u_aug
    # IO model (42) for y_{k+1}
    expected = -sum(f_coef[i] @ ys[i] for i in range(order)) + g_coef[0] @ tau_k
    expected += sum(g_coef[i] @ taus[i] for i in range(1, order))
    x_hat = bocf.bocf_state(ys[0], ys[1:], taus[1:], f_coef, g_coef)
    a_hat, b_hat, c_hat = bocf.bocf_matrices(f_coef, g_coef, gain)
    np.testing.assert_allclose(c_hat @ (a_hat @ x_hat + b_hat @ u_aug), expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(c_hat @ x_hat, ys[0])


# --------------------------------------------------------------------------- MPC (58)-(61)
def _model(seed=0, n=5, m=2):
    rng = np.random.default_rng(seed)
    a = np.eye(n) + 0.05 * rng.normal(size=(n, n))
    return a, 0.1 * rng.normal(size=(n, m)), np.eye(n)


def test_prediction_matrices_58_match_forward_simulation_and_have_zero_first_row_last_column():
    a, b, c = _model()
    horizon, rng = 8, np.random.default_rng(1)
    gamma, toeplitz = mpc.prediction_matrices(a, b, c, horizon)
    x1, inputs = rng.normal(size=5), rng.normal(size=(horizon, 2))
    x, outputs = x1.copy(), []
    for i in range(horizon):
        outputs.append(c @ x)
        x = a @ x + b @ inputs[i]
    np.testing.assert_allclose(gamma @ x1 + toeplitz @ inputs.reshape(-1), np.concatenate(outputs), atol=1e-12)
    np.testing.assert_array_equal(toeplitz[:5], 0.0)
    np.testing.assert_array_equal(toeplitz[:, -2:], 0.0)


def test_current_step_prediction_applies_the_first_input_immediately():
    a, b, c = _model(2)
    horizon, rng = 6, np.random.default_rng(3)
    gamma, toeplitz = mpc.prediction_matrices(a, b, c, horizon, timing="current_step")
    x0, inputs = rng.normal(size=5), rng.normal(size=(horizon, 2))
    x, outputs = x0.copy(), []
    for i in range(horizon):
        x = a @ x + b @ inputs[i]
        outputs.append(c @ x)
    np.testing.assert_allclose(gamma @ x0 + toeplitz @ inputs.reshape(-1), np.concatenate(outputs), atol=1e-12)


@pytest.mark.parametrize("timing", mpc.TIMINGS)
def test_condensed_qp_data_equals_the_explicit_formula(timing):
    a, b, c = _model(4)
    settings = mpc.MpcSettings(horizon=12, timing=timing)
    problem = mpc.CondensedMpc(5, 5, 2, settings)
    rng = np.random.default_rng(5)
    x1, u_prev = rng.normal(size=5), rng.normal(size=2)
    hessian, gradient = problem.qp_data(a, b, x1, u_prev)
    gamma, toeplitz = mpc.prediction_matrices(a, b, c, 12, timing)
    select = np.kron(np.eye(12), np.eye(5)[[2, 3, 4]])
    weight = np.kron(np.eye(12), np.diag([1000.0, 100.0, 1.0]))
    diff = mpc.difference_matrix(12, 2)
    d = np.zeros(24)
    d[:2] = u_prev
    tracked = select @ toeplitz
    np.testing.assert_allclose(hessian, 2 * (tracked.T @ weight @ tracked + diff.T @ diff), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        gradient, 2 * (tracked.T @ weight @ select @ gamma @ x1 - diff.T @ d), rtol=1e-12, atol=1e-12
    )


def _brute_force(a, b, c, x1, u_prev, horizon, timing, u_max):
    import cvxpy as cp

    gamma, toeplitz = mpc.prediction_matrices(a, b, c, horizon, timing)
    u = cp.Variable(horizon * 2)
    y = gamma @ x1 + toeplitz @ u
    tracked = cp.hstack([y[i * 5 + 2 : i * 5 + 5] for i in range(horizon)])
    weight = np.tile([1000.0, 100.0, 1.0], horizon)
    delta = cp.hstack([u[:2] - u_prev] + [u[2 * i : 2 * i + 2] - u[2 * i - 2 : 2 * i] for i in range(1, horizon)])
    cost = cp.sum(cp.multiply(weight, cp.square(tracked))) + cp.sum_squares(delta)
    problem = cp.Problem(cp.Minimize(cost), [u <= u_max, u >= -u_max])
    problem.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    return u.value


@pytest.mark.parametrize("solver", mpc.SOLVERS)
@pytest.mark.parametrize("timing", mpc.TIMINGS)
def test_qp_solution_equals_cvxpy_brute_force_with_active_bounds(solver, timing):
    a, b, c = _model(6)
    horizon, u_max = 10, 2.0
    rng = np.random.default_rng(7)
    x1, u_prev = 1.5 * rng.normal(size=5), rng.normal(size=2)
    settings = mpc.MpcSettings(horizon=horizon, input_min=-u_max, input_max=u_max, timing=timing, solver=solver)
    problem = mpc.CondensedMpc(5, 5, 2, settings)
    result = problem.solve(a, b, x1, u_prev)
    expected = _brute_force(a, b, c, x1, u_prev, horizon, timing, u_max)
    assert result.status == mpc.QP_SOLVED
    # the case exercises the constraints: some inputs on a bound, some not
    assert 0 < result.active_bounds < horizon * 2
    tolerance = 1e-6 if solver in ("dense", "daqp") else 1e-4  # OSQP: first-order method
    np.testing.assert_allclose(result.solution, expected, atol=tolerance * u_max)
    hessian, gradient = problem.qp_data(a, b, x1, u_prev)
    cost = lambda u: 0.5 * u @ hessian @ u + gradient @ u
    assert cost(result.solution) <= cost(expected) + 1e-6 * abs(cost(expected))
    # warm-started second solve gives the same answer
    np.testing.assert_allclose(problem.solve(a, b, x1, u_prev).solution, result.solution, atol=tolerance * u_max)


def test_qp_failure_returns_zero_augmentation_and_failed_status():
    a, b, _ = _model(8)
    problem = mpc.CondensedMpc(5, 5, 2, mpc.MpcSettings(horizon=6))
    result = problem.solve(a * np.nan, b, np.ones(5), np.zeros(2))
    assert result.status == mpc.QP_FAILED
    np.testing.assert_array_equal(result.solution, 0.0)


def test_matrix_powers_by_doubling():
    a, _, _ = _model(9)
    powers = mpc.matrix_powers(a, 13)
    for i in (0, 1, 5, 12):
        np.testing.assert_allclose(powers[i], np.linalg.matrix_power(a, i), rtol=1e-12, atol=1e-12)
