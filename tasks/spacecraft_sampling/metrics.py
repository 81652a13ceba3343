"""Metrics of the spacecraft sampling task (per maneuver), computed from ground truth.

All metrics use the true contact force ``info["ground_truth"]["contact_force_N"]``
at the control rate (2 kHz) over each contact phase (first touch + 2 s).

* ``median_contact_force_N`` — median over the contact phase (the number of Fig. 3/5).
* ``contact_force_rmse_N`` — RMS of F_c - F_d over the contact phase.
* ``time_to_within_10pct_s`` — first time after first touch from which F_c stays
  within ±10 % of F_d until the phase ends; ``None`` if it never settles.
* ``peak_contact_force_N``, ``max_sampler_speed_contact_m_s``.
* ``contact_losses`` — times the normal force dropped to zero during the phase
  (counted at the physics rate).
"""

from __future__ import annotations

from typing import Any

import numpy as np

CONTACT_PHASE = 1


def maneuver_metrics(
    time_s: np.ndarray,
    contact_force: np.ndarray,
    speed: np.ndarray,
    losses_cumulative: np.ndarray,
    phase_start_s: float,
    desired_force: float,
    loss_count_before: float,
) -> dict[str, Any]:
    error = contact_force - desired_force
    within = np.abs(error) <= 0.1 * desired_force
    if within[-1]:
        outside = np.flatnonzero(~within)
        first_settled = 0 if outside.size == 0 else outside[-1] + 1
        settle_time: float | None = float(time_s[first_settled] - phase_start_s)
    else:
        settle_time = None
    return {
        "median_contact_force_N": float(np.median(contact_force)),
        "mean_contact_force_N": float(np.mean(contact_force)),
        "contact_force_rmse_N": float(np.sqrt(np.mean(error**2))),
        "time_to_within_10pct_s": settle_time,
        "peak_contact_force_N": float(np.max(contact_force)),
        "max_sampler_speed_contact_m_s": float(np.max(speed)),
        "contact_losses": int(losses_cumulative[-1] - loss_count_before),
        "contact_start_s": float(phase_start_s),
        "contact_phase_duration_s": float(time_s[-1] - phase_start_s),
    }


def compute_metrics(trajectory, desired_force: float) -> dict[str, Any]:
    info = trajectory.info
    time_s = trajectory.time_s
    phase = info["phase"].astype(int)
    maneuver = info["maneuver"].astype(int)
    force = info["ground_truth.contact_force_N"]
    speed = np.hypot(info["ground_truth.sampler_x_dot_m_s"], info["ground_truth.sampler_y_dot_m_s"])
    losses = info["ground_truth.contact_losses"]
    results: dict[str, Any] = {}
    maneuvers = []
    for k in range(int(trajectory.task_info.get("maneuvers", 1))):
        rows = np.flatnonzero((phase == CONTACT_PHASE) & (maneuver == k))
        if rows.size == 0:
            maneuvers.append({"reached_contact": False})
            continue
        start = float(time_s[rows[0]] - info["time_in_phase_s"][rows[0]])
        before = float(losses[rows[0] - 1]) if rows[0] > 0 else 0.0
        entry = maneuver_metrics(time_s[rows], force[rows], speed[rows], losses[rows], start, desired_force, before)
        entry["reached_contact"] = True
        maneuvers.append(entry)
    if len(maneuvers) == 1:
        results.update(maneuvers[0])
    else:
        for k, entry in enumerate(maneuvers):
            results[f"maneuver_{k + 1}"] = entry
    results["desired_contact_force_N"] = desired_force
    results["episode_duration_s"] = float(time_s[-1])
    results["torque_clipped_steps"] = int(info["action_clipped_count"][-1]) if "action_clipped_count" in info else 0
    return results
