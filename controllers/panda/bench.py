"""Performance figures of ``pvfc_lqr`` (``interaction-bench bench``; issue 10).

* ``panda.pvfc_lqr_step_us_median`` / ``_p99``: wall time of one controller ``act``
  (all three loops, MuJoCo dynamics terms included) over a closed-loop guidance
  episode (one slow up-and-down), and each divided by the raw ``mj_step`` of the
  same Panda model measured in the same run (``..._over_mj_step``);
* ``panda.pvfc_lqr_reference_step_us_median`` (``_over_mj_step``): the same closed loop with
  ``fast_path=False`` (the readable numpy step the compiled one is checked against),
  the before/after of controllers/panda/fast.py in one run;
* ``panda.pvfc_lqr_compile_s``: the first ``act`` (numba compiles the fast path, ~5 s, or
  loads it from its disk cache, ~0.4 s), not part of the figures above;
* ``panda.pvfc_lqr_raw_mj_step_us``: that raw ``mj_step`` (median over repeats);
* ``panda.pvfc_lqr_realtime_factor``: simulated / wall seconds of the whole
  closed loop (physics, task, controller);
* ``panda.tune_run_s``: one 30-query GLISp tuning run (60 rollouts of a
  shortened guidance episode, 2 workers; ``quick``: 6 queries).
"""

from __future__ import annotations

import time

import numpy as np

TASK_ID = "interaction_bench/PandaHumanGuidance-v0"
EPISODE = dict(slow_cycles=1, fast_cycles=0)
TUNING_EPISODE = dict(slow_cycles=1, fast_cycles=1, slow_move_duration_s=1.5, fast_move_duration_s=0.8)


def raw_mj_step_us(env, steps: int = 2000, repeats: int = 5) -> float:
    import mujoco

    model = env.unwrapped.model
    data = mujoco.MjData(model)
    data.qpos[:] = env.unwrapped.data.qpos
    mujoco.mj_forward(model, data)
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        rates.append((time.perf_counter() - start) / steps * 1e6)
    return float(np.median(rates))


def run_benchmarks(quick: bool = False) -> dict:
    import gymnasium

    import interaction_bench  # noqa: F401 (registers the tasks)
    from interaction_bench import make_controller, rollout
    from interaction_bench.tasks.panda_human.simulated_users import sample_users
    from interaction_bench.tuning import TuningProblem, make_tuning_backend, run_tuning, tuning_box

    env = gymnasium.make(TASK_ID, **EPISODE)
    env.reset(seed=0)
    mj_step_us = raw_mj_step_us(env, steps=500 if quick else 2000)
    controller = make_controller(TASK_ID, "pvfc_lqr")
    observation, _ = env.reset(seed=0)
    controller.reset(env.unwrapped.task_info)
    start = time.perf_counter()
    controller.act(observation, {})  # compiles the fast path, or loads it from numba's disk cache
    compile_s = time.perf_counter() - start
    start = time.perf_counter()
    result = rollout(env, controller, seed=0, record_states=False, max_steps=1000 if quick else None)
    wall = time.perf_counter() - start
    step_us = result.trajectory.controller_time_s * 1e6
    simulated = float(result.trajectory.time_s[-1] - result.trajectory.time_s[0])
    median, p99 = float(np.median(step_us)), float(np.percentile(step_us, 99))
    reference = rollout(env, make_controller(TASK_ID, "pvfc_lqr", fast_path=False), seed=0, record_states=False,
                        max_steps=1000 if quick else 3000)
    reference_median = float(np.median(reference.trajectory.controller_time_s * 1e6))
    env.close()
    out = {
        "panda.pvfc_lqr_step_us_median": median,
        "panda.pvfc_lqr_step_us_p99": p99,
        "panda.pvfc_lqr_raw_mj_step_us": mj_step_us,
        "panda.pvfc_lqr_step_us_median_over_mj_step": median / mj_step_us,
        "panda.pvfc_lqr_step_us_p99_over_mj_step": p99 / mj_step_us,
        "panda.pvfc_lqr_realtime_factor": simulated / wall,
        "panda.pvfc_lqr_reference_step_us_median": reference_median,
        "panda.pvfc_lqr_reference_step_us_median_over_mj_step": reference_median / mj_step_us,
        "panda.pvfc_lqr_compiled": bool(controller._fast is not None),
        "panda.pvfc_lqr_compile_s": compile_s,
    }
    queries = 6 if quick else 30
    names, lower, upper = tuning_box(TASK_ID, "pvfc_lqr")
    user = sample_users(0, 1, task=TASK_ID)[0]
    backend = make_tuning_backend(2)
    try:
        summary = run_tuning(TuningProblem(TASK_ID, "pvfc_lqr", names, lower, upper, task_options=TUNING_EPISODE),
                             user, queries, None, backend)
    finally:
        backend.close()
    out["panda.tune_run_s" if not quick else "panda.tune_run_s_6_queries"] = summary["wall_s"]
    out["panda.tune_run_queries"] = queries
    return out


if __name__ == "__main__":  # pragma: no cover
    import json
    import sys

    print(json.dumps(run_benchmarks(quick="--quick" in sys.argv), indent=2, sort_keys=True))
