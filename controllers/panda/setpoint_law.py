"""The setpoint law (33) of the robust LQR, and how it closes the loop with the human (23).

Eq. (33) prints ``x_dot^d = -b^T S eta`` (integrate the result as the impedance
setpoint) with ``eta = [x_dot_t, x_t, e_F]`` and ``e_F = F^d - F_h`` the force
error. That reading does not match the model the Riccati equation was solved
for: in (24) the input is ``x^d`` (not its rate) and row 3 makes the third
state the *integral* of ``K_h x_t``. :class:`SetpointReading` lists three
readings; :func:`coupled_closed_loop` builds each one's closed loop with the
coupled human-robot model (23), ``M x'' + D x' + (K + K_h) x = K x^d + K_h x_h^0``.

Shipped reading (:attr:`SetpointReading.POSITION_FORCE_INTEGRAL`)::

    x^d = x_origin - b^T S eta,   eta = [x_dot_t, x_t - x_origin, integral of (F^d - F_h) dt]

It is the LQR exactly as designed (input ``x^d``, row 3 an integrator), so the
closed loop is ``A - b b^T S`` for the true human stiffness; the integral state
gives zero steady-state human force (the setpoint ends at the human's
equilibrium). ``x_origin`` (the position when the law starts) only makes the
start bumpless. On the tuning grid (K_t in [250, 1500], zeta in [0.4, 2], q3 in
[0.02, 10]) x true human stiffness 0.5..1.5 x nominal, it is stable in every
case for each axis's K_h, with the design U = +0.5 K_h or -0.5 K_h; (33) as
printed is unstable in 93-100 % of those cases (``tests/test_panda_riccati.py``).
"""

from __future__ import annotations

import enum
import math

import numpy as np
import scipy.linalg

from interaction_bench.controllers.panda.riccati import setpoint_gain, solve_robust_riccati


class SetpointReading(enum.Enum):
    #: x^d = -b^T S eta, e_F = integral of the force error (shipped)
    POSITION_FORCE_INTEGRAL = "position_force_integral"
    #: x^d = -b^T S eta, e_F = the force error itself (stable, leaves a residual force)
    POSITION_FORCE_ERROR = "position_force_error"
    #: (33) as printed: x_dot^d = -b^T S eta integrated, e_F = the force error
    VELOCITY_AS_PRINTED = "velocity_as_printed"


