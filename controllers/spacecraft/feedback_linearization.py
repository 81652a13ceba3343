"""Feedback linearization of the sampler arm, Eqs. (30)-(31) of papers/000.

The controller's nominal model (``arm_dynamics``) is

    M(q) q_ddot + h(q, q_dot) = Q,    Q = [L tau; F_f; F_c]            (Eqs. 1, 26)

with q = [theta, p], theta = [theta1, theta2], p = [x, y] and the 2x2 partitions
M = [[M1, M2], [M2^T, m0 I]] (Eq. 30). Writing h = [h_theta; h_p], the two block
rows are

    M1 theta_ddot + M2 p_ddot + h_theta = L tau
    M2^T theta_ddot + m0 p_ddot + h_p   = [F_f; F_c].

Eliminating theta_ddot with the second row and choosing

    L tau = h_theta - M1 M2^-T h_p + M1 M2^-T [0; 1] F_c + S tau_f,
    S = M2 - m0 M1 M2^-T,                                                (Eq. 31)

gives p_ddot = tau_f - xi [1; 0] F_f with xi = S^-1 M1 M2^-T (Eq. 38): the
sampler acceleration is the feedforward tau_f, up to the (unmeasured) friction.

Deviation from the paper: Eq. (31) is printed with the partition D = [[D1, D2],
[D2^T, 0]] of Eq. (30), i.e. h_theta = D1 theta_dot + D2 p_dot and
h_p = D2^T theta_dot. That partition does not hold (the lower-left block of D is
dM2^T/dt, not the transpose of the upper-right block; they differ by up to
1.6e3 at the paper's configuration). Here h = D(q, q_dot) q_dot is used in
full, which makes the cancellation exact for the nominal model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from interaction_bench.controllers.spacecraft.arm_dynamics import (
    TORQUE_MAP,
    ArmParameters,
    mass_matrix_and_coriolis,
)

_TORQUE_MAP_INVERSE = np.linalg.inv(TORQUE_MAP)


@dataclass(frozen=True)
class ArmPartition:
    """The 2x2 blocks of Eq. (30) at one state and the derived S and xi (Eqs. 31, 38)."""

    mass_theta: np.ndarray  # M1
    mass_coupling: np.ndarray  # M2
    total_mass_kg: float  # m0
    coriolis_theta: np.ndarray  # h_theta (first two entries of h = D q_dot)
    coriolis_position: np.ndarray  # h_p (last two entries)
    coupling_inverse_transpose: np.ndarray  # M2^-T
    schur: np.ndarray  # S = M2 - m0 M1 M2^-T
    friction_coupling: np.ndarray  # xi = S^-1 M1 M2^-T (Eq. 38)


def arm_partition(q: np.ndarray, q_dot: np.ndarray, params: ArmParameters) -> ArmPartition:
    """Blocks of M and h (Eq. 30, with the full Coriolis vector) at state (q, q_dot)."""
    mass, coriolis = mass_matrix_and_coriolis(q, q_dot, params)
    m1 = mass[:2, :2]
    m2 = mass[:2, 2:]
    m0 = float(mass[2, 2])  # = params.total_mass_kg (M's lower-right block is m0 I)
    m2_inv_t = np.linalg.inv(m2.T)
    m1_m2_inv_t = m1 @ m2_inv_t
    schur = m2 - m0 * m1_m2_inv_t
    xi = np.linalg.solve(schur, m1_m2_inv_t)
    return ArmPartition(m1, m2, m0, coriolis[:2], coriolis[2:], m2_inv_t, schur, xi)


def feedback_linearizing_torques(
    q: np.ndarray,
    q_dot: np.ndarray,
    contact_force_N: float,
    feedforward: np.ndarray,
    params: ArmParameters,
) -> np.ndarray:
    """The torques [tau1, tau2] of Eq. (31) (full Coriolis vector, see module docstring).

    ``feedforward`` is tau_f = [tau_1f, tau_2f], the commanded sampler acceleration
    in m/s^2 (Eq. 33: p_ddot = tau_f for zero friction). ``contact_force_N`` is the
    measured F_c. q = [theta1, theta2, x, y]; x and y do not enter M or h.
    """
    mass, coriolis = mass_matrix_and_coriolis(q, q_dot, params)
    return feedback_linearizing_torques_from_terms(mass, coriolis, contact_force_N, feedforward)


def feedback_linearizing_torques_from_terms(
    mass: np.ndarray, coriolis: np.ndarray, contact_force_N: float, feedforward: np.ndarray
) -> np.ndarray:
    """Eq. (31) given M(q) and h = D(q, q_dot) q_dot (the pure algebra of the law)."""
    m1 = mass[:2, :2]
    m2 = mass[:2, 2:]
    m0 = mass[2, 2]
    # M2^-T by the 2x2 adjugate formula (np.linalg.solve costs ~15 us at this size)
    det = m2[0, 0] * m2[1, 1] - m2[0, 1] * m2[1, 0]
    m2_inv_t = np.array([[m2[1, 1], -m2[1, 0]], [-m2[0, 1], m2[0, 0]]]) / det
    m1_m2_inv_t = m1 @ m2_inv_t
    rhs = (
        coriolis[:2]
        - m1_m2_inv_t @ coriolis[2:]
        + m1_m2_inv_t[:, 1] * contact_force_N
        + (m2 - m0 * m1_m2_inv_t) @ feedforward
    )
    return _TORQUE_MAP_INVERSE @ rhs
