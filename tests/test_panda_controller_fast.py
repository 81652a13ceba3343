"""The compiled control step of pvfc_lqr (controllers/panda/fast.py) equals the reference (numpy) step.

Recorded observation sequences (free motion with the walls; the gear's insertion with impacts,
torque clipping and field saturation; a tiny energy budget so the PI cap and the empty flywheel
act) are replayed through both paths: every torque, the counters and the loops' states agree
to rounding.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

pytest.importorskip("numba")
pytest.importorskip("interaction_bench.tasks.panda_human.env")

import interaction_bench  # noqa: E402,F401
from interaction_bench import make_controller, rollout  # noqa: E402

GUIDANCE = "interaction_bench/PandaHumanGuidance-v0"
GEAR = "interaction_bench/PandaGearAssembly-v0"
INSERTION = dict(start_position_m=(0.5, 0.12, 0.37), approach_height_m=0.01, approach_duration_s=0.3,
                 descent_duration_s=1.0, aiming_error_std_m=0.0, initial_hold_s=0.1)


def _recorded(task_id, task_options, controller_options, max_steps):
    env = gymnasium.make(task_id, **task_options)
    result = rollout(env, make_controller(task_id, "pvfc_lqr", fast_path=False, **controller_options), seed=0,
                     record_states=False, max_steps=max_steps)
    task_info = env.unwrapped.task_info
    env.close()
    observations = result.trajectory.observations
    return task_info, [{k: v[i] for k, v in observations.items()} for i in range(result.trajectory.num_steps)]


CASES = {
    # the human drives the handle to the upper wall: LQR, wall clamp with back-calculation
    "guidance": (GUIDANCE, dict(slow_cycles=0, fast_cycles=1, fast_move_duration_s=0.8), {}, 1800),
    # insertion and the bounce on the seat: torque clipping; a 10 mJ PI budget (capped); LQR on x, y, z
    "gear": (GEAR, INSERTION, dict(q3=10.0, energy_budget_J=0.01), 2800),
    # the force-error limit; a 0.6 J field (saturated, the flywheel runs empty)
    "gear_limited": (GEAR, INSERTION, dict(lqr_force_limit_N=30.0, total_energy_J=0.6, energy_budget_J=0.0), 2800),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_step_equals_the_reference_step(case):
    task_id, task_options, controller_options, steps = CASES[case]
    task_info, observations = _recorded(task_id, task_options, controller_options, steps)
    reference = make_controller(task_id, "pvfc_lqr", fast_path=False, **controller_options)
    compiled = make_controller(task_id, "pvfc_lqr", **controller_options)
    reference.reset(task_info)
    compiled.reset(task_info)
    assert compiled._fast is not None and reference._fast is None
    worst = 0.0
    for k, observation in enumerate(observations):
        expected, actual = reference.act(observation, {}), compiled.act(observation, {})
        worst = max(worst, float(np.max(np.abs(expected - actual))))
        if k % 500 == 0:  # the diagnostics read the flat state directly
            for key, value in reference.diagnostics().items():
                np.testing.assert_allclose(compiled.diagnostics()[key], value, rtol=1e-9, atol=1e-9, err_msg=key)
    assert worst < 1e-9, f"largest torque difference {worst:.3g} N m"
    metrics_reference, metrics_compiled = reference.episode_metrics(), compiled.episode_metrics()
    for key in ("pvfc_saturated_steps", "pvfc_flywheel_empty_steps", "pvfc_budget_limited_steps",
                "torque_clipped_steps", "lqr_force_limited_steps", "riccati_gain"):
        assert metrics_compiled[key] == metrics_reference[key], key
    for key in ("pvfc_injected_energy_J", "max_joint_tracking_error_rad"):
        assert metrics_compiled[key] == pytest.approx(metrics_reference[key], rel=1e-9, abs=1e-12), key
    # the loops' objects, brought up to date when read
    np.testing.assert_allclose(compiled.impedance.position, reference.impedance.position, atol=1e-12)
    np.testing.assert_allclose(compiled.impedance.rotation, reference.impedance.rotation, atol=1e-12)
    np.testing.assert_allclose(compiled.reference.q, reference.reference.q, atol=1e-12)
    np.testing.assert_allclose(compiled.setpoint, reference.setpoint, atol=1e-12)
    assert compiled.pvfc.flywheel_energy_J == pytest.approx(reference.pvfc.flywheel_energy_J, abs=1e-9)
    assert compiled.pvfc.tau == pytest.approx(reference.pvfc.tau, abs=1e-12)
    for i, law in reference.laws.items():
        assert compiled.laws[i].force_error_integral_N_s == pytest.approx(law.force_error_integral_N_s, abs=1e-12)
    if case == "guidance":  # the branches the replay is meant to exercise did run
        assert any(abs(o["end_effector_position_m"][2] - 0.7) < 0.01 for o in observations)
    elif case == "gear":
        assert metrics_reference["torque_clipped_steps"] > 0 and metrics_reference["pvfc_budget_limited_steps"] > 0
    else:
        assert metrics_reference["lqr_force_limited_steps"]["z"] > 0 and metrics_reference["pvfc_saturated_steps"] > 0
        assert metrics_reference["pvfc_flywheel_empty_steps"] > 0


def test_non_finite_observation_is_rejected_by_the_compiled_step():
    env = gymnasium.make(GUIDANCE, slow_cycles=0, fast_cycles=1)
    observation, _ = env.reset(seed=0)
    controller = make_controller(GUIDANCE, "pvfc_lqr")
    controller.reset(env.unwrapped.task_info)
    controller.act(observation, {})
    for key in ("interaction_force_N", "interaction_torque_N_m", "joint_velocity_rad_s"):
        bad = dict(observation)
        bad[key] = np.array(observation[key], dtype=float)
        bad[key][0] = np.nan
        with pytest.raises(ValueError, match="non-finite"):
            controller.act(bad, {})
    env.close()
