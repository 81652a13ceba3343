"""Performance figures of the spacecraft PCAC controller (``interaction-bench bench``).

* ``spacecraft.pcac_step_us_median`` / ``_p99``: wall time of one PcacController
  ``act`` call (identification + BOCF + QP + feedback linearization) over the
  contact steps of a closed-loop episode (Kelvin-Voigt k = 2e5, c = 5).
* ``spacecraft.pcac_realtime_factor``: simulated seconds per wall second of that
  whole closed-loop episode (physics, task and controller).
* ``spacecraft.pcac_qp_us_median.<solver>`` and ``spacecraft.pcac_qp_max_error.<solver>``:
  the QP (61) of the same episode, recorded at sampled contact steps and
  re-solved by every solver of :mod:`pcac.mpc` (data assembly + solve); the
  error is the largest |U - U_dense| (the dense solver is exact: Cholesky
  plus an active-set fallback).
"""

from __future__ import annotations

import time

import numpy as np

TASK_ID = "interaction_bench/SpacecraftSampling-v0"


def _episode(solver: str, contact_duration: float, record_every: int = 0):
    import gymnasium

    import interaction_bench  # noqa: F401 (registers the task)
    from interaction_bench import make_controller, rollout

    env = gymnasium.make(
        TASK_ID, contact_model="kelvin_voigt", stiffness=2e5, damping=5.0,
        initial_height=0.01, contact_duration=contact_duration, departure_duration=0.05,
    )
    controller = make_controller(TASK_ID, "pcac", solver=solver)
    recorded = []
    if record_every:
        original = controller.mpc.solve
        counter = {"k": 0}

        def recording_solve(a_hat, b_hat, initial_state, previous_input, reference=None):
            counter["k"] += 1
            if counter["k"] % record_every == 0:
                recorded.append((a_hat.copy(), b_hat.copy(), initial_state.copy(), previous_input.copy()))
            return original(a_hat, b_hat, initial_state, previous_input, reference)

        controller.mpc.solve = recording_solve
    start = time.perf_counter()
    result = rollout(env, controller, seed=0, record_states=False)
    wall = time.perf_counter() - start
    env.close()
    trajectory = result.trajectory
    contact = trajectory.info["phase"][:-1] == 1
    step_us = trajectory.controller_time_s[contact] * 1e6
    simulated = float(trajectory.time_s[-1] - trajectory.time_s[0])
    return result, step_us, simulated / wall, recorded


def run_benchmarks(quick: bool = False) -> dict:
    from interaction_bench.controllers.spacecraft.pcac import mpc

    contact_duration = 0.5 if quick else 2.0
    result, step_us, realtime, problems = _episode("dense", contact_duration, record_every=20 if quick else 10)
    out = {
        "spacecraft.pcac_step_us_median": float(np.median(step_us)),
        "spacecraft.pcac_step_us_p99": float(np.percentile(step_us, 99)),
        "spacecraft.pcac_realtime_factor": float(realtime),
        "spacecraft.pcac_median_contact_force_N": float(result.metrics["median_contact_force_N"]),
        "spacecraft.pcac_qp_failures": int(result.metrics["controller"]["qp_failures"]),
    }
    reference = None
    for solver in mpc.SOLVERS:
        problem = mpc.CondensedMpc(5, 5, 2, mpc.MpcSettings(solver=solver))
        solutions, times = [], []
        for a_hat, b_hat, x1, u_prev in problems:  # in episode order: warm starts are realistic
            qp = problem.solve(a_hat, b_hat, x1, u_prev)
            times.append(qp.solve_time_s * 1e6)
            solutions.append(qp.solution if qp.status == mpc.QP_SOLVED else np.full(problem.num_variables, np.nan))
        solutions = np.array(solutions)
        if reference is None:
            reference = solutions
        out[f"spacecraft.pcac_qp_us_median.{solver}"] = float(np.median(times))
        out[f"spacecraft.pcac_qp_max_error.{solver}"] = float(np.nanmax(np.abs(solutions - reference)))
        out[f"spacecraft.pcac_qp_failures.{solver}"] = int(np.isnan(solutions[:, 0]).sum())
    out["spacecraft.pcac_qp_problems"] = len(problems)
    return out


if __name__ == "__main__":  # pragma: no cover
    import json
    import sys

    print(json.dumps(run_benchmarks(quick="--quick" in sys.argv), indent=2, sort_keys=True))
