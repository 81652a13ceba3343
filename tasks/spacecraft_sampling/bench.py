"""Benchmarks of the spacecraft task: env.step rate vs raw mujoco.mj_step rate."""

from __future__ import annotations

import gymnasium
import mujoco
import numpy as np

from interaction_bench.bench import median_rate


def run_benchmarks(quick: bool = False) -> dict[str, float]:
    import interaction_bench  # noqa: F401

    steps = 500 if quick else 4000
    repeats = 3 if quick else 7
    # in contact: a stiff surface a little below the sampler, zero torques
    env = gymnasium.make("interaction_bench/SpacecraftSampling-v0", initial_height=0.001)
    base = env.unwrapped
    zero = np.zeros(2)

    def env_block():
        env.reset(seed=0)
        for _ in range(steps):
            env.step(zero)

    env_rate = median_rate(env_block, 1, repeats) * steps
    model, data = base.model, base.data

    def mj_block():
        for _ in range(steps * base.n_substeps):
            mujoco.mj_step(model, data)

    env.reset(seed=0)
    mj_rate = median_rate(mj_block, 1, repeats) * steps * base.n_substeps
    env.close()
    return {
        "spacecraft.env_steps_per_s": env_rate,
        "spacecraft.mj_steps_per_s": mj_rate,
        "spacecraft.physics_steps_per_env_step": float(base.n_substeps),
        # wall time of one env.step over the time of its raw physics steps
        "spacecraft.env_step_overhead_ratio": (mj_rate / base.n_substeps) / env_rate,
    }
