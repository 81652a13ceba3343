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


# ------------------------------------------------ Gymnasium conventions, over the catalog
from interaction_bench.catalog import TASKS, controllers_for, make_controller  # noqa: E402

TASK_IDS = [t.id for t in TASKS]


@pytest.mark.parametrize("task_id", TASK_IDS)
def test_step_before_reset_and_after_the_end_raise_reset_needed(task_id):
    env = gymnasium.make(task_id).unwrapped  # the env itself, without Gymnasium's OrderEnforcing
    action = env.action_space.sample() * 0
    with pytest.raises(gymnasium.error.ResetNeeded, match="reset"):
        env.step(action)
    env.reset(seed=0)
    env.step(action)
    env._needs_reset = "the episode has ended (terminated or truncated): call reset() before step()"
    with pytest.raises(gymnasium.error.ResetNeeded, match="ended"):
        env.step(action)
    env.reset(seed=0)
    env.step(action)  # a reset clears it


def test_an_ended_episode_refuses_further_steps():
    env = gymnasium.make(TASK, **SHORT)
    controller = CountingController()
    rollout(env, controller, seed=0)
    with pytest.raises(gymnasium.error.ResetNeeded, match="ended"):
        env.step(np.zeros(2))


@pytest.mark.parametrize("task_id", TASK_IDS)
def test_max_episode_steps_is_set_and_the_default_episode_ends_by_itself_within_it(task_id):
    env = gymnasium.make(task_id)  # with Gymnasium's TimeLimit from spec.max_episode_steps
    limit = env.spec.max_episode_steps
    assert isinstance(limit, int) and limit > 0
    controller = make_controller(task_id, controllers_for(task_id)[0].name)
    result = rollout(env, controller, seed=0, record_states=False)
    assert result.metrics["end_reason"] in ("terminated", "truncated")  # the task ended it, not the wrapper
    assert result.metrics["num_steps"] <= limit


@pytest.mark.parametrize("scenario", ["fig3_3N", "fig4_5N"])
@pytest.mark.parametrize("realism", ["ideal", "lab"])
def test_every_built_in_aerial_scenario_and_preset_ends_before_the_registered_limit(scenario, realism):
    """The TimeLimit must not cut a built-in configuration (it cut Fig. 4 and every lab episode at 15 s)."""
    task_id = "interaction_bench/AerialPushSlide-v0"
    env = gymnasium.make(task_id, scenario=scenario, realism=realism)
    env.reset(seed=0)
    own_steps = round(env.unwrapped._duration / env.unwrapped.control_period_s)  # the task's own end
    assert own_steps <= env.spec.max_episode_steps
    env.close()


def test_a_time_limit_wrapper_that_cuts_the_episode_is_named_in_the_metrics():
    env = gymnasium.make(TASK, max_episode_steps=20, **SHORT)
    with pytest.warns(UserWarning, match="TimeLimit wrapper cut the episode after 20 steps"):
        result = rollout(env, CountingController(), seed=0)
    assert result.metrics["end_reason"] == "time_limit_wrapper" and result.metrics["num_steps"] == 20


def test_divergence_keeps_the_last_good_state_observation_and_time():
    env = gymnasium.make(TASK, **SHORT, stiffness=1e13, damping=0.0, physics_timestep=1e-4)
    result = rollout(env, CountingController(), seed=0)
    traj = result.trajectory
    assert result.metrics["end_reason"] == "failure" and "divergence" in result.metrics["failure"]
    assert traj.truncated and not traj.terminated
    # time runs on to the end of the diverged control period (MuJoCo's reset would say 0)
    np.testing.assert_allclose(np.diff(traj.time_s), 5e-4, atol=1e-9)
    assert traj.time_s[-1] > 0.015
    # the last state and observation are the last good ones, not MuJoCo's reset state
    np.testing.assert_array_equal(traj.states[-1], traj.states[-2])
    assert traj.info["ground_truth.sampler_y_m"][-1] == traj.info["ground_truth.sampler_y_m"][-2] < 0.0
    for key, series in traj.observations.items():
        assert np.all(np.isfinite(series)), key
    assert env.unwrapped.data.time < 1e-3  # MuJoCo did reset (so the values above are the kept ones)


def test_rollout_reports_progress_up_to_the_last_step():
    calls = []
    result = rollout(gymnasium.make(TASK, **SHORT), CountingController(), seed=0,
                     progress=lambda steps, t: calls.append((steps, t)))
    assert calls[0][0] == 0 and calls[-1][0] == result.trajectory.num_steps
    assert calls[-1][1] == pytest.approx(result.trajectory.time_s[-1])
    assert [c[0] for c in calls] == sorted(c[0] for c in calls)


def test_a_task_with_its_own_step_gets_the_episode_protocol_and_last_good_state():
    from interaction_bench.tasks.spacecraft_sampling.env import SpacecraftSamplingEnv

    class OwnStep(SpacecraftSamplingEnv):
        """A task with a fast step of its own that reports a divergence at its 4th step."""

        def step(self, action):
            self.data.time += 5e-4
            self.step_count += 1
            if self.step_count == 4:  # as after MuJoCo's automatic reset: garbage, time 0
                self.data.time = 0.0
                return {k: np.array([np.nan]) for k in self._last_observation}, 0.0, False, True, {
                    "failure": "physics divergence: MuJoCo warning mjWARN_BADQACC", "time_s": 0.0}
            return {k: np.array([float(self.step_count)]) for k in self._last_observation}, 0.0, False, False, {
                "time_s": float(self.data.time)}

    env = OwnStep(**SHORT)
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(np.zeros(2))
    env.reset(seed=0)
    for _ in range(3):
        good, *_ = env.step(np.zeros(2))
    observation, reward, terminated, truncated, info = env.step(np.zeros(2))
    assert truncated and not terminated and reward == 0.0
    assert all(np.array_equal(observation[k], good[k]) for k in good)  # the last good one, a copy
    assert observation["theta1"] is not good["theta1"]
    assert info["failure_time_s"] == pytest.approx(1.5e-3) and info["time_s"] == pytest.approx(2e-3)
    assert "starting at t=0.001500 s" in info["failure"]
    with pytest.raises(gymnasium.error.ResetNeeded, match="failure"):
        env.step(np.zeros(2))
