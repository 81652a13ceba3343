"""The controller's model of the two-link sampler: Eqs. (3)-(24) of papers/000.

Pure functions of the paper's generalized coordinates ``q = [theta1, theta2, x, y]``
(Eq. 2) and the *nominal* parameters a task publishes (``task_info["nominal"]``).
Nothing here knows about MuJoCo; tests compare these formulas with the
simulator's mass matrix and bias forces.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ArmParameters:
    """Sec. IV parameter values (SI units). ``sampler_mass_kg`` is the *nominal* m_s."""

    bus_mass_kg: float = 420.0  # m_sc
    link1_mass_kg: float = 1.0  # m_1
    link2_mass_kg: float = 1.0  # m_2
    sampler_mass_kg: float = 1.0  # m_s
    link1_length_m: float = 2.0  # L_1
    link2_length_m: float = 2.0  # L_2
    link1_com_m: float = 1.0  # R_1
    link2_com_m: float = 1.0  # R_2
    link1_inertia_kg_m2: float = 1.0 / 3.0  # I_1 (about its centre of mass)
    link2_inertia_kg_m2: float = 1.0 / 3.0  # I_2

    @classmethod
    def from_task_info(cls, nominal: Mapping[str, float]) -> "ArmParameters":
        names = cls.__dataclass_fields__.keys()
        return cls(**{k: float(nominal[k]) for k in names if k in nominal})

    @property
    def total_mass_kg(self) -> float:
        """m_0 = m_sc + m_1 + m_2 + m_s (Sec. III.A, after Eq. 30)."""
        return self.bus_mass_kg + self.link1_mass_kg + self.link2_mass_kg + self.sampler_mass_kg


def velocity_jacobians(q: np.ndarray, p: ArmParameters) -> dict[str, np.ndarray]:
    """The matrices A(q)...F(q) of Eqs. (9)-(14) (centre-of-mass velocity Jacobians)."""
    theta1, theta2 = q[0], q[1]
    s1, c1 = np.sin(theta1), np.cos(theta1)
    s12, c12 = np.sin(theta1 + theta2), np.cos(theta1 + theta2)
    L1, L2, R1, R2 = p.link1_length_m, p.link2_length_m, p.link1_com_m, p.link2_com_m
    return {
        "A": np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]),  # Eq. (9), sampler
        "B": np.array([[-R1 * s1, 0.0, 1.0, 0.0], [R1 * c1, 0.0, 0.0, 1.0]]),  # Eq. (10), link 1
        "C": np.array(  # Eq. (11), link 2
            [[-L1 * s1 - R2 * s12, -R2 * s12, 1.0, 0.0], [L1 * c1 + R2 * c12, R2 * c12, 0.0, 1.0]]
        ),
        "D": np.array(  # Eq. (12), bus
            [[-L1 * s1 - L2 * s12, -L2 * s12, 1.0, 0.0], [L1 * c1 + L2 * c12, L2 * c12, 0.0, 1.0]]
        ),
        "E": np.array([[1.0, 0.0, 0.0, 0.0]]),  # Eq. (13)
        "F": np.array([[1.0, 1.0, 0.0, 0.0]]),  # Eq. (14)
    }


def mass_matrix(q: np.ndarray, p: ArmParameters) -> np.ndarray:
    """Generalized mass matrix M(q), Eq. (16)."""
    J = velocity_jacobians(q, p)
    return (
        p.sampler_mass_kg * J["A"].T @ J["A"]
        + p.link1_mass_kg * J["B"].T @ J["B"]
        + p.link2_mass_kg * J["C"].T @ J["C"]
        + p.bus_mass_kg * J["D"].T @ J["D"]
        + p.link1_inertia_kg_m2 * J["E"].T @ J["E"]
        + p.link2_inertia_kg_m2 * J["F"].T @ J["F"]
    )


def mass_matrix_derivatives(q: np.ndarray, p: ArmParameters) -> np.ndarray:
    """The stacked partial derivatives dM/dq_i, i = 1..4 (Eq. 18), shape (4, 4, 4).

    M depends on theta1 and theta2 only, so the x and y blocks are zero.
    Computed analytically from the Jacobians: d(m J^T J) = m (dJ^T J + J^T dJ).
    """
    theta1, theta2 = q[0], q[1]
    s1, c1 = np.sin(theta1), np.cos(theta1)
    s12, c12 = np.sin(theta1 + theta2), np.cos(theta1 + theta2)
    L1, L2, R1, R2 = p.link1_length_m, p.link2_length_m, p.link1_com_m, p.link2_com_m
    J = velocity_jacobians(q, p)
    # derivatives of each Jacobian with respect to theta1 and theta2
    dB1 = np.array([[-R1 * c1, 0, 0, 0], [-R1 * s1, 0, 0, 0]])
    dC1 = np.array([[-L1 * c1 - R2 * c12, -R2 * c12, 0, 0], [-L1 * s1 - R2 * s12, -R2 * s12, 0, 0]])
    dC2 = np.array([[-R2 * c12, -R2 * c12, 0, 0], [-R2 * s12, -R2 * s12, 0, 0]])
    dD1 = np.array([[-L1 * c1 - L2 * c12, -L2 * c12, 0, 0], [-L1 * s1 - L2 * s12, -L2 * s12, 0, 0]])
    dD2 = np.array([[-L2 * c12, -L2 * c12, 0, 0], [-L2 * s12, -L2 * s12, 0, 0]])

    def sym(mass: float, jac: np.ndarray, djac: np.ndarray) -> np.ndarray:
        return mass * (djac.T @ jac + jac.T @ djac)

    dM = np.zeros((4, 4, 4))
    dM[0] = (
        sym(p.link1_mass_kg, J["B"], dB1)
        + sym(p.link2_mass_kg, J["C"], dC1)
        + sym(p.bus_mass_kg, J["D"], dD1)
    )
    dM[1] = sym(p.link2_mass_kg, J["C"], dC2) + sym(p.bus_mass_kg, J["D"], dD2)
    return dM


def damping_matrix(q: np.ndarray, qdot: np.ndarray, p: ArmParameters) -> np.ndarray:
    """D(q, q_dot) of Eq. (24): (dM/dq)^T (q_dot kron I_4) - 1/2 [I_4 kron q_dot^T] dM/dq.

    The first term is M_dot (Eq. 21); row k of the second is 1/2 q_dot^T dM/dq_k.
    D(q, q_dot) q_dot is the Coriolis/centrifugal vector of Eq. (23).
    """
    dM = mass_matrix_derivatives(q, p)
    m_dot = np.tensordot(qdot, dM, axes=(0, 0))  # sum_i q_dot_i dM/dq_i, Eq. (21)
    half_gradient = 0.5 * np.einsum("kij,i->kj", dM, qdot)  # row k: 1/2 q_dot^T dM/dq_k
    return m_dot - half_gradient


def coriolis_vector(q: np.ndarray, qdot: np.ndarray, p: ArmParameters) -> np.ndarray:
    """h(q, q_dot) = D(q, q_dot) q_dot (Eqs. 23-24)."""
    return damping_matrix(q, qdot, p) @ qdot


#: Eq. (26): generalized force of the two torques, Q_theta = TORQUE_MAP @ [tau1, tau2]
#: (the matrix the paper calls L in Eq. 31).
TORQUE_MAP = np.array([[1.0, 1.0], [0.0, 1.0]])


def generalized_force(
    torques: np.ndarray, friction_force_N: float, contact_force_N: float
) -> np.ndarray:
    """Q of Eq. (26) for q = [theta1, theta2, x, y]."""
    tau1, tau2 = torques
    return np.array([tau1 + tau2, tau2, friction_force_N, contact_force_N])


def mass_matrix_and_coriolis(
    q: np.ndarray, qdot: np.ndarray, p: ArmParameters
) -> tuple[np.ndarray, np.ndarray]:
    """M(q) of Eq. (16) and h = D(q, q_dot) q_dot of Eq. (24) in closed form (the control-loop path).

    Same quantities as :func:`mass_matrix` and :func:`coriolis_vector` (a test
    checks they agree to rounding), written with the lumped constants of the
    kinetic energy (15) instead of Jacobian products:

        T = 1/2 m0 |p_dot|^2 + A w1 (p_dot . n1) + B w12 (p_dot . n12)
            + 1/2 C1 w1^2 + 1/2 C2 w12^2 + C12 w1 w12 cos(theta2),

    with w1 = theta1_dot, w12 = theta1_dot + theta2_dot, n1 = (-sin th1, cos th1),
    n12 = (-sin th12, cos th12), A = m1 R1 + (m2 + m_sc) L1, B = m2 R2 + m_sc L2,
    C1 = m1 R1^2 + (m2 + m_sc) L1^2 + I1, C2 = m2 R2^2 + m_sc L2^2 + I2,
    C12 = (m2 R2 + m_sc L2) L1. Then h = M_dot q_dot - dT/dq (Eqs. 20-24).
    """
    theta1, theta2 = float(q[0]), float(q[1])
    w1, w2, vx, vy = (float(v) for v in qdot)
    w12 = w1 + w2
    s1, c1 = np.sin(theta1), np.cos(theta1)
    s12, c12 = np.sin(theta1 + theta2), np.cos(theta1 + theta2)
    s2, c2 = np.sin(theta2), np.cos(theta2)
    upper = p.link2_mass_kg + p.bus_mass_kg
    a = p.link1_mass_kg * p.link1_com_m + upper * p.link1_length_m
    b = p.link2_mass_kg * p.link2_com_m + p.bus_mass_kg * p.link2_length_m
    c1_ = p.link1_mass_kg * p.link1_com_m**2 + upper * p.link1_length_m**2 + p.link1_inertia_kg_m2
    c2_ = p.link2_mass_kg * p.link2_com_m**2 + p.bus_mass_kg * p.link2_length_m**2 + p.link2_inertia_kg_m2
    c12_ = b * p.link1_length_m
    m0 = p.total_mass_kg
    m13 = -a * s1 - b * s12
    m14 = a * c1 + b * c12
    m12 = c2_ + c12_ * c2
    mass = np.array(
        [
            [c1_ + c2_ + 2.0 * c12_ * c2, m12, m13, m14],
            [m12, c2_, -b * s12, b * c12],
            [m13, -b * s12, m0, 0.0],
            [m14, b * c12, 0.0, m0],
        ]
    )
    # time derivatives of the theta-dependent entries
    d11 = -2.0 * c12_ * s2 * w2
    d12 = -c12_ * s2 * w2
    d13 = -a * c1 * w1 - b * c12 * w12
    d14 = -a * s1 * w1 - b * s12 * w12
    d23 = -b * c12 * w12
    d24 = -b * s12 * w12
    # dT/dtheta1 and dT/dtheta2
    along12 = b * w12 * (-c12 * vx - s12 * vy)
    dt_dtheta1 = a * w1 * (-c1 * vx - s1 * vy) + along12
    dt_dtheta2 = along12 - c12_ * w1 * w12 * s2
    coriolis = np.array(
        [
            d11 * w1 + d12 * w2 + d13 * vx + d14 * vy - dt_dtheta1,
            d12 * w1 + d23 * vx + d24 * vy - dt_dtheta2,
            d13 * w1 + d23 * w2,
            d14 * w1 + d24 * w2,
        ]
    )
    return mass, coriolis
