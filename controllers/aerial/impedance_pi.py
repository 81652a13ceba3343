"""The paper's comparison controller: axis-selective impedance control with PI force feedback.

papers/001 Sec. IV-B: "We compare the performance of our proposed MPC against
an impedance controller that employs a PI force-feedback controller on the
force measurements at the EE as used in [14]" ([14]: K. Bodie et al.,
"Active interaction force control for contact-based inspection with a fully
actuated aerial vehicle", IEEE T-RO 37(3), 2021 — a variable axis-selective
impedance control with direct force control along the contact normal, using
an on-board force sensor). The equations of [14] are not reproduced in
papers/001; this module implements that structure from its description
and the contact logic papers/001 Sec. III-B says it shares with [14]:

Contact state (papers/001 Eq. (3)-(6), "computed in a similar fashion as in
[14]"; thresholds f_c and e_p of Table III; the filter gain ``a_lambda`` is
ours)::

    e_p = (p - p_r) . f_r / |f_r|   if |f_r| > 0, else (p - p_r) . z_S        (4)
    lambda_f = l(|f_c,m|, f_c,min, f_c,max),  lambda_e = 1 - l(e_p, e_p,min, e_p,max)   (5)
    lambda_k = lambda_{k-1} + a_lambda (min(lambda_f, lambda_e) - lambda_{k-1})   (6)

with ``l`` the cosine step (3). Axis selection in the (published) surface
frame: ``S_f = lambda z_S z_S^T`` (force-controlled normal), ``S_m = I - S_f``.

Impedance on the motion axes (end-effector point, world frame; unit virtual
mass ratio, i.e. a PID pose law with reference feed-forward; an integral
term with a clamp rejects the constant model mismatch that the real
platform's state estimator absorbs)::

    F_imp = m a_r - K_p e - K_d e' - K_i int(S_m e) + f_r                  (I1)

PI force control along the normal (the PI of [14] / papers/001 Sec. IV-B,
on the *measured* force ``f_c,m`` projected on z_S; ``f_r`` is the force
the end effector should exert on the wall, into it)::

    f_n = f_r,n + k_P (f_r,n - f_m,n) + k_I int lambda (f_r,n - f_m,n) dt     (F1)

(the integral runs while a force is commanded, f_r,n > 0, and is clamped;)
    F = S_m F_imp + lambda z_S (f_n - D_n z_S . v)                          (F2)

Then gravity compensation and the body frame: ``f_a = R^T (F - m g)``.
Attitude: the geometric SO(3) PD of :mod:`pd_pose` (Lee et al. 2010,
Eq. (10)-(11)) with the CoM-offset gravity torque of papers/001 Eq. (2d)
fed forward; no contact-torque feed-forward (papers/001 Sec. IV-C removed it
because FT biases made it destabilizing).

Gains (none are published for this baseline): the motion axes use the same
natural frequency and damping as ``pd_pose`` (4 rad/s, zeta = 1) so the two
baselines differ only in the force loop; K_i = K_p * 1 rad/s; the force PI
(k_P = 0.2, k_I = 5 /s) and D_n = K_d were tuned by us on the ``lab`` preset:
the vehicle pressing on the board is a lightly damped resonance near 10 Hz
(5.2 kg on the board's 2e4 N/m suspension), and with the lab's 2 x 10 ms
latencies and 15 Hz sensor filter k_P = 0.5 made the contact bounce (7 and
8 detachments in two of three seeds); k_P = 0 or 0.2 held contact in all.

Uses only observations and ``task_info`` (mass, inertia, CoM offset,
gravity, surface normal, action bounds); wrench interface.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from interaction_bench.controller import ControllerBase
from interaction_bench.controllers.aerial.pd_pose import body_wrench, load_pose_control, quaternion_to_rotation
from interaction_bench.options import ControllerOptions, option, require

PAPER = "papers/001"


def cosine_step(x: float, lower: float, upper: float) -> float:
    """papers/001 Eq. (3): 0 below ``lower``, 1 above ``upper``, a half cosine between."""
    if x <= lower:
        return 0.0
    if x > upper:
        return 1.0
    return 0.5 * (1.0 - math.cos((x - lower) / (upper - lower) * math.pi))


@dataclasses.dataclass(frozen=True)
class ImpedancePiOptions(ControllerOptions):
    """Options of :class:`ImpedancePiController`."""

    position_natural_frequency_rad_s: float = option(
        4.0, unit="rad/s", low=0.0, low_open=True, high=50.0,
        doc="impedance natural frequency of the motion axes (K_p = m w^2, K_d = 2 zeta w m)",
        source="choice: equal to pd_pose, so the baselines differ only in the force loop",
    )
    position_damping_ratio: float = option(1.0, unit="", low=0.0, low_open=True, high=10.0,
                                           doc="impedance damping ratio", source="choice")
    position_integral_frequency_rad_s: float = option(
        1.0, unit="rad/s", low=0.0, high=20.0,
        doc="integral action on the motion axes, K_i = K_p * value (0: none)", source="choice",
    )
    max_integral_force_N: float = option(10.0, unit="N", low=0.0, high=100.0,
                                         doc="clamp of |K_i int e| per axis (anti-windup)", source="choice")
    attitude_natural_frequency_rad_s: float = option(12.0, unit="rad/s", low=0.0, low_open=True, high=100.0,
                                                     doc="attitude loop natural frequency", source="choice (as pd_pose)")
    attitude_damping_ratio: float = option(1.0, unit="", low=0.0, low_open=True, high=10.0,
                                           doc="attitude loop damping ratio", source="choice (as pd_pose)")
    force_proportional_gain: float = option(0.2, unit="N/N", low=0.0, high=20.0,
                                            doc="k_P of the PI on the measured normal force, Eq. (F1)",
                                            source=f"{PAPER} Sec. IV-B (PI force feedback; value ours)")
    force_integral_gain: float = option(5.0, unit="1/s", low=0.0, high=200.0,
                                        doc="k_I of the PI on the measured normal force, Eq. (F1)",
                                        source=f"{PAPER} Sec. IV-B (PI force feedback; value ours)")
    max_force_correction_N: float = option(10.0, unit="N", low=0.0, high=100.0,
                                           doc="clamp of the PI correction |k_P e_f + k_I int e_f|", source="choice")
    normal_damping_ratio: float = option(1.0, unit="", low=0.0, high=10.0,
                                         doc="D_n along the force-controlled normal, as a fraction of K_d",
                                         source="choice")
    contact_force_min_N: float = option(1.4, unit="N", low=0.0, high=50.0, doc="f_c,min of Eq. (5)",
                                        source=f"{PAPER} Table III")
    contact_force_max_N: float = option(1.6, unit="N", low=0.0, high=50.0, doc="f_c,max of Eq. (5)",
                                        source=f"{PAPER} Table III")
    position_error_min_m: float = option(0.1, unit="m", low=0.0, high=1.0, doc="e_p,min of Eq. (5)",
                                         source=f"{PAPER} Table III")
    position_error_max_m: float = option(0.15, unit="m", low=0.0, high=1.0, doc="e_p,max of Eq. (5)",
                                         source=f"{PAPER} Table III")
    contact_filter_gain: float = option(0.1, unit="", low=0.0, low_open=True, high=1.0,
                                        doc="a_lambda of Eq. (6) (per 10 ms step)", source="choice (not given)")
    max_horizontal_force_N: float = option(30.0, unit="N", low=0.0, low_open=True, high=250.0,
                                           doc="cap on the horizontal commanded force",
                                           source="REFERENCE.md (large lateral forces flip the vehicle)")

    def validate(self) -> None:
        require(self.contact_force_max_N > self.contact_force_min_N,
                "contact_force_max_N must be larger than contact_force_min_N")
        require(self.position_error_max_m > self.position_error_min_m,
                "position_error_max_m must be larger than position_error_min_m")


class ImpedancePiController(ControllerBase):
    """Axis-selective impedance with PI force feedback along the surface normal (see module docstring)."""

    name = "impedance_pi"
    options_class = ImpedancePiOptions

    def __init__(self, **options: Any) -> None:
        self.options = ImpedancePiOptions().updated(options)
        self._last: dict[str, Any] = {}

    def reset(self, task_info: Mapping[str, Any]) -> None:
        o = self.options
        load_pose_control(self, "impedance_pi", task_info, o.position_natural_frequency_rad_s, o.position_damping_ratio,
                          o.attitude_natural_frequency_rad_s, o.attitude_damping_ratio)
        self.period = float(task_info["control_period_s"])
        self.normal = np.asarray(task_info["surface_normal"], dtype=float)
        self.integral_gain = self.position_gain * o.position_integral_frequency_rad_s
        self.normal_damping = o.normal_damping_ratio * self.velocity_gain
        self.contact = 0.0
        self.position_integral = np.zeros(3)
        self.force_integral = 0.0
        self._last = {}

    # ------------------------------------------------------------- laws
    def contact_factor(self, position_error: np.ndarray, reference_force: np.ndarray, measured_force: np.ndarray) -> float:
        """One step of lambda, papers/001 Eq. (4)-(6)."""
        o = self.options
        reference_norm = float(np.linalg.norm(reference_force))
        direction = reference_force / reference_norm if reference_norm > 0 else self.normal
        projected_error = float(position_error @ direction)  # (4)
        force_factor = cosine_step(float(np.linalg.norm(measured_force)), o.contact_force_min_N, o.contact_force_max_N)
        error_factor = 1.0 - cosine_step(projected_error, o.position_error_min_m, o.position_error_max_m)  # (5)
        self.contact += o.contact_filter_gain * (min(force_factor, error_factor) - self.contact)  # (6)
        return self.contact

    def normal_force_command(self, reference_normal: float, measured_normal: float) -> float:
        """Eq. (F1): PI on the measured normal force (integrator gated by lambda, correction clamped)."""
        o = self.options
        error = reference_normal - measured_normal
        if reference_normal > 0.0:  # integrate only while a force is commanded (no wind-up on the approach)
            self.force_integral += self.contact * error * self.period
        if o.force_integral_gain > 0:
            limit = o.max_force_correction_N / o.force_integral_gain
            self.force_integral = min(max(self.force_integral, -limit), limit)
        if self.contact < 0.01 and reference_normal <= 0.0:
            self.force_integral = 0.0
        correction = o.force_proportional_gain * error + o.force_integral_gain * self.force_integral
        correction = min(max(correction, -o.max_force_correction_N), o.max_force_correction_N)
        return reference_normal + correction

    def act(self, observation: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> np.ndarray:
        o = self.options
        n = self.normal
        rotation = quaternion_to_rotation(observation["attitude_quaternion"])
        reference_rotation = quaternion_to_rotation(observation["reference_quaternion"])
        omega = np.asarray(observation["angular_velocity_rad_s"], dtype=float)
        position_error = observation["end_effector_position_m"] - observation["reference_position_m"]
        velocity_error = observation["end_effector_velocity_m_s"] - observation["reference_velocity_m_s"]
        reference_force = np.asarray(observation["reference_force_N"], dtype=float)
        measured_force = np.asarray(observation["contact_force_N"], dtype=float)
        contact = self.contact_factor(position_error, reference_force, measured_force)
        selection_force = contact * np.outer(n, n)
        selection_motion = np.eye(3) - selection_force
        # (I1) impedance on the motion axes, integral on S_m e with a per-axis clamp
        if self.integral_gain > 0:
            self.position_integral += (selection_motion @ position_error) * self.period
            limit = o.max_integral_force_N / self.integral_gain
            np.clip(self.position_integral, -limit, limit, out=self.position_integral)
        impedance = (
            self.mass * np.asarray(observation["reference_acceleration_m_s2"], dtype=float)
            - self.position_gain * position_error
            - self.velocity_gain * velocity_error
            - self.integral_gain * self.position_integral
            + reference_force
        )
        # (F1) PI on the measured normal force, (F2) axis selection
        reference_normal = float(reference_force @ n)
        measured_normal = float(measured_force @ n)
        normal_command = self.normal_force_command(reference_normal, measured_normal)
        normal_velocity = float(np.asarray(observation["end_effector_velocity_m_s"]) @ n)
        force = selection_motion @ impedance + contact * (normal_command - self.normal_damping * normal_velocity) * n
        action, _ = body_wrench(self, force, rotation, reference_rotation, omega, o.max_horizontal_force_N)
        self._last = {
            "lambda": contact,
            "normal_force_command_N": normal_command,
            "measured_normal_force_N": measured_normal,
            "force_integral_N_s": self.force_integral,
            "position_error_norm_m": float(np.linalg.norm(position_error)),
        }
        return action

    def diagnostics(self) -> Mapping[str, Any]:
        return dict(self._last)
