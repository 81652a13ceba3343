"""The controller's linearized model (33) against the MuJoCo simulator of the task.

Under the feedback linearization (31) with a constant feedforward tau_f, one
control step of the simulator must match one step of zeta_dot = A zeta + B tau_f
+ E F_f + a (the re-derived Eqs. 35-38) started from the same measured state.

The torques are held over the 0.5 ms period while the surface force keeps
changing; (31) cancels the force measured at the start of the step, so the
light sampler also feels delta F ~ (F_{k+1} - F_k) / 2 on average (normal and
friction force alike). Its effect follows from the same derivation (p_ddot gets
-xi delta F, theta_ddot M2^-T (delta F + m0 xi delta F)) and is added to the
prediction.
"""

import gymnasium
import numpy as np
import pytest

import interaction_bench  # noqa: F401
from interaction_bench.controllers.spacecraft.arm_dynamics import ArmParameters
from interaction_bench.controllers.spacecraft.contact_control import ContactForceController, read_measurement
from interaction_bench.controllers.spacecraft.feedback_linearization import arm_partition
from interaction_bench.controllers.spacecraft.linearized_model import linearized_contact_model
from interaction_bench.controller import public_info

TASK = "interaction_bench/SpacecraftSampling-v0"


class ConstantFeedforward(ContactForceController):
    def __init__(self, feedforward):
        super().__init__()
        self.feedforward = np.asarray(feedforward, dtype=float)

    def contact_feedforward(self, measurement):
        return self.feedforward


@pytest.mark.parametrize("friction,feedforward", [(0.0, [0.3, -0.8]), (0.5, [4.0, -0.8])])
def test_linearized_model_predicts_one_simulator_step_under_feedback_linearization(friction, feedforward):
    """With friction the sampler must slide (|x_dot| above the 1e-4 m/s band of Eq. 29):
    inside the band the regularized friction is a stiff damper that changes within a step."""
    stiffness, damping = 2000.0, 50.0
    env = gymnasium.make(
        TASK, contact_model="kelvin_voigt", stiffness=stiffness, damping=damping, friction=friction,
        initial_height=0.002, contact_duration=0.2,
    )
    controller = ConstantFeedforward(feedforward)
    observation, info = env.reset(seed=0)
    controller.reset(env.unwrapped.task_info)
    params = ArmParameters.from_task_info(env.unwrapped.task_info["nominal"])
    period = env.unwrapped.task_info["control_period_s"]
    desired = env.unwrapped.task_info["desired_contact_force_N"]
    checked = 0
    errors, scales = [], []
    for _ in range(300):
        in_contact = info["phase"] == 1
        friction_before = info["ground_truth"]["friction_force_N"]
        measurement = read_measurement(observation)
        action = controller.act(observation, public_info(info))
        observation, _, _, _, info = env.step(action)
        after = read_measurement(observation)
        if not (in_contact and info["phase"] == 1 and measurement.contact_force_N > 1.0):
            continue
        if friction > 0.0 and min(abs(measurement.q_dot[2]), abs(after.q_dot[2])) < 1e-3:
            continue
        model = linearized_contact_model(measurement.theta, measurement.q_dot, stiffness, damping, params, desired)
        zeta = measurement.zeta(desired)
        friction_force = friction_before
        rate = (
            model.state_matrix @ zeta + model.input_matrix @ controller.feedforward
            + model.friction_matrix * friction_force + model.affine_term
        )
        # the held-torque effect of the force change during the step (module docstring)
        part = arm_partition(np.array([*measurement.theta, 0.0, 0.0]), measurement.q_dot, params)
        force_change = 0.5 * np.array([
            info["ground_truth"]["friction_force_N"] - friction_before,
            after.contact_force_N - measurement.contact_force_N,
        ])
        sampler = -part.friction_coupling @ force_change
        arm = part.coupling_inverse_transpose @ (force_change - part.total_mass_kg * sampler)
        rate[:4] += np.concatenate([arm, sampler])
        rate[4] += -damping * sampler[1]
        measured_change = after.zeta(desired) - zeta
        errors.append(np.abs(measured_change - period * rate))
        scales.append(np.abs(period * rate))
        checked += 1
    env.close()
    assert checked > 100
    errors, scales = np.array(errors)[2:], np.array(scales)[2:]  # skip the touch-down steps
    relative = np.median(errors / (scales + 1e-12), axis=0)
    print("median relative one-step errors", relative)
    # measured here: ~1 % without friction, <= 3 % while sliding (the Euler substeps
    # and the within-step force curvature); a sign or partition error gives O(1)
    assert np.all(relative < (0.02 if friction == 0.0 else 0.05))
