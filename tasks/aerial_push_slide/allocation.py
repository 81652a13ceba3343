"""Actuator allocation of the tilt-rotor hexacopter (pure functions).

The static allocation of Kamel et al. (Voliro, "The Voliro omniorientational
hexacopter", IEEE RAM 2018) and Allenspach et al. ("Design and optimal control
of a tiltrotor micro-aerial vehicle for efficient omnidirectional flight",
IJRR 2020), used by the paper (papers/001, Sec. III-E, ref. [16]):

* per arm k, the *virtual inputs* ``u_s = f_k sin(alpha_k)``,
  ``u_c = f_k cos(alpha_k)`` with ``f_k`` the arm's total thrust (both rotors)
  and ``alpha_k`` its tilt, make the body wrench linear:
  ``[f_a; tau_a] = A @ u`` with ``A`` a constant 6 x 12 matrix;
* the commanded wrench is allocated by the pseudo-inverse, ``u = pinv(A) w``;
* ``alpha_k = atan2(u_s, u_c)``, ``f_k = sqrt(u_s^2 + u_c^2)`` clipped to the
  arm's limit ``2 f_max`` (both rotors of one arm share one tilt servo, so the
  allocation is per arm, then the thrust is split equally between its top and
  bottom rotor).

Geometry (body frame F_B at the geometric centre, see ``parameters``): arm k
has hinge point ``p_k = l * r_k`` with radial unit vector ``r_k`` (the tilt
axis) and tangential unit vector ``t_k = z_B x r_k``. A tilt ``alpha``
rotates the rotor axis about ``r_k``: ``d_k = cos(alpha) z_B - sin(alpha) t_k``.
The thrust line passes through the hinge axis, so the arm's force
``F_k = u_c z_B - u_s t_k`` acts at ``p_k`` and its torque about O_B is
``p_k x F_k + kappa_k F_k``, where ``kappa_k`` is the arm's net drag-torque
constant: with an equal split and spin directions ``s`` (top) / ``-s``
(bottom), ``kappa_k = s_k (k_m,top - k_m,bottom) / 2`` (drag torque of one
rotor = spin * k_m * thrust along its axis, REFERENCE.md).

The wrench is about the geometric centre O_B, as in the paper's Eq. (2d)-(2e):
the gravity torque of the CoM offset, ``r_com x (R_B^T m g)``, is *not* part
of the allocation; a controller feeds it forward (hover needs
``tau_a = -r_com x (R_B^T m g)``).
"""

from __future__ import annotations

import math

import numpy as np

from interaction_bench.tasks.aerial_push_slide import parameters as P


def arm_drag_coefficients_m(
    top_spin=P.TOP_ROTOR_SPIN,
    drag_top_m: float = P.DRAG_CONSTANT_TOP_M,
    drag_bottom_m: float = P.DRAG_CONSTANT_BOTTOM_M,
) -> np.ndarray:
    """Net drag-torque constant ``kappa_k`` [m] of each arm with an equal thrust split."""
    return np.asarray(top_spin, dtype=float) * 0.5 * (drag_top_m - drag_bottom_m)


def allocation_matrix(
    azimuths_rad=P.ARM_AZIMUTHS_RAD,
    arm_length_m: float = P.ARM_LENGTH_M,
    drag_coefficients_m: np.ndarray | None = None,
) -> np.ndarray:
    """Static allocation matrix ``A`` (6 x 12): body wrench about O_B from virtual inputs.

    Columns ``2k`` and ``2k+1`` belong to arm k's ``u_s`` and ``u_c``:
    ``d wrench / d u_c = [z_B; p_k x z_B + kappa_k z_B]``,
    ``d wrench / d u_s = [-t_k; -(p_k x t_k) - kappa_k t_k]``.
    """
    if drag_coefficients_m is None:
        drag_coefficients_m = arm_drag_coefficients_m()
    z = np.array([0.0, 0.0, 1.0])
    columns = []
    for azimuth, kappa in zip(azimuths_rad, drag_coefficients_m):
        radial = np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
        tangential = np.cross(z, radial)
        hinge = arm_length_m * radial
        column_s = np.concatenate([-tangential, -np.cross(hinge, tangential) - kappa * tangential])
        column_c = np.concatenate([z, np.cross(hinge, z) + kappa * z])
        columns += [column_s, column_c]
    return np.stack(columns, axis=1)


