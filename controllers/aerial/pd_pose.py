"""Baseline for AerialPushSlide-v0: end-effector PD pose control with gravity feedforward.

Through the task's *wrench* interface (body-frame force and torque about the
geometric centre O_B). No force feedback: the controller tracks the pose
reference and, optionally, adds the reference contact force as an open-loop
feedforward, so on a rigid-enough wall it presses roughly with the commanded
force (a stiffness/impedance-like behaviour; the paper's comparison
controller adds a PI force loop, Sec. IV). It exists so the task runs end to
end; the paper's NMPC comes in the next issue.

Translation (world frame, end-effector point ``p``, the paper's Eq. (2e) with
``lambda f_c`` replaced by the force feedforward)::

    F = m (a_r - K_p (p - p_r) - K_d (v - v_r)) - m g + f_c^r
    f_a = R_B^T F        (horizontal part of F capped: REFERENCE.md notes
                          that large lateral PD forces saturate rotors and
                          flip the vehicle)

Rotation (body frame; SO(3) error of Lee, Leok, McClamroch, "Geometric
tracking control of a quadrotor UAV on SE(3)", CDC 2010, Eq. (10)-(11))::

    e_R = 1/2 vee(R_r^T R - R^T R_r),   e_w = w - R^T R_r w_r   (w_r = 0 here)
    tau_a = -K_R e_R - K_w e_w + w x J w - r_com x (R^T m g)

The last term is the CoM-offset gravity torque of the paper's Eq. (2d)
(``tau_com``), fed forward: without it the vehicle flips (REFERENCE.md).
Gains are set from natural frequencies and damping ratios with the
published mass and inertia.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from interaction_bench.controller import ControllerBase
from interaction_bench.options import ControllerOptions, option


@dataclasses.dataclass(frozen=True)
class PdPoseOptions(ControllerOptions):
    """Options of :class:`PdPoseController` (gains from natural frequencies and damping ratios)."""

    position_natural_frequency_rad_s: float = option(
        4.0, unit="rad/s", low=0.0, low_open=True, high=50.0,
        doc="end-effector position loop natural frequency (K_p = m w^2, K_d = 2 zeta w m)", source="choice",
    )
    position_damping_ratio: float = option(1.0, unit="", low=0.0, low_open=True, high=10.0,
                                           doc="position loop damping ratio", source="choice")
    attitude_natural_frequency_rad_s: float = option(
        12.0, unit="rad/s", low=0.0, low_open=True, high=100.0,
        doc="attitude loop natural frequency (K_R = J w^2 per principal axis)", source="choice",
    )
    attitude_damping_ratio: float = option(1.0, unit="", low=0.0, low_open=True, high=10.0,
                                           doc="attitude loop damping ratio", source="choice")
    max_horizontal_force_N: float = option(
        30.0, unit="N", low=0.0, low_open=True, high=250.0,
        doc="cap on the horizontal part of the commanded force", source="REFERENCE.md (large lateral PD forces flip the vehicle)",
    )
    force_feedforward: bool = option(True, doc="add the reference contact force as an open-loop feedforward")


def quaternion_to_rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def attitude_error(rotation: np.ndarray, reference_rotation: np.ndarray) -> np.ndarray:
    """``e_R = 1/2 vee(R_r^T R - R^T R_r)`` (Lee et al. 2010, Eq. (10))."""
    skew = reference_rotation.T @ rotation - rotation.T @ reference_rotation
    return 0.5 * np.array([skew[2, 1], skew[0, 2], skew[1, 0]])


def load_pose_control(controller: Any, name: str, task_info: Mapping[str, Any], position_frequency_rad_s: float,
                      position_damping_ratio: float, attitude_frequency_rad_s: float, attitude_damping_ratio: float) -> None:
    """Set what :func:`body_wrench` reads on ``controller``, from the task's nominal parameters.

    The nominal mass, inertia, CoM offset, gravity and action bounds of ``task_info``; the
    position gains m wn^2 and 2 zeta wn m, and per principal axis the attitude gains J wa^2
    and 2 za wa J. Refuses a task that does not take body wrenches.
    """
    if task_info.get("action_level") != "wrench":
        raise ValueError(
            f"{name} needs the task's wrench interface (action_level='wrench'), "
            f"got {task_info.get('action_level')!r}"
        )
    c = controller
    c.task_info = dict(task_info)
    c.mass = float(task_info["mass_kg"])
    c.inertia = np.asarray(task_info["inertia_kg_m2"], dtype=float)
    c.com_offset = np.asarray(task_info["com_offset_m"], dtype=float)
    c.gravity = np.asarray(task_info["gravity_m_s2"], dtype=float)
    c.action_low = np.asarray(task_info["action_low"], dtype=float)
    c.action_high = np.asarray(task_info["action_high"], dtype=float)
    wn, zeta = position_frequency_rad_s, position_damping_ratio
    c.position_gain = c.mass * wn**2
    c.velocity_gain = 2.0 * zeta * wn * c.mass
    wa, za = attitude_frequency_rad_s, attitude_damping_ratio
    principal = np.diag(c.inertia)
    c.attitude_gain = principal * wa**2
    c.rate_gain = 2.0 * za * wa * principal


def body_wrench(controller: Any, force: np.ndarray, rotation: np.ndarray, reference_rotation: np.ndarray,
                omega: np.ndarray, max_horizontal_force_N: float) -> tuple[np.ndarray, np.ndarray]:
    """The body wrench of the pose-controlled baselines (``pd_pose``, ``impedance_pi``).

    ``force`` is the desired world force on the vehicle without gravity. Its horizontal part is
    limited to ``max_horizontal_force_N``, gravity is compensated (``- m g``), the force goes to the
    body frame, and the torque is the attitude PD on ``e_R`` (Lee et al. 2010, Eq. (10)) plus the
    gyroscopic term ω × Jω and the CoM offset's weight torque. Reads the nominal ``mass``,
    ``gravity``, ``inertia``, ``com_offset``, the gains ``attitude_gain`` / ``rate_gain`` and the
    ``action_low`` / ``action_high`` bounds from ``controller``. Returns (action clipped to the
    bounds, e_R).
    """
    c = controller
    up = -c.gravity / np.linalg.norm(c.gravity)
    horizontal = force - (force @ up) * up
    magnitude = np.linalg.norm(horizontal)
    if magnitude > max_horizontal_force_N:
        force = force - horizontal * (1.0 - max_horizontal_force_N / magnitude)
    force = force - c.mass * c.gravity
    body_force = rotation.T @ force
    weight_body = rotation.T @ (c.mass * c.gravity)
    e_r = attitude_error(rotation, reference_rotation)
    torque = -c.attitude_gain * e_r - c.rate_gain * omega + np.cross(omega, c.inertia @ omega) - np.cross(c.com_offset, weight_body)
    return np.clip(np.concatenate([body_force, torque]), c.action_low, c.action_high), e_r


class PdPoseController(ControllerBase):
    """PD pose control of the end effector with gravity (+ CoM torque) and force feedforward."""

    name = "pd_pose"
    options_class = PdPoseOptions

    def __init__(self, **options: Any) -> None:
        self.options = PdPoseOptions().updated(options)
        for key, value in self.options.as_kwargs().items():
            setattr(self, key, value)
        self._last: dict[str, Any] = {}

    def reset(self, task_info: Mapping[str, Any]) -> None:
        load_pose_control(self, "pd_pose", task_info, self.position_natural_frequency_rad_s, self.position_damping_ratio,
                          self.attitude_natural_frequency_rad_s, self.attitude_damping_ratio)
        self._last = {}

    def act(self, observation: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> np.ndarray:
        rotation = quaternion_to_rotation(observation["attitude_quaternion"])
        reference_rotation = quaternion_to_rotation(observation["reference_quaternion"])
        omega = np.asarray(observation["angular_velocity_rad_s"], dtype=float)
        position_error = observation["end_effector_position_m"] - observation["reference_position_m"]
        velocity_error = observation["end_effector_velocity_m_s"] - observation["reference_velocity_m_s"]
        force = self.mass * (
            observation["reference_acceleration_m_s2"]
            - self.position_gain / self.mass * position_error
            - self.velocity_gain / self.mass * velocity_error
        )
        if self.force_feedforward:
            force = force + observation["reference_force_N"]
        action, e_r = body_wrench(self, force, rotation, reference_rotation, omega, self.max_horizontal_force_N)
        self._last = {
            "position_error_norm_m": float(np.linalg.norm(position_error)),
            "attitude_error_norm": float(np.linalg.norm(e_r)),
        }
        return action

    def diagnostics(self) -> Mapping[str, Any]:
        return dict(self._last)
