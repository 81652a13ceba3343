"""The MJCF model against the paper's equations of motion (papers/000, Eqs. 16, 23-26)."""

import mujoco
import numpy as np
import pytest

from interaction_bench.controllers.spacecraft import arm_dynamics
from interaction_bench.mujoco_env import load_model

# MuJoCo's qpos/qvel order is [x, y, theta1, theta2]; the paper's q is [theta1, theta2, x, y].
PAPER_ORDER = [2, 3, 0, 1]


@pytest.fixture(scope="module")
def model():
    return load_model("spacecraft_sampler.xml")


def _set_state(model, q_paper, qdot_paper):
    data = mujoco.MjData(model)
    data.qpos[PAPER_ORDER] = q_paper
    data.qvel[PAPER_ORDER] = qdot_paper
    mujoco.mj_forward(model, data)
    return data


def _full_mass_matrix(model, data):
    dense = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, dense)
    return dense[np.ix_(PAPER_ORDER, PAPER_ORDER)]


CONFIGURATIONS = [
    (np.pi / 4, np.pi / 2, 0.0, 0.2),  # the paper's initial configuration
    (0.3, 2.0, -0.5, 0.0),
    (1.2, 0.4, 1.0, -0.01),
    (-0.7, -1.9, 0.3, 0.5),
    (2.5, 3.0, 0.0, 0.0),
]


@pytest.mark.parametrize("q", CONFIGURATIONS)
def test_mujoco_mass_matrix_equals_eq16(model, q):
    q = np.array(q)
    data = _set_state(model, q, np.zeros(4))
    expected = arm_dynamics.mass_matrix(q, arm_dynamics.ArmParameters())
    # the only difference allowed: MuJoCo's 1e-9 kg m^2 bus inertia (the paper's bus is a point mass)
    np.testing.assert_allclose(_full_mass_matrix(model, data), expected, atol=1e-8, rtol=1e-12)


def test_mass_matrix_has_the_papers_partition_and_total_mass(model):
    data = _set_state(model, np.array(CONFIGURATIONS[0]), np.zeros(4))
    mass = _full_mass_matrix(model, data)
    total = 420.0 + 1.0 + 1.0 + 1.0  # m_0 of Eq. (30)
    np.testing.assert_allclose(mass[2:, 2:], total * np.eye(2), atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mujoco_bias_force_equals_eq24_coriolis_vector(model, seed):
    rng = np.random.default_rng(seed)
    q, qdot = rng.uniform(-3, 3, size=4), rng.normal(scale=2.0, size=4)
    data = _set_state(model, q, qdot)
    expected = arm_dynamics.coriolis_vector(q, qdot, arm_dynamics.ArmParameters())
    np.testing.assert_allclose(data.qfrc_bias[PAPER_ORDER], expected, atol=1e-9, rtol=1e-9)


def test_mass_matrix_derivative_matches_finite_difference():
    params = arm_dynamics.ArmParameters()
    q = np.array([0.4, 1.1, 0.0, 0.0])
    analytic = arm_dynamics.mass_matrix_derivatives(q, params)
    for i in range(2):
        step = np.zeros(4)
        step[i] = 1e-6
        numeric = (arm_dynamics.mass_matrix(q + step, params) - arm_dynamics.mass_matrix(q - step, params)) / 2e-6
        np.testing.assert_allclose(analytic[i], numeric, atol=1e-5)
    assert np.all(analytic[2:] == 0.0)


def test_actuators_apply_eq26_generalized_forces(model):
    data = _set_state(model, np.array(CONFIGURATIONS[1]), np.zeros(4))
    data.ctrl[:] = [3.0, -5.0]
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(
        data.qfrc_actuator[PAPER_ORDER], arm_dynamics.generalized_force(np.array([3.0, -5.0]), 0.0, 0.0)
    )


def test_gravity_is_off_and_mujoco_contacts_are_disabled(model):
    assert np.all(model.opt.gravity == 0.0)
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert np.all(model.geom_contype == 0) and np.all(model.geom_conaffinity == 0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_closed_form_mass_and_coriolis_equal_eq16_eq24_and_mujoco(model, seed):
    rng = np.random.default_rng(10 + seed)
    q, qdot = rng.uniform(-3, 3, size=4), rng.normal(scale=2.0, size=4)
    params = arm_dynamics.ArmParameters()
    mass, coriolis = arm_dynamics.mass_matrix_and_coriolis(q, qdot, params)
    np.testing.assert_allclose(mass, arm_dynamics.mass_matrix(q, params), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(coriolis, arm_dynamics.coriolis_vector(q, qdot, params), rtol=1e-12, atol=1e-9)
    data = _set_state(model, q, qdot)
    np.testing.assert_allclose(coriolis, data.qfrc_bias[PAPER_ORDER], atol=1e-9, rtol=1e-9)