def wrap_angle(angle):
    """Wrap to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2.0 * np.pi)


def unwrap_to(angle, reference):
    """The angle equivalent to ``angle`` (mod 2 pi) nearest to ``reference``.

    atan2 returns tilts in (-pi, pi]; a wrench needing thrust near "downwards"
    flips between +pi and -pi. Measured against the servo's current setpoint,
    the nearest equivalent avoids a full-circle swing (REFERENCE.md).
    """
    reference = np.asarray(reference, dtype=float)
    return reference + wrap_angle(np.asarray(angle, dtype=float) - reference)


def virtual_inputs(arm_thrust_N, tilt_rad) -> np.ndarray:
    """Virtual inputs ``[u_s0, u_c0, u_s1, ...]`` of arm thrusts and tilts."""
    arm_thrust_N = np.asarray(arm_thrust_N, dtype=float)
    tilt_rad = np.asarray(tilt_rad, dtype=float)
    out = np.empty(2 * arm_thrust_N.size)
    out[0::2] = arm_thrust_N * np.sin(tilt_rad)
    out[1::2] = arm_thrust_N * np.cos(tilt_rad)
    return out


def wrench_from_arms(matrix: np.ndarray, arm_thrust_N, tilt_rad) -> np.ndarray:
    """Body wrench [force; torque] about O_B produced by arm thrusts at given tilts."""
    return matrix @ virtual_inputs(arm_thrust_N, tilt_rad)


def allocate(
    wrench,
    pseudo_inverse: np.ndarray,
    max_arm_thrust_N: float,
    tilt_reference_rad=None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Allocate a body wrench: returns (arm thrust [N], tilt [rad], virtual inputs).

    ``u = pinv(A) w``; ``alpha = atan2(u_s, u_c)`` unwrapped to the nearest
    equivalent of ``tilt_reference_rad`` (the servo setpoints; an arm with zero
    demand keeps its reference tilt); arm thrust = ``|(u_s, u_c)|`` clipped to
    ``max_arm_thrust_N`` (the vector is scaled, so the direction is kept). The
    returned virtual inputs are those after clipping, so ``A @ u`` is the
    wrench the actuators can deliver at steady state.
    """
    virtual = pseudo_inverse @ np.asarray(wrench, dtype=float)
    u_s, u_c = virtual[0::2], virtual[1::2]
    thrust = np.hypot(u_s, u_c)
    tilt = np.arctan2(u_s, u_c)
    if tilt_reference_rad is not None:
        reference = np.asarray(tilt_reference_rad, dtype=float)
        tilt = np.where(thrust > 1e-9, unwrap_to(tilt, reference), reference)
    clipped = np.minimum(thrust, max_arm_thrust_N)
    scale = np.divide(clipped, thrust, out=np.ones_like(thrust), where=thrust > 0)
    return clipped, tilt, virtual * np.repeat(scale, 2)


def arm_thrust_along_tilt(virtual, tilt_rad, max_arm_thrust_N: float) -> np.ndarray:
    """Arm thrust from the desired virtual force vector projected on the *actual* tilt.

    ``f_k = clip(u_s sin(alpha) + u_c cos(alpha), 0, f_max)``: while a servo is
    still turning, the arm delivers the component of its demanded force along
    its current axis instead of full thrust in a wrong direction (REFERENCE.md:
    allocating thrust from the servo's actual angle stopped flips after
    large steps). At steady state it equals the allocated thrust.
    """
    virtual = np.asarray(virtual, dtype=float)
    tilt_rad = np.asarray(tilt_rad, dtype=float)
    along = virtual[0::2] * np.sin(tilt_rad) + virtual[1::2] * np.cos(tilt_rad)
    return np.clip(along, 0.0, max_arm_thrust_N)


def split_arm_thrust(arm_thrust_N) -> np.ndarray:
    """Rotor thrusts ``[top0, bottom0, top1, ...]`` (12) from arm thrusts: equal split."""
    return np.repeat(0.5 * np.asarray(arm_thrust_N, dtype=float), 2)


def rotor_speed_from_thrust(thrust_N, thrust_constant=P.THRUST_CONSTANT_N_PER_RAD2_S2):
    """``omega = sqrt(f / k_f)`` [rad/s] (thrust clipped at 0)."""
    return np.sqrt(np.maximum(np.asarray(thrust_N, dtype=float), 0.0) / thrust_constant)


def thrust_from_rotor_speed(speed_rad_s, thrust_constant=P.THRUST_CONSTANT_N_PER_RAD2_S2):
    """``f = k_f omega^2`` [N] (rotors do not reverse: negative speeds give 0 thrust)."""
    speed = np.maximum(np.asarray(speed_rad_s, dtype=float), 0.0)
    return thrust_constant * speed**2


def hover_wrench(mass_kg: float, com_offset_m, body_rotation, gravity_m_s2: float = P.GRAVITY_M_S2):
    """Body wrench about O_B that holds the vehicle still at attitude ``body_rotation``.

    Force ``-R^T m g`` and torque ``-r_com x (R^T m g)`` (paper Eq. (2d), the
    tau_com term), with ``g = (0, 0, -gravity)`` in MuJoCo's z-up world.
    """
    weight_body = np.asarray(body_rotation).T @ np.array([0.0, 0.0, -mass_kg * gravity_m_s2])
    return np.concatenate([-weight_body, -np.cross(com_offset_m, weight_body)])
