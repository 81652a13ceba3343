"""Feedback linearization (31) and the re-derived linearized model (33)-(38) against
the controller's own nonlinear model M(q) q_ddot + D q_dot = Q (Eqs. 1, 16, 24, 26)."""

import numpy as np
import pytest

from interaction_bench.controllers.spacecraft.arm_dynamics import (
    TORQUE_MAP,
    ArmParameters,
    coriolis_vector,
    damping_matrix,
    mass_matrix,
)
from interaction_bench.controllers.spacecraft.feedback_linearization import feedback_linearizing_torques
from interaction_bench.controllers.spacecraft.linearized_model import (
    linearized_contact_model,
    robust_design_model,
    zero_order_hold,
)

PARAMS = ArmParameters()
DESIRED_FORCE = 25.0


def _nonlinear_acceleration(q, q_dot, torques, friction, contact_force, params=PARAMS):
    generalized_force = np.concatenate([TORQUE_MAP @ torques, [friction, contact_force]])
    return np.linalg.solve(mass_matrix(q, params), generalized_force - coriolis_vector(q, q_dot, params))


def _random_states(count, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        theta = np.array([np.pi / 4, np.pi / 2]) + rng.uniform(-0.4, 0.4, 2)
        q_dot = rng.normal(0.0, [0.3, 0.3, 0.05, 0.1])
        yield theta, q_dot, rng


def test_feedback_linearization_makes_sampler_acceleration_equal_feedforward():
    for theta, q_dot, rng in _random_states(20):
        q = np.array([theta[0], theta[1], 0.3, -0.01])
        feedforward = rng.normal(0.0, 2.0, 2)
        contact_force = rng.uniform(0.0, 60.0)
        torques = feedback_linearizing_torques(q, q_dot, contact_force, feedforward, PARAMS)
        q_ddot = _nonlinear_acceleration(q, q_dot, torques, 0.0, contact_force)
        np.testing.assert_allclose(q_ddot[2:], feedforward, rtol=0, atol=1e-9)


def test_linearized_model_equals_nonlinear_dynamics_with_friction_and_kelvin_voigt_force():
    for theta, q_dot, rng in _random_states(20, seed=1):
        stiffness, damping = rng.uniform(300, 2.7e5), rng.uniform(0.35, 1e3)
        y = -rng.uniform(1e-5, 1e-3)
        q = np.array([theta[0], theta[1], 0.0, y])
        contact_force = -stiffness * y - damping * q_dot[3]
        friction = rng.uniform(-0.5, 0.5) * contact_force
        feedforward = rng.normal(0.0, 2.0, 2)
        torques = feedback_linearizing_torques(q, q_dot, contact_force, feedforward, PARAMS)
        q_ddot = _nonlinear_acceleration(q, q_dot, torques, friction, contact_force)
        error_rate = -stiffness * q_dot[3] - damping * q_ddot[3]  # d/dt of Eq. (32)
        zeta = np.concatenate([q_dot, [contact_force - DESIRED_FORCE]])
        model = linearized_contact_model(theta, q_dot, stiffness, damping, PARAMS, DESIRED_FORCE)
        predicted = (
            model.state_matrix @ zeta
            + model.input_matrix @ feedforward
            + model.friction_matrix * friction
            + model.affine_term
        )
        truth = np.concatenate([q_ddot, [error_rate]])
        np.testing.assert_allclose(predicted, truth, rtol=1e-9, atol=1e-9 * np.abs(truth).max())


def test_paper_printed_signs_of_eq36_are_wrong_theta_rows_carry_minus_m0_m2_inverse_transpose():
    theta, q_dot = np.array([np.pi / 4, np.pi / 2]), np.zeros(4)
    model = linearized_contact_model(theta, q_dot, 300.0, 0.35, PARAMS)
    q = np.array([theta[0], theta[1], 0.0, 0.0])
    m2 = mass_matrix(q, PARAMS)[:2, 2:]
    np.testing.assert_allclose(model.input_matrix[:2], -PARAMS.total_mass_kg * np.linalg.inv(m2.T))


def test_damping_partition_of_eq30_does_not_hold_so_full_coriolis_vector_is_needed():
    q = np.array([np.pi / 4, np.pi / 2, 0.0, 0.0])
    q_dot = np.array([0.3, -0.2, 0.01, -0.1])
    d = damping_matrix(q, q_dot, PARAMS)
    assert np.abs(d[2:, :2] - d[:2, 2:].T).max() > 1.0
    np.testing.assert_allclose(d[2:, 2:], 0.0, atol=1e-12)


def test_robust_design_model_is_the_chi_block_of_the_linearized_model():
    model = linearized_contact_model(np.array([0.8, 1.5]), np.array([0.1, 0.2, 0.0, 0.0]), 1e4, 7.0, PARAMS)
    a_bar, b_bar = robust_design_model(1e4, 7.0)
    np.testing.assert_allclose(model.state_matrix[2:, 2:], a_bar)
    np.testing.assert_allclose(model.input_matrix[2:], b_bar)
    np.testing.assert_allclose(model.state_matrix[2:, :2], 0.0)


@pytest.mark.parametrize("stiffness,damping", [(300.0, 0.35), (2.7e5, 1e3)])
def test_zero_order_hold_matches_integration_of_the_continuous_model(stiffness, damping):
    from scipy.integrate import solve_ivp

    a_bar, b_bar = robust_design_model(stiffness, damping)
    a_d, b_d = zero_order_hold(a_bar, b_bar, 5e-4)
    x0, u = np.array([0.01, -0.1, 3.0]), np.array([0.4, -1.2])
    sol = solve_ivp(lambda t, x: a_bar @ x + b_bar @ u, (0, 5e-4), x0, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a_d @ x0 + b_d @ u, sol.y[:, -1], rtol=1e-9, atol=1e-10)
