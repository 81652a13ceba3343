"""The force-torque sensor and the contact in the aerial task: reading = true contact force, no creep,
and metrics converged in the physics step.

Claims (issue 7): at a static push of 3 N and 5 N the reading equals the true
contact force in sign, magnitude and frame with the ball's weight tared (a
halved reading, a reading without the tare or one left in the sensor frame
fails); a stuck ball does not creep below the static limit; the metrics of
the quoted cases agree between 2 ms and 1 ms physics steps.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import interaction_bench  # noqa: F401
from interaction_bench import make_controller, rollout
from interaction_bench.tasks.aerial_push_slide import parameters as P
from test_aerial_friction import _rig

TASK = "interaction_bench/AerialPushSlide-v0"


class _Recorder:
    """Wraps ``env.step`` to keep every observation and info the rig sees."""

    def __init__(self, env):
        self.env, self.observations, self.infos = env, [], []
        self._step = env.step
        env.step = self.step

    def step(self, action):
        result = self._step(action)
        self.observations.append(result[0])
        self.infos.append(result[4])
        return result


@pytest.mark.parametrize("normal_force", [3.0, 5.0])
def test_static_push_reading_equals_the_true_contact_force_with_the_ball_weight_tared(normal_force):
    # a yawed wall: body, sensor and world frames all differ, so a frame mix-up shows
    env = gymnasium.make(TASK, wall_yaw_rad=0.5, episode_duration_s=100.0)
    recorder = _Recorder(env)
    _rig(env, lambda step, velocity: 0.0, 150, normal_force=normal_force)
    base = env.unwrapped
    normal = np.array(base.task_info["surface_normal"])
    last = slice(-30, None)
    reading = np.mean([o["contact_force_N"] for o in recorder.observations[last]], axis=0)
    truth = np.mean([i["ground_truth"]["contact_force_N"] for i in recorder.infos[last]], axis=0)
    normal_truth = np.mean([i["ground_truth"]["normal_force_N"] for i in recorder.infos[last]])
    assert normal_truth == pytest.approx(normal_force, rel=0.03)  # the rig really pushes F_n
    # sign and frame: the reading points into the wall, along the yawed normal z_S
    assert reading @ normal == pytest.approx(normal_truth, rel=0.01)
    assert reading @ normal / np.linalg.norm(reading) > 0.99
    # the whole vector, tare included: the ball's weight (0.098 N) is far outside this tolerance
    assert np.linalg.norm(reading - truth) < 0.02
    # the sensor-frame reading is the same force in the sensor's axes (x along the tube)
    sensor_rotation = base.data.site_xmat[base.model.site("ft_sensor").id].reshape(3, 3)
    sensor_frame = np.mean([o["contact_force_sensor_frame_N"] for o in recorder.observations[last]], axis=0)
    assert np.allclose(sensor_rotation @ sensor_frame, reading, atol=0.02)
    assert sensor_frame[0] == pytest.approx(normal_truth, rel=0.02)
    env.close()


def test_reading_in_free_flight_is_zero_once_the_ball_weight_is_tared():
    env = gymnasium.make(TASK)
    observation, _ = env.reset(seed=0)
    hover = env.unwrapped._initial_action()
    for _ in range(20):
        observation, *_ = env.step(hover)
    # untared, the sensor reads the ball's weight m g = 0.098 N
    assert np.linalg.norm(observation["contact_force_N"]) < 0.005
    assert P.BALL_MASS_KG * P.GRAVITY_M_S2 > 0.09
    env.close()


def test_stuck_ball_does_not_creep_below_the_static_limit():
    env = gymnasium.make(TASK, episode_duration_s=100.0)
    recorder = _Recorder(env)
    limit = P.STATIC_FRICTION_COEFFICIENT * 3.0
    # ramp the lateral push to 70 % of mu_s F_n over 1 s (a step would overshoot the bristle), hold it
    records = _rig(env, lambda step, velocity: 0.7 * limit * min(1.0, max(0.0, (step - 20) / 100.0)), 400)
    sliding, in_contact = records[:, 2], records[:, 3]
    assert in_contact[20:].all() and not sliding.any()
    x_s = np.array(env.unwrapped.task_info["surface_rotation"])[:, 0]
    lateral = np.array([i["ground_truth"]["end_effector_position_m"] for i in recorder.infos]) @ x_s
    friction = np.abs(records[20:, 1])
    assert friction.max() < limit  # held by stiction all along (the push overshoots a little)
    assert np.mean(friction[-100:]) == pytest.approx(0.7 * limit, rel=0.1)  # friction balances the push
    # only the elastic bristle deflection (|F| / k <= mu_s F_n / k = 1 mm) moves the ball: a creeping
    # contact (MuJoCo's soft friction crept 0.35-0.76 mm/s here, REFERENCE.md) leaves this band in 4 s
    elastic = limit / P.BRISTLE_STIFFNESS_N_PER_M
    assert np.max(np.abs(lateral[20:] - lateral[20])) < elastic + 1e-4
    assert abs(np.mean(lateral[-100:]) - np.mean(lateral[150:250])) < 3e-4
    # and the contact's root on the surface (the bristle anchor) never moved
    from interaction_bench.tasks.aerial_push_slide import substep_laws as laws

    assert env.unwrapped._state[laws.S_IN_CONTACT] == 1.0 and env.unwrapped._state[laws.S_SLIDING] == 0.0
    env.close()


@pytest.mark.parametrize(
    "controller, options",
    [
        ("pd_pose", {"realism": "ideal"}),
        ("impedance_pi", {"realism": "lab"}),
        ("pd_pose", {"realism": "lab", "scenario": "fig4_5N"}),
    ],
)
def test_metrics_agree_between_2_ms_and_1_ms_physics_steps(controller, options):
    results = []
    for timestep in (0.002, 0.001):
        env = gymnasium.make(TASK, physics_timestep_s=timestep, max_episode_steps=-1)  # fig4 outlasts the default limit
        assert env.unwrapped.n_substeps == round(0.01 / timestep)
        metrics = rollout(env, make_controller(TASK, controller), seed=1, options=options, record_states=False).metrics
        results.append(metrics)
        env.close()
    coarse, fine = results
    assert coarse["detachments"] == fine["detachments"]
    assert coarse["normal_force_mean_N"] == pytest.approx(fine["normal_force_mean_N"], abs=0.05)
    assert coarse["normal_force_rmse_N"] == pytest.approx(fine["normal_force_rmse_N"], rel=0.15, abs=0.01)
    assert coarse["lateral_position_rmse_m"] == pytest.approx(fine["lateral_position_rmse_m"], rel=0.15, abs=1e-3)
    # an impact lasts milliseconds: its peak converges more slowly (measured: 17 % for pd_pose, lab)
    assert coarse["peak_impact_force_N"] == pytest.approx(fine["peak_impact_force_N"], rel=0.25)
