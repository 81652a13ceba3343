"""The compiled Panda step (tasks/panda_human/step_kernel.py) equals the Python step, and keeps the env's contract.

Whole episodes of both tasks run twice, once per path (``use_compiled``),
with the same controller and seed; states, every observation and info
series, the end of the episode and the metrics must be equal bit for bit,
except ``ground_truth.gear_radial_offset_m`` (C ``hypot`` against Python's
``math.hypot``: at most a few ulps, bound 1e-15 m). The configurations
between them take every branch of the kernel: walls hit (guidance), the
until-seated descent with the visual correction and the contacts (gear),
the phase-dependent stiffness, human damping, two physics steps per control
period, the friction residual (NumPy between kernel calls), the realism
layer's noise, delay and draws, a human who gives up, clipped actions, a
divergence, and switching paths mid-episode.
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest

import interaction_bench  # noqa: F401
from interaction_bench import make_controller, rollout
from interaction_bench.tasks.panda_human import step_kernel

pytestmark = pytest.mark.skipif(not step_kernel.AVAILABLE, reason="numba or libmujoco missing (the kernel is optional)")

GUIDANCE = "interaction_bench/PandaHumanGuidance-v0"
GEAR = "interaction_bench/PandaGearAssembly-v0"
#: C hypot vs Python's math.hypot (see step_kernel's docstring)
RADIAL_OFFSET_TOLERANCE_M = 1e-15
#: metrics that are wall-clock timings of the controller, not results
TIMING_METRICS = ("controller_step_us_median", "controller_step_us_p99", "controller_step_us_max")


def _make(task, compiled, **options):
    env = gymnasium.make(task, **options)
    env.unwrapped.use_compiled(compiled)
    assert (env.unwrapped._kernel is not None) == compiled
    return env


def _both(task, controller="admittance", seed=0, **options):
    results = []
    for compiled in (False, True):
        env = _make(task, compiled, **options)
        results.append(rollout(env, make_controller(task, controller) if isinstance(controller, str) else controller,
                               seed=seed))
        env.close()
    return results


def _assert_identical(python, compiled):
    a, b = python.trajectory, compiled.trajectory
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.time_s, b.time_s)
    assert sorted(a.observations) == sorted(b.observations)
    for key in a.observations:
        np.testing.assert_array_equal(a.observations[key], b.observations[key], err_msg=key)
    assert sorted(a.info) == sorted(b.info)
    for key in a.info:
        if key == "ground_truth.gear_radial_offset_m":
            np.testing.assert_allclose(a.info[key], b.info[key], rtol=0.0, atol=RADIAL_OFFSET_TOLERANCE_M)
        else:
            np.testing.assert_array_equal(a.info[key], b.info[key], err_msg=key)
    assert (a.terminated, a.truncated, a.failure) == (b.terminated, b.truncated, b.failure)
    results = {k: v for k, v in python.metrics.items() if k not in TIMING_METRICS}
    assert results == {k: v for k, v in compiled.metrics.items() if k not in TIMING_METRICS}


class _JointDamping:
    """Resists the human (joint damping), so moves are slow and the human may give up (test controller)."""

    name = "joint_damping"

    def __init__(self, gain):
        self.gain = gain

    def reset(self, task_info):
        pass

    def act(self, observation, info):
        return -self.gain * observation["joint_velocity_rad_s"]


def test_guidance_episode_is_bit_identical_walls_hit():
    python, compiled = _both(GUIDANCE, slow_cycles=1, fast_cycles=1)
    m = python.metrics
    assert m["moves_reached"] == m["moves_total"] == 4 and m["wall_violation_m"] > 0.0  # the walls pushed
    assert python.trajectory.info["ground_truth.wall_penetration_m"].max() > 0.0
    _assert_identical(python, compiled)


def test_gear_episode_is_bit_identical_through_the_insertion():
    python, compiled = _both(GEAR)
    assert python.metrics["seated"] is True and python.trajectory.terminated
    offset = python.trajectory.info["ground_truth.gear_radial_offset_m"]
    assert np.nanmax(offset) > 1e-4  # the visual correction had something to correct
    _assert_identical(python, compiled)


def test_human_model_options_and_two_physics_steps_per_period_are_bit_identical():
    # phase-dependent stiffness, human damping, a 0.5 ms physics step, the friction residual (compensation off)
    python, compiled = _both(GUIDANCE, slow_cycles=0, fast_cycles=1, stopping_stiffness_factor=2.5,
                             human_damping_N_s_per_m=(30.0, 20.0, 40.0), physics_timestep_s=5e-4,
                             friction_compensation=False)
    stiffness = python.trajectory.info["ground_truth.human_stiffness_N_per_m"][:, 2]
    assert stiffness.max() > 2.0 * stiffness.min()  # the stiffening ran
    assert python.metrics["moves_reached"] == 2
    _assert_identical(python, compiled)


def test_lab_realism_is_bit_identical():
    # sensor noise and bias, a 2-step command delay, drawn human stiffness and joint friction
    python, compiled = _both(GEAR, realism="lab", seed=1, approach_duration_s=1.0, descent_duration_s=1.0, dwell_s=0.1)
    assert "ground_truth.plant.joint_friction" in python.trajectory.info
    _assert_identical(python, compiled)


def test_a_human_who_gives_up_and_clipped_actions_are_bit_identical():
    # the damping resists, the human gives up on every move right after its intention ends
    python, compiled = _both(GUIDANCE, controller=_JointDamping(200.0), slow_cycles=0, fast_cycles=1,
                             arrival_timeout_s=0.0, arrival_tolerance_m=1e-4, dwell_s=0.0)
    assert python.metrics["moves_reached"] == 0 and python.metrics["moves_total"] == 2
    assert python.trajectory.info["action_clipped_count"][-1] > 0  # 200 N m s/rad saturates the wrist
    _assert_identical(python, compiled)


def test_switching_paths_mid_episode_carries_the_state_across():
    reference = _make(GUIDANCE, False, slow_cycles=0, fast_cycles=1)
    switched = _make(GUIDANCE, True, slow_cycles=0, fast_cycles=1)
    a, _ = reference.reset(seed=3)
    b, _ = switched.reset(seed=3)
    for step in range(2600):  # the first move starts at 0.7 s, arrives ~1.5 s, the next starts at ~2.2 s
        if step in (900, 1700):
            switched.unwrapped.use_compiled(step == 1700)
        action = -2.0 * a["joint_velocity_rad_s"]
        a, _, _, _, info_a = reference.step(action)
        b, _, _, _, info_b = switched.step(action)
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=f"{key} at step {step}")
        for key in info_a["ground_truth"]:
            np.testing.assert_array_equal(info_a["ground_truth"][key], info_b["ground_truth"][key], err_msg=key)
    assert info_a["ground_truth"]["move_index"] == 1
    records = [vars(r) for r in reference.unwrapped._intention.records]
    switched.unwrapped.use_compiled(False)  # pulls the kernel's state into the Python objects
    assert records == [vars(r) for r in switched.unwrapped._intention.records] and records[0]["arrival_time_s"]
    reference.close()
    switched.close()


def test_a_divergence_is_reported_like_on_the_python_path():
    outcomes = []
    for compiled in (False, True):
        env = _make(GUIDANCE, compiled)
        env.reset(seed=0)
        for _ in range(50):
            env.step(np.zeros(7))
        env.unwrapped.data.qvel[2] = 1e30
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            outcomes.append(env.step(np.zeros(7)))
        with pytest.raises(gymnasium.error.ResetNeeded):
            env.step(np.zeros(7))
        env.close()
    (obs_a, _, term_a, trunc_a, info_a), (obs_b, _, term_b, trunc_b, info_b) = outcomes
    assert trunc_a and trunc_b and not term_a and not term_b
    assert "divergence" in info_a["failure"] and info_a["failure"] == info_b["failure"]
    assert info_a["failure_time_s"] == info_b["failure_time_s"] == pytest.approx(0.05)
    for key in obs_a:
        np.testing.assert_array_equal(obs_a[key], obs_b[key], err_msg=key)
    for key in info_a["ground_truth"]:
        np.testing.assert_array_equal(info_a["ground_truth"][key], info_b["ground_truth"][key], err_msg=key)


def test_bad_actions_raise_the_same_errors_and_clipping_is_counted():
    envs = [_make(GUIDANCE, compiled) for compiled in (False, True)]
    for env in envs:
        env.reset(seed=0)
    for bad in (np.zeros(6), np.full(7, np.nan), [0.0] * 6 + [np.inf], "torques", np.zeros((7, 1))):
        messages = []
        for env in envs:
            with pytest.raises(ValueError) as error:
                env.step(bad)
            messages.append(str(error.value))
        assert messages[0] == messages[1], bad
    big = np.array([100.0, -100.0, 0.0, 0.0, 20.0, 0.0, 0.0])
    infos = [env.step(big)[4] for env in envs]
    assert infos[0]["action_clipped"] is infos[1]["action_clipped"] is True
    assert infos[0]["action_clipped_count"] == infos[1]["action_clipped_count"] == 1
    infos = [env.step([1.0] * 7)[4] for env in envs]  # a list, within the limits
    assert infos[1]["action_clipped"] is False and infos[1]["action_clipped_count"] == 1
    np.testing.assert_array_equal(envs[0].unwrapped.data.qpos, envs[1].unwrapped.data.qpos)
    for env in envs:
        env.close()


def test_a_step_never_hands_out_or_later_mutates_arrays_of_an_earlier_step():
    env = _make(GUIDANCE, True)
    observation, info = env.reset(seed=0)
    kept = []
    for step in range(300):
        observation, _, _, _, info = env.step(-2.0 * observation["joint_velocity_rad_s"])
        arrays = list(observation.values()) + [v for v in info["ground_truth"].values() if isinstance(v, np.ndarray)]
        for old, _ in kept[-3:]:
            assert not any(np.shares_memory(a, b) for a in arrays for b in old)
        kept.append((arrays, [a.copy() for a in arrays]))
    for arrays, copies in kept:  # nothing a step returned changed afterwards
        for a, c in zip(arrays, copies):
            np.testing.assert_array_equal(a, c)
    env.close()


def test_without_numba_the_env_runs_the_python_step_and_says_so_once():
    script = (
        "import logging, sys\n"
        "logging.basicConfig(level=logging.WARNING, stream=sys.stdout, format='%(message)s')\n"
        "import gymnasium, numpy as np, interaction_bench\n"
        "from interaction_bench.tasks.panda_human import step_kernel\n"
        "assert not step_kernel.AVAILABLE\n"
        "env = gymnasium.make('interaction_bench/PandaHumanGuidance-v0')\n"
        "gymnasium.make('interaction_bench/PandaGearAssembly-v0').close()\n"
        "obs, _ = env.reset(seed=0)\n"
        "assert env.unwrapped._kernel is None\n"
        "for _ in range(200): obs, *_ = env.step(-2.0 * obs['joint_velocity_rad_s'])\n"
        "print('OK')\n"
    )
    completed = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                               env={**os.environ, "INTERACTION_BENCH_NO_NUMBA": "1"})
    assert completed.returncode == 0, completed.stderr[-2000:]
    lines = completed.stdout.splitlines()
    assert lines[-1] == "OK"
    assert sum("Panda-human tasks" in line for line in lines) == 1
