"""The common step loop: trajectory contents, save/load, controller timing and diagnostics."""

import gymnasium
import numpy as np
import pytest

import interaction_bench
from interaction_bench.controller import Controller
from interaction_bench.rollout import Trajectory, rollout

TASK = "interaction_bench/SpacecraftSampling-v0"
SHORT = dict(initial_height=0.002, contact_duration=0.05, departure_duration=0.01)


class CountingController:
    name = "counting"

    def __init__(self):
        self.calls = 0

    def reset(self, task_info):
        self.calls = 0
        self.period = task_info["control_period_s"]

    def act(self, observation, info):
        self.calls += 1
        return np.array([0.1, -0.1])

    def diagnostics(self):
        return {"calls": self.calls, "pair": np.array([self.calls, 2 * self.calls])}

    def episode_metrics(self):
        return {"total_calls": self.calls}


def test_counting_controller_satisfies_the_protocol():
    assert isinstance(CountingController(), Controller)


def test_rollout_logs_every_series_with_consistent_lengths():
    env = gymnasium.make(TASK, **SHORT)
    controller = CountingController()
    result = rollout(env, controller, seed=0)
    traj = result.trajectory
    steps = traj.num_steps
    assert steps == controller.calls > 0
    assert traj.actions.shape == (steps, 2) and np.all(traj.actions == [0.1, -0.1])
    assert traj.time_s.shape == (steps + 1,)
    assert traj.observations["theta1"].shape == (steps + 1, 1)
    assert traj.info["ground_truth.contact_force_N"].shape == (steps + 1,)
    assert traj.diagnostics["calls"].tolist() == list(range(1, steps + 1))
    assert traj.diagnostics["pair"].shape == (steps, 2)
    assert traj.controller_time_s.shape == (steps,) and np.all(traj.controller_time_s > 0)
    assert traj.states.shape[0] == steps + 1
    assert result.metrics["controller"] == {"total_calls": steps}
    assert result.metrics["controller_step_us_median"] > 0
    np.testing.assert_allclose(np.diff(traj.time_s), 5e-4, atol=1e-9)


def test_trajectory_round_trips_through_npz(tmp_path):
    env = gymnasium.make(TASK, **SHORT)
    traj = rollout(env, CountingController(), seed=0).trajectory
    path = tmp_path / "t.npz"
    traj.save(path)
    loaded = Trajectory.load(path)
    np.testing.assert_array_equal(loaded.states, traj.states)
    np.testing.assert_array_equal(loaded.info["phase"], traj.info["phase"])
    np.testing.assert_array_equal(loaded.diagnostics["pair"], traj.diagnostics["pair"])
    assert loaded.task_info["nominal"]["bus_mass_kg"] == 420.0
    assert loaded.terminated == traj.terminated


def test_replayed_states_reproduce_the_logged_state():
    env = gymnasium.make(TASK, **SHORT, render_mode="rgb_array", render_width=64, render_height=48)
    traj = rollout(env, CountingController(), seed=0).trajectory
    base = env.unwrapped
    index = traj.num_steps // 2
    frame = base.render_state(traj.states[index])
    assert frame.shape == (48, 64, 3)
    assert base.data.qpos[1] == pytest.approx(traj.info["ground_truth.sampler_y_m"][index])


def test_rollout_copies_buffers_that_a_controller_reuses_every_step():
    class BufferReuser(CountingController):
        def reset(self, task_info):
            super().reset(task_info)
            self.buffer = np.zeros(2)

        def diagnostics(self):
            self.buffer[:] = [self.calls, -self.calls]  # same array object, new contents
            return {"buffer": self.buffer}

    env = gymnasium.make(TASK, **SHORT)
    traj = rollout(env, BufferReuser(), seed=0).trajectory
    steps = traj.num_steps
    np.testing.assert_array_equal(traj.diagnostics["buffer"][:, 0], np.arange(1, steps + 1))
