"""Performance figures of the Panda–human tasks (``interaction-bench bench``).

* ``panda.env_steps_per_s``: ``env.step`` of ``PandaHumanGuidance-v0`` (one
  1 ms control period: the human's spring and intention, the virtual walls,
  one MuJoCo step, the FT sensor, observation and info) through
  ``gymnasium.make``'s wrappers, in a closed loop: a joint-damping command
  (computed outside the timed call) while the simulated human drags the arm
  through the paper's moves;
* ``panda.mj_steps_per_s``: raw ``mujoco.mj_step`` of the same model from the
  same states (on a copy of the env's data, so the episode is undisturbed);
* ``panda.env_step_cost_mj_steps``: the env step's cost in raw MuJoCo steps,
  the median over interleaved blocks of the per-block ratio (short blocks of
  env steps and of raw steps alternate, so machine load affects both alike);
  ``..._fastest_blocks``: the ratio of the 10th-percentile block times (the
  least disturbed blocks of each kind);
* ``panda.gear_*``: the same for ``PandaGearAssembly-v0`` with the gear in
  contact with the shaft during the insertion (a more expensive MuJoCo step);
  ``panda.gear_in_contact`` checks that it still was at the end;
* ``panda.compiled``: 1 when these ran the compiled step (:mod:`step_kernel`;
  0 without numba); ``panda.env_step_cost_mj_steps_python``: the guidance
  figure for the Python reference step (``use_compiled(False)``), same
  closed loop; ``panda.step_kernel_first_call_s``: the first ``env.step``
  of the process (numba compiles the kernel, or loads it from its disk cache).
"""

from __future__ import annotations

import copy
import time

import gymnasium
import mujoco
import numpy as np

import interaction_bench  # noqa: F401  (registers the tasks)

GUIDANCE = "interaction_bench/PandaHumanGuidance-v0"
GEAR = "interaction_bench/PandaGearAssembly-v0"


def _interleaved(env, warm_up_steps: int, blocks: int, block_steps: int) -> tuple[float, float, float, float]:
    """(env steps/s, mj steps/s, median per-pair ratio, ratio of the fastest blocks) over alternating blocks.

    Short blocks, many pairs: on a shared machine the load changes within
    seconds, and each env block is compared with the raw block right after it.
    """
    base = env.unwrapped
    observation, _ = env.reset(seed=0)
    clock = time.perf_counter
    for _ in range(warm_up_steps):
        observation, _, terminated, truncated, _ = env.step(-3.0 * observation["joint_velocity_rad_s"])
        if terminated or truncated:
            observation, _ = env.reset(seed=0)
    env_us, mj_us = [], []
    model = base.model
    for _ in range(blocks):
        scratch = copy.copy(base.data)
        spent = 0.0
        for _ in range(block_steps):
            action = -3.0 * observation["joint_velocity_rad_s"]
            start = clock()
            observation, _, terminated, truncated, _ = env.step(action)
            spent += clock() - start
            if terminated or truncated:
                observation, _ = env.reset(seed=0)
        env_us.append(spent / block_steps * 1e6)
        start = clock()
        for _ in range(block_steps):
            mujoco.mj_step(model, scratch)
        mj_us.append((clock() - start) / block_steps * 1e6)
    env_us, mj_us = np.array(env_us), np.array(mj_us)
    ratio = float(np.median(env_us / mj_us))
    fastest = float(np.percentile(env_us, 10) / np.percentile(mj_us, 10))
    return 1e6 / float(np.median(env_us)), 1e6 / float(np.median(mj_us)), ratio, fastest


def run_benchmarks(quick: bool = False) -> dict[str, float]:
    blocks = 10 if quick else 80
    results: dict[str, float] = {}
    # guidance: after 1.5 s the human is moving the handle up (first slow move); ~4 s of episode
    env = gymnasium.make(GUIDANCE)
    results["panda.compiled"] = float(env.unwrapped._kernel is not None)
    observation, _ = env.reset(seed=0)
    start = time.perf_counter()
    env.step(np.zeros(7))
    results["panda.step_kernel_first_call_s"] = time.perf_counter() - start
    env_rate, mj_rate, ratio, fastest = _interleaved(env, 1500, blocks, 50)
    if results["panda.compiled"]:
        env.unwrapped.use_compiled(False)
        results["panda.env_step_cost_mj_steps_python"] = _interleaved(env, 1500, blocks // 2, 50)[2]
    env.close()
    results["panda.env_steps_per_s"] = env_rate
    results["panda.mj_steps_per_s"] = mj_rate
    results["panda.env_step_cost_mj_steps"] = ratio
    results["panda.env_step_cost_mj_steps_fastest_blocks"] = fastest
    # gear: with this compliant command and a 2 s dwell the gear is on the shaft from ~6.4 s to the
    # episode's end at ~9.1 s: measure in contact from 6.6 s (at most 2 s)
    env = gymnasium.make(GEAR, dwell_s=2.0)
    env_rate, mj_rate, ratio, fastest = _interleaved(env, 6600, 10 if quick else 40, 50)
    in_contact = env.unwrapped.data.ncon > 0
    env.close()
    results["panda.gear_env_steps_per_s"] = env_rate
    results["panda.gear_mj_steps_per_s"] = mj_rate
    results["panda.gear_env_step_cost_mj_steps"] = ratio
    results["panda.gear_env_step_cost_mj_steps_fastest_blocks"] = fastest
    results["panda.gear_in_contact"] = float(in_contact)
    return results
