"""The feedback-linearized contact dynamics, Eqs. (32)-(39) of papers/000, re-derived.

State zeta = [theta1_dot, theta2_dot, x_dot, y_dot, e] with e = F_c - F_d
(Eqs. 32, 34), input tau_f (the feedforward of Eq. 31, m/s^2), disturbance F_f:

    zeta_dot = A(theta, q_dot) zeta + B(theta) tau_f + E(theta) F_f + a(theta)    (Eq. 33)

Derivation (see ``feedback_linearization``): with Eq. (31),
p_ddot = tau_f - xi [1; 0] F_f, and from the second block row of Eq. (1)

    theta_ddot = M2^-T ([F_f; F_c] - h_p - m0 p_ddot),   h_p = D21 theta_dot,

where D21 = dM2^T/dt is the lower-left block of D (Eq. 24; its lower-right
block is exactly zero). With F_c = e + F_d and, for the Kelvin-Voigt law (27),
e_dot = -k_s y_dot - c_s y_ddot:

    A = [[-M2^-T D21, 0, 0, M2^-T [0; 1]],        (theta_dot rows)
         [0,          0, 0, 0           ],        (x_dot, y_dot rows)
         [0, 0,  0, -k_s, 0             ]]        (e row)
    B = [[-m0 M2^-T], [I_2], [0, -c_s]]
    E = [[M2^-T (I_2 + m0 xi) [1; 0]], [-xi [1; 0]], [c_s [0 1] xi [1; 0]]]
    a = [[M2^-T [0; 1] F_d], [0; 0], [0]].

Deviations from the printed Eqs. (35)-(37), each checked against the nonlinear
model in tests/test_spacecraft_fl.py:
* the theta_dot rows of B (36) carry -M2^-T m0, not +M2^-T m0;
* (35) omits the affine term a (the contact force F_d that the arm carries);
* the friction column (37): the p rows are -xi[1;0] (the paper: +xi[1;0]), the
  e row +c_s[0 1]xi[1;0] (the paper: -), and the theta rows carry the extra
  m0 M2^-T xi [1;0] from the sampler's friction-driven acceleration.

The (x_dot, y_dot, e) block is independent of the arm rates (Eq. 39), which is
what the robust controller designs on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from interaction_bench.controllers.spacecraft.arm_dynamics import ArmParameters, damping_matrix
from interaction_bench.controllers.spacecraft.feedback_linearization import arm_partition

#: Output / state dimension p of zeta (Eq. 34) and input dimension m of tau_f.
STATE_DIM = 5
INPUT_DIM = 2
#: Indices of chi = [x_dot, y_dot, e] inside zeta (Sec. III.B).
CHI_INDICES = (2, 3, 4)


@dataclass(frozen=True)
class LinearizedContactModel:
    """Matrices of Eq. (33) at one configuration (continuous time, SI units)."""

    state_matrix: np.ndarray  # A, 5x5
    input_matrix: np.ndarray  # B, 5x2
    friction_matrix: np.ndarray  # E, 5 (column)
    affine_term: np.ndarray  # a, 5


def linearized_contact_model(
    theta: np.ndarray,
    q_dot: np.ndarray,
    stiffness_N_per_m: float,
    damping_N_s_per_m: float,
    params: ArmParameters,
    desired_force_N: float = 0.0,
) -> LinearizedContactModel:
    """Eq. (33) with the corrected (35)-(38) (module docstring) at (theta, q_dot)."""
    q = np.array([theta[0], theta[1], 0.0, 0.0])
    part = arm_partition(q, q_dot, params)
    d21 = damping_matrix(q, q_dot, params)[2:, :2]
    m2_inv_t = part.coupling_inverse_transpose
    m0 = part.total_mass_kg
    xi_col = part.friction_coupling[:, 0]

    state = np.zeros((STATE_DIM, STATE_DIM))
    state[:2, :2] = -m2_inv_t @ d21
    state[:2, 4] = m2_inv_t[:, 1]
    state[4, 3] = -stiffness_N_per_m

    inputs = np.zeros((STATE_DIM, INPUT_DIM))
    inputs[:2] = -m0 * m2_inv_t
    inputs[2:4] = np.eye(2)
    inputs[4, 1] = -damping_N_s_per_m

    friction = np.zeros(STATE_DIM)
    friction[:2] = m2_inv_t @ (np.array([1.0, 0.0]) + m0 * xi_col)
    friction[2:4] = -xi_col
    friction[4] = damping_N_s_per_m * xi_col[1]

    affine = np.zeros(STATE_DIM)
    affine[:2] = m2_inv_t[:, 1] * desired_force_N
    return LinearizedContactModel(state, inputs, friction, affine)


def robust_design_model(stiffness_N_per_m: float, damping_N_s_per_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(A_bar, B_bar) of Eq. (39): the chi = [x_dot, y_dot, e] block of Eq. (33)."""
    a_bar = np.zeros((3, 3))
    a_bar[2, 1] = -stiffness_N_per_m
    b_bar = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, -damping_N_s_per_m]])
    return a_bar, b_bar


def zero_order_hold(state_matrix: np.ndarray, input_matrix: np.ndarray, sample_time_s: float):
    """Exact ZOH discretization: A_d = e^{A T}, B_d = int_0^T e^{A s} ds B (Sec. III.B)."""
    n, m = input_matrix.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = state_matrix
    block[:n, n:] = input_matrix
    exp = scipy.linalg.expm(block * sample_time_s)
    return exp[:n, :n], exp[:n, n:]
