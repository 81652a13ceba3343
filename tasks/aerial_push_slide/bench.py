"""Performance figures of the aerial push-and-slide task (``interaction-bench bench``).

* ``aerial.env_steps_per_s``: ``env.step`` (one 10 ms control period = 5
  physics steps plus the task's servo, allocation, friction and sensor work)
  with a constant hover wrench, free flight;
* ``aerial.env_steps_per_s_contact``: the same while the ball presses on the
  wall (friction model active; baseline controller drives it there first);
* ``aerial.mj_steps_per_s``: raw ``mujoco.mj_step`` on the same model.
"""

from __future__ import annotations

import gymnasium
import mujoco
import numpy as np

import interaction_bench  # noqa: F401  (registers the task)
from interaction_bench.bench import median_rate
from interaction_bench.tasks.aerial_push_slide import allocation


def run_benchmarks(quick: bool = False) -> dict[str, float]:
    calls = 100 if quick else 500
    repeats = 3 if quick else 5
    env = gymnasium.make("interaction_bench/AerialPushSlide-v0", episode_duration_s=1e6)
    base = env.unwrapped
    env.reset(seed=0)
    rotation = base.data.xmat[base.model.body("vehicle").id].reshape(3, 3).copy()
    hover = allocation.hover_wrench(base.task_info["mass_kg"], np.array(base.task_info["com_offset_m"]), rotation)
    results: dict[str, float] = {}
    results["aerial.env_steps_per_s"] = median_rate(lambda: env.step(hover), calls, repeats)
    model, data = base.model, base.data
    results["aerial.mj_steps_per_s"] = median_rate(lambda: mujoco.mj_step(model, data), calls * 5, repeats)
    # in contact: start the ball touching the wall, then push with 3 N through a small
    # stabilising PD (inline, so the task does not import a controller)
    env.reset(seed=0, options={"standoff_m": 1e-4})
    info_ = base.task_info
    normal = np.array(info_["surface_normal"])
    target = np.array(info_["reference"]["samples"]["position_m"][0]) + 1e-4 * normal
    mass, com = info_["mass_kg"], np.array(info_["com_offset_m"])

    def contact_step():
        d = base.data
        rot = d.xmat[base._vehicle].reshape(3, 3)
        ee = d.site_xpos[base._ball_site]
        vel = np.empty(6)
        mujoco.mj_objectVelocity(model, d, mujoco.mjtObj.mjOBJ_SITE, base._ball_site, vel, 0)
        force = -80.0 * (ee - target) - 40.0 * vel[3:] + 3.0 * normal
        force[np.argmax(np.abs(normal))] = 3.0 * normal[np.argmax(np.abs(normal))]
        skew = rot - rot.T
        torque = -10.0 * 0.5 * np.array([skew[2, 1], skew[0, 2], skew[1, 0]]) - 2.0 * d.qvel[base._free_dof + 3 : base._free_dof + 6]
        wrench = allocation.hover_wrench(mass, com, rot) + np.concatenate([rot.T @ force, torque])
        env.step(wrench)

    for _ in range(100):
        contact_step()
    in_contact = bool(base._in_contact)
    results["aerial.env_steps_per_s_contact"] = median_rate(contact_step, calls, repeats)
    results["aerial.contact_held"] = float(in_contact and base._in_contact)
    results["aerial.mj_steps_per_s_contact"] = median_rate(lambda: mujoco.mj_step(model, data), calls * 5, repeats)
    env.close()
    return results
