"""The compiled PCAC step (controllers/spacecraft/pcac/fast.py) equals the reference numpy path.

Over a whole contact phase, step by step: the reference controller closes the
loop; before each step the fast controller is given the reference's state
(RLS coefficients and covariance, error window and its sums, regressor
history, the applied augmentation), both take the step on the same
observation, and the torques, the updated RLS state, the forgetting factor and
the QP solution u_aug are compared. Tolerances: 1e-10 relative on the
coefficients and 1e-8 on the covariance (relative to its largest entry),
1e-7 on lambda_k (the rank-aware F statistic amplifies the rounding of the
window sums), 1e-9 relative on the QP cost at the two solutions, 1e-6 on u_aug
(of +-100) where cond(H) < 1e9 (the fast path sums H's blocks in another
order; in the first contact steps cond(H) reaches 1e14-1e16 and u is defined
only to cond * eps there), and 1e-6 N m on the torques. (Without the re-synchronization the two paths drift apart from
these rounding differences on the soft Hunt-Crossley surfaces, where the
closed loop itself is that sensitive: see the closed-loop comparison below.)
"""

import copy

import gymnasium
import numpy as np
import pytest

import interaction_bench  # noqa: F401
from interaction_bench import make_controller, rollout
from interaction_bench.controllers.spacecraft.pcac import fast

pytestmark = pytest.mark.skipif(not fast.AVAILABLE, reason="numba not installed (the fast path is optional)")

TASK = "interaction_bench/SpacecraftSampling-v0"

SURFACES = {
    "kv_soft_300_0.35": dict(contact_model="kelvin_voigt", stiffness=300.0, damping=0.35),
    "kv_stiff_2e5_5": dict(contact_model="kelvin_voigt", stiffness=2e5, damping=5.0),
    "hc_300_0.2": dict(contact_model="hunt_crossley", stiffness=300.0, restitution=0.2),
}


def _synchronize(compiled, reference):
    compiled.identifier = fast.FastIdentifierState(reference.identifier)
    for name in ("past_outputs", "past_inputs", "augmentation", "previous_augmentation"):
        setattr(compiled, name, getattr(reference, name).copy())
    compiled.samples_in_contact = reference.samples_in_contact


def _stepwise(env, controller_options=None, method=fast.METHOD_RICCATI):
    options = dict(controller_options or {})
    reference = make_controller(TASK, "pcac", implementation="reference", **options)
    compiled = make_controller(TASK, "pcac", implementation="fast", **options)
    assert compiled.uses_fast_path and not reference.uses_fast_path
    compiled.fast_method = method
    compiled.fast_build_qp_data = True  # the kernel's (H, f) at every step, for the cost comparison below
    worst = {"torque": 0.0, "u_aug": 0.0, "theta": 0.0, "covariance": 0.0, "lambda": 0.0, "qp_cost": 0.0}
    counts = {"contact": 0, "fired": 0, "ill_conditioned": 0}
    original_reset, original_act = reference.reset, reference.act

    def reset(task_info):
        original_reset(task_info)
        compiled.reset(task_info)

    def act(observation, info):
        if reference.in_contact and reference.identifier is not None:
            _synchronize(compiled, reference)
        torque = original_act(observation, info)
        torque_fast = compiled.act(observation, info)
        worst["torque"] = max(worst["torque"], float(np.max(np.abs(torque - torque_fast))))
        if reference.in_contact:
            counts["contact"] += 1
            ref_id, fast_id = reference.identifier, compiled.identifier
            counts["fired"] += ref_id.forgetting_factor < 1.0
            for key, a, b in (("theta", ref_id.coefficients, fast_id.coefficients),
                              ("covariance", ref_id.covariance_factor, fast_id.covariance_factor)):
                worst[key] = max(worst[key], float(np.max(np.abs(a - b)) / np.max(np.abs(a))))
            worst["lambda"] = max(worst["lambda"], abs(ref_id.forgetting_factor - fast_id.forgetting_factor))
            # the QP: the same cost at both solutions (relative), and the same first move where H is
            # well conditioned (at touch-down cond(H) reaches 1e14-1e16: u is then defined only to cond * eps)
            hessian, gradient, _ = compiled._fast_work
            cost = [0.5 * u @ hessian @ u + gradient @ u
                    for u in (reference._last["result"].solution, compiled._last["result"].solution)]
            worst["qp_cost"] = max(worst["qp_cost"], abs(cost[0] - cost[1]) / max(1.0, abs(cost[0])))
            difference = float(np.max(np.abs(reference.augmentation - compiled.augmentation)))
            if difference > 1e-6 and np.linalg.cond(hessian) > 1e9:
                counts["ill_conditioned"] += 1
            else:
                worst["u_aug"] = max(worst["u_aug"], difference)
        return torque

    reference.reset, reference.act = reset, act
    result = rollout(env, reference, seed=0, record_states=False)
    env.close()
    return worst, counts, result


def _assert_equal(worst):
    assert worst["theta"] < 1e-10 and worst["covariance"] < 1e-8 and worst["lambda"] < 1e-7, worst
    assert worst["torque"] < 1e-6 and worst["u_aug"] < 1e-6 and worst["qp_cost"] < 1e-9, worst


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_fast_path_equals_reference_at_every_step_of_a_whole_contact_phase(name):
    env = gymnasium.make(TASK, initial_height=0.01, departure_duration=0.02, contact_duration=1.0, **SURFACES[name])
    worst, counts, _ = _stepwise(env)
    assert counts["contact"] == 2000  # the whole (1 s) contact phase, touch-down to departure
    _assert_equal(worst)


def test_dense_method_of_the_kernel_equals_reference_too():
    """The kernel's other unconstrained solver (Cholesky of H) against the reference, same tolerances."""
    env = gymnasium.make(TASK, initial_height=0.01, departure_duration=0.02, contact_duration=0.5,
                         **SURFACES["kv_stiff_2e5_5"])
    worst, counts, _ = _stepwise(env, method=fast.METHOD_DENSE)
    assert counts["contact"] == 1000
    _assert_equal(worst)


def test_fast_path_equals_reference_when_forgetting_fires_on_a_second_surface():
    """The double maneuver exercises the F-test firing, the carried-over state and the trace bookkeeping."""
    env = gymnasium.make(TASK, scenario="double_linear", initial_height=0.01, contact_duration=0.5,
                         ascent_duration=0.3, departure_duration=0.02)
    worst, counts, result = _stepwise(env)
    assert counts["fired"] > 10
    _assert_equal(worst)


def test_fast_path_closed_loop_reproduces_the_reference_metrics_on_a_stiff_surface():
    """Closed loop, no re-synchronization: the metrics the reproduction quotes agree to 1e-3 N / 1 ms."""
    metrics = {}
    for implementation in ("reference", "fast"):
        env = gymnasium.make(TASK, initial_height=0.01, departure_duration=0.02, contact_duration=1.0,
                             contact_model="kelvin_voigt", stiffness=2e5, damping=5.0)
        controller = make_controller(TASK, "pcac", implementation=implementation)
        metrics[implementation] = rollout(env, controller, seed=0, record_states=False).metrics
    for key in ("median_contact_force_N", "peak_contact_force_N", "contact_force_rmse_N"):
        assert metrics["fast"][key] == pytest.approx(metrics["reference"][key], abs=1e-3), key
    assert metrics["fast"]["time_to_within_10pct_s"] == pytest.approx(metrics["reference"]["time_to_within_10pct_s"], abs=1e-3)