def coupled_closed_loop(
    reading: SetpointReading, M_t: float, D_t: float, K_t: float, K_h_true: float, gain: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Closed loop of a setpoint reading with the coupled model (23), for a true stiffness.

    Returns ``(A_cl, B_cl, C_F, D_F)``: ``xi_dot = A_cl xi + B_cl x_h^0`` and the human
    force ``F_h = C_F xi + D_F x_h^0``. ``gain`` is ``b^T S`` (3,). States: ``[x_dot, x, z]``
    (z = integral of e_F), ``[x_dot, x]``, ``[x_dot, x, x^d]`` for the three readings.
    """
    g1, g2, g3 = (float(v) for v in gain)
    M, D, K, Kh = M_t, D_t, K_t, K_h_true
    if reading is SetpointReading.POSITION_FORCE_INTEGRAL:
        A = np.array(
            [
                [(-D - K * g1) / M, (-(K + Kh) - K * g2) / M, -K * g3 / M],
                [1.0, 0.0, 0.0],
                [0.0, Kh, 0.0],  # z_dot = e_F = F^d - F_h = K_h (x - x_h^0)
            ]
        )
        B = np.array([Kh / M, 0.0, -Kh])
        C = np.array([0.0, -Kh, 0.0])
    elif reading is SetpointReading.POSITION_FORCE_ERROR:
        A = np.array([[(-D - K * g1) / M, (-(K + Kh) - K * (g2 + g3 * Kh)) / M], [1.0, 0.0]])
        B = np.array([(Kh + K * g3 * Kh) / M, 0.0])
        C = np.array([0.0, -Kh])
    elif reading is SetpointReading.VELOCITY_AS_PRINTED:
        A = np.array(
            [
                [-D / M, -(K + Kh) / M, K / M],
                [1.0, 0.0, 0.0],
                [-g1, -(g2 + g3 * Kh), 0.0],
            ]
        )
        B = np.array([Kh / M, 0.0, g3 * Kh])
        C = np.array([0.0, -Kh, 0.0])
    else:  # pragma: no cover
        raise ValueError(f"unknown reading {reading!r}")
    return A, B, C, Kh


def human_step_response(
    reading: SetpointReading,
    M_t: float,
    D_t: float,
    K_t: float,
    K_h_true: float,
    gain: np.ndarray,
    step_m: float,
    duration_s: float,
    sample_time_s: float = 0.01,
) -> tuple[np.ndarray, np.ndarray]:
    """Human force F_h(t) [N] after the human's equilibrium x_h^0 steps by ``step_m`` at t = 0.

    Exact samples of the linear closed loop (the augmented system's matrix
    exponential over one sample, applied repeatedly), from rest with zero force.
    Returns ``(times_s, force_N)``.
    """
    A, B, C, D_F = coupled_closed_loop(reading, M_t, D_t, K_t, K_h_true, gain)
    n = A.shape[0]
    augmented = np.zeros((n + 1, n + 1))
    augmented[:n, :n] = A
    augmented[:n, n] = B * step_m
    transition = scipy.linalg.expm(augmented * sample_time_s)
    count = int(round(duration_s / sample_time_s)) + 1
    state = np.zeros(n + 1)
    state[n] = 1.0
    force = np.empty(count)
    for i in range(count):
        force[i] = C @ state[:n] + D_F * step_m
        state = transition @ state
    return np.arange(count) * sample_time_s, force


class RobustLqrSetpoint:
    """Online setpoint deformation of one translational axis (shipped reading of (33)).

    Holds the integral of the force error; ``update`` returns the impedance
    setpoint ``x^d`` [m]. The gain ``b^T S`` is computed once, in closed form
    (:func:`solve_robust_riccati`), from the impedance and LQR parameters.
    """

    def __init__(
        self,
        mass_kg: float,
        damping_N_s_per_m: float,
        stiffness_N_per_m: float,
        human_stiffness_N_per_m: float,
        stiffness_uncertainty_N_per_m: float,
        q1: float,
        q2: float,
        q3: float,
        beta: float,
        desired_force_N: float = 0.0,
        force_error_limit_N: float | None = None,
    ) -> None:
        if force_error_limit_N is not None and not (math.isfinite(force_error_limit_N) and force_error_limit_N > 0.0):
            raise ValueError(f"force_error_limit_N must be None or finite and > 0, got {force_error_limit_N!r}")
        self.riccati = solve_robust_riccati(
            mass_kg, damping_N_s_per_m, stiffness_N_per_m, human_stiffness_N_per_m,
            stiffness_uncertainty_N_per_m, q1, q2, q3, beta,
        )
        g = setpoint_gain(self.riccati, mass_kg, stiffness_N_per_m)
        self.gain_velocity, self.gain_position, self.gain_force_integral = (float(v) for v in g)
        self.desired_force_N = float(desired_force_N)
        self.force_error_limit_N = None if force_error_limit_N is None else float(force_error_limit_N)
        self.origin_m = 0.0
        self.force_error_integral_N_s = 0.0
        self.limited_steps = 0

    @property
    def gain(self) -> np.ndarray:
        return np.array([self.gain_velocity, self.gain_position, self.gain_force_integral])

    def reset(self, origin_m: float) -> None:
        self.origin_m = float(origin_m)
        self.force_error_integral_N_s = 0.0
        self.limited_steps = 0

    def update(self, position_m: float, velocity_m_s: float, human_force_N: float, dt_s: float) -> float:
        """One control period: integrate e_F = F^d - F_h, return x^d = origin - b^T S eta.

        A force impulse ``J`` [N s] steps ``x^d`` by ``g3 J`` with ``g3 = sqrt(q3 + beta^2)``
        (``b^T S e_3 = (K_t/M_t) S13`` and ``S13 = sqrt(q3 + beta^2)/omega^2``, (35)), whatever
        K_t and zeta_t are. With ``force_error_limit_N`` (a change of method, off by
        default: the paper integrates the whole measured force) ``e_F`` is clipped to
        +-limit before it is integrated -- the largest force attributed to the human's
        intention; what a rigid contact adds beyond it (an impact's kN-per-ms sample) is
        not integrated into the setpoint (docs/panda_results.md, "Contact").
        """
        error = self.desired_force_N - human_force_N
        limit = self.force_error_limit_N
        if limit is not None and not -limit <= error <= limit:
            error = limit if error > limit else -limit
            self.limited_steps += 1
        self.force_error_integral_N_s += error * dt_s
        return self.origin_m - (
            self.gain_velocity * velocity_m_s
            + self.gain_position * (position_m - self.origin_m)
            + self.gain_force_integral * self.force_error_integral_N_s
        )

    def hold_output(self, setpoint_m: float, position_m: float, velocity_m_s: float) -> None:
        """Anti-windup by back-calculation: set the integral so the law outputs ``setpoint_m`` now."""
        self.force_error_integral_N_s = (
            self.origin_m - setpoint_m - self.gain_velocity * velocity_m_s
            - self.gain_position * (position_m - self.origin_m)
        ) / self.gain_force_integral


def slowest_time_constant_s(A_cl: np.ndarray) -> float:
    """-1 / max Re(eig): the slowest closed-loop time constant (inf if not stable)."""
    worst = float(np.max(np.linalg.eigvals(A_cl).real))
    return -1.0 / worst if worst < 0.0 else math.inf
