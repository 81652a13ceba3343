"""pvfc_lqr in rigid contact (the gear task, papers/002 Sec. 5): why the paper's loop bounces
on the shaft's shoulder, and the documented change of method (``lqr_force_limit_N``) that stops it.

docs/panda_results.md ("Contact") has the time series. In short: the LQR integrates the whole
measured force (the Panda's external-wrench estimate sees the gear's contacts too); a force
impulse J steps the setpoint by sqrt(q3 + beta^2) J, so a 1 ms impact sample of 0.2-2 kN on
the shoulder throws the setpoint 3 cm to 2 m, the PVFC asks for up to 2800 N m, the torque
clips and the gear bounces 6-15 mm off the seat, again and again, until the episode ends.
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest

from interaction_bench.controllers.panda.riccati import PAPER_BETA, damping_from_ratio
from interaction_bench.controllers.panda.setpoint_law import RobustLqrSetpoint


@pytest.mark.parametrize("stiffness, damping_ratio, q3", [(1500.0, 1.0, 1.0), (250.0, 0.4, 10.0), (800.0, 2.0, 0.02)])
def test_a_force_impulse_steps_the_setpoint_by_sqrt_q3_times_the_impulse(stiffness, damping_ratio, q3):
    """The LQR's response to an impact: x^d jumps by g3 J, g3 = b^T S e_3 = sqrt(q3 + beta^2) (35)."""
    law = RobustLqrSetpoint(10.0, damping_from_ratio(10.0, stiffness, damping_ratio), stiffness, 320.0, 160.0,
                            1e-3, 1e-3, q3, PAPER_BETA)
    assert law.gain_force_integral == pytest.approx(math.sqrt(q3 + PAPER_BETA**2), rel=1e-9)
    law.reset(0.4)
    before = law.update(0.4, 0.0, 0.0, 0.001)
    after = law.update(0.4, 0.0, 500.0, 0.001)  # one 1 ms sample of a 500 N impact pushing up
    assert after - before == pytest.approx(math.sqrt(q3 + PAPER_BETA**2) * 0.5, rel=1e-9)  # along the push

    limited = RobustLqrSetpoint(10.0, damping_from_ratio(10.0, stiffness, damping_ratio), stiffness, 320.0, 160.0,
                                1e-3, 1e-3, q3, PAPER_BETA, force_error_limit_N=30.0)
    limited.reset(0.4)
    before = limited.update(0.4, 0.0, 0.0, 0.001)
    after = limited.update(0.4, 0.0, 500.0, 0.001)
    assert after - before == pytest.approx(math.sqrt(q3 + PAPER_BETA**2) * 0.030, rel=1e-9)
    assert limited.limited_steps == 1
    within = limited.update(0.4, 0.0, -29.0, 0.001) - after  # a human-sized force is integrated as before
    assert within == pytest.approx(-math.sqrt(q3 + PAPER_BETA**2) * 0.029, rel=1e-9)
    assert limited.limited_steps == 1
    with pytest.raises(ValueError):
        RobustLqrSetpoint(10.0, 100.0, 1500.0, 320.0, 160.0, 1e-3, 1e-3, 1.0, 1e-4, force_error_limit_N=0.0)


pytest.importorskip("interaction_bench.tasks.panda_human.env")

import interaction_bench  # noqa: E402,F401
from interaction_bench import make_controller, rollout  # noqa: E402

GEAR = "interaction_bench/PandaGearAssembly-v0"
# the gear starts 1 cm above the shaft's tip, on its axis; the human pushes it down in 1 s and holds
SHORT_INSERTION = dict(start_position_m=(0.5, 0.12, 0.37), approach_height_m=0.01, approach_duration_s=0.3,
                       descent_duration_s=1.0, aiming_error_std_m=0.0, initial_hold_s=0.1)


def _insertion(**controller_options):
    env = gymnasium.make(GEAR, **SHORT_INSERTION)
    result = rollout(env, make_controller(GEAR, "pvfc_lqr", **controller_options), seed=0, record_states=False)
    env.close()
    height = result.trajectory.info["ground_truth.gear_height_above_seat_m"]
    seated_from = int(np.argmax(height < 1e-3))
    assert height[seated_from] < 1e-3, "the gear never reached the seat"
    measured_z = result.trajectory.observations["interaction_force_N"][seated_from + 50 :, 2]
    return result.metrics, float(np.max(height[seated_from:])), float(np.sqrt(np.mean(measured_z**2)))


def test_paper_loop_bounces_the_seated_gear():
    """The paper's controller (the whole measured force into the LQR): the finding, kept reproducible."""
    metrics, bounce, _ = _insertion()
    controller = metrics["controller"]
    assert metrics["seated"]
    assert bounce > 0.005  # measured 14.6 mm: the gear leaves the seat after it first seats
    assert metrics["ee_jerk_rms_m_s3"] > 200.0  # 597 m/s^3
    assert controller["torque_clipped_steps"] > 50  # 137 steps
    assert controller["max_joint_tracking_error_rad"] > 0.05  # 0.10 rad


def test_force_limited_lqr_seats_the_gear_without_bouncing():
    """``lqr_force_limit_N=30``: the LQR integrates at most a human-sized force; contact impacts only
    reach the impedance (which yields to them) and the gear stays on the seat.

    What the limit does not remove: in stiff contact the integral loop is still unstable, and the
    limit bounds it to a force chatter at the control rate of about +-limit (the admittance
    baseline: 0.2 N RMS). The last assertion bounds it (by 1.5 x the limit)."""
    metrics, bounce, chatter_rms = _insertion(lqr_force_limit_N=30.0)
    controller = metrics["controller"]
    assert metrics["seated"] and metrics["failure"] is None
    assert bounce < 0.002  # measured 0.87 mm
    assert metrics["ee_jerk_rms_m_s3"] < 80.0  # measured 39 m/s^3 (the admittance baseline: 13-18)
    assert controller["torque_clipped_steps"] <= 10  # measured 3
    assert controller["pvfc_saturated_steps"] == 0
    assert controller["max_joint_tracking_error_rad"] < 0.03  # measured 0.011 rad
    assert controller["lqr_force_limited_steps"]["z"] > 0  # the limit did act (on the impacts)
    assert chatter_rms < 1.5 * 30.0  # measured 33 N RMS of measured F_z on the seat (the paper: 110 N)
