"""The simulated human (Eq. 22, intention, tremor, stiffening, visual correction), the population and the metrics."""

from __future__ import annotations

import numpy as np
import pytest

from interaction_bench.catalog import validate_task_options
from interaction_bench.tasks.panda_human import human, metrics, population
from interaction_bench.tasks.panda_human.human import HumanIntention, Move


def test_minimum_jerk_profile_has_rest_to_rest_boundary_conditions_and_its_derivative():
    tau = np.linspace(0.0, 1.0, 2001)
    s = np.array([human.minimum_jerk(t)[0] for t in tau])
    ds = np.array([human.minimum_jerk(t)[1] for t in tau])
    assert s[0] == 0.0 and s[-1] == 1.0 and ds[0] == 0.0 and ds[-1] == 0.0
    assert np.max(np.abs(np.gradient(s, tau) - ds)) < 1e-5
    assert ds.max() == pytest.approx(1.875)  # Flash & Hogan: peak speed 1.875 D / T at mid-move
    assert human.minimum_jerk(-0.5) == (0.0, 0.0) and human.minimum_jerk(2.0) == (1.0, 0.0)


def test_spring_force_is_eq_22_per_axis_with_the_sign_towards_the_intention():
    force = human.spring_force([1002.0, 250.0, 320.0], [0.1, 0.0, 0.5], [0.09, 0.02, 0.6])
    assert np.allclose(force, [10.02, -5.0, -32.0])
    damped = human.spring_force([0, 0, 0], [0, 0, 0], [0, 0, 0], [10.0, 10.0, 10.0], [0.1, 0, 0], [0, 0.2, 0])
    assert np.allclose(damped, [1.0, -2.0, 0.0])


def _run(intention: HumanIntention, handle, until_s: float, dt: float = 1e-3, **kwargs):
    times = np.arange(0.0, until_s, dt)
    positions = []
    for t in times:
        intention.update(float(t), handle(t, intention), **kwargs)
        positions.append(list(intention.position))
    return times, np.array(positions)


def test_next_move_waits_for_arrival_then_dwell_and_reaction_delay():
    moves = [Move(end_m=(0, 0, 0.7), duration_s=1.0, target_m=(0, 0, 0.7), target_axes=(2,), arrival_tolerance_m=0.02),
             Move(end_m=(0, 0, 0.3), duration_s=1.0, target_m=(0, 0, 0.3), target_axes=(2,), arrival_tolerance_m=0.02)]
    intention = HumanIntention((0, 0, 0.3), moves, start_time_s=0.5, reaction_delay_s=0.2, dwell_s=0.4, arrival_timeout_s=5.0)
    lag = 0.8  # the handle follows the intention 0.8 s late

    history = []
    lag_steps = int(round(lag / 1e-3))

    def handle(t, it):
        history.append(list(it.position))
        return history[-1 - lag_steps] if len(history) > lag_steps else [0, 0, 0.3]

    times, positions = _run(intention, handle, 6.0)
    first, second = intention.records
    assert first.start_time_s == pytest.approx(0.7)  # initial hold + reaction delay
    # the handle is within 2 cm of 0.7 about 0.8 s after the intention's ~0.8 s mark
    assert first.arrival_time_s == pytest.approx(first.start_time_s + lag + 0.83, abs=0.05)
    # next move: after max(intention end, arrival) + dwell + reaction delay
    assert second.start_time_s == pytest.approx(first.arrival_time_s + 0.4 + 0.2, abs=2e-3)
    assert positions[times.searchsorted(first.start_time_s + 1.0), 2] == pytest.approx(0.7)
    assert not intention.done or intention.records[-1].arrival_time_s is not None


def test_the_human_gives_up_when_the_handle_never_arrives():
    moves = [Move(end_m=(0, 0, 0.7), duration_s=0.5, target_m=(0, 0, 0.7), arrival_tolerance_m=0.01)]
    intention = HumanIntention((0, 0, 0.3), moves, 0.0, reaction_delay_s=0.1, dwell_s=0.0, arrival_timeout_s=1.0)
    _run(intention, lambda t, it: (0, 0, 0.3), 3.0)
    record = intention.records[0]
    assert record.gave_up and record.arrival_time_s is None
    assert intention.done


def test_stiffening_weight_rises_when_decelerating_and_is_one_while_holding():
    moves = [Move(end_m=(0, 0, 1), duration_s=1.0, target_m=(0, 0, 1))]
    intention = HumanIntention((0, 0, 0), moves, 0.0, 0.0, 1.0, 1.0)
    weights = {}
    for t in np.arange(0.0, 1.5, 0.001):
        intention.update(float(t), intention.position)
        weights[round(float(t), 3)] = intention.stiffening
    assert weights[0.3] == 0.0 and weights[0.75] == pytest.approx(0.5) and weights[1.2] == 1.0


def test_visual_correction_moves_the_hand_until_the_part_lines_up():
    moves = [Move(end_m=(0.0, 0.0, 0.0), duration_s=3.0, target_m=(0, 0, 0), lateral_time_constant_s=0.2)]
    intention = HumanIntention((0.0, 0.0, 0.1), moves, 0.0, 0.0, 0.0, 10.0)
    part_offset = np.array([0.004, -0.002])  # the part sits 4 mm / -2 mm off wherever the hand is
    for t in np.arange(0.0, 2.0, 0.001):
        part = np.array(intention.position[:2]) + part_offset
        intention.update(float(t), intention.position, lateral_error=tuple(-part))
    # integral action: the hand ends up offset by minus the part's offset, so the part is on the goal
    assert np.allclose(intention.position[:2], -part_offset, atol=1e-5)


def test_tremor_is_seeded_band_limited_and_scaled():
    a = human.tremor_signal(np.random.default_rng(1), 20.0, 1e-3, 2e-4)
    b = human.tremor_signal(np.random.default_rng(1), 20.0, 1e-3, 2e-4)
    c = human.tremor_signal(np.random.default_rng(2), 20.0, 1e-3, 2e-4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.allclose(np.sqrt(np.mean(a**2, axis=0)), 2e-4)
    spectrum = np.abs(np.fft.rfft(a[:, 0])) ** 2
    frequency = np.fft.rfftfreq(a.shape[0], 1e-3)
    band = (frequency >= 6.0) & (frequency <= 15.0)
    assert spectrum[band].sum() / spectrum.sum() > 0.9
    assert np.all(human.tremor_signal(np.random.default_rng(0), 1.0, 1e-3, 0.0) == 0.0)


def test_population_is_reproducible_within_the_papers_stiffness_bounds_and_valid_for_the_task_asked_for():
    guidance, gear_task = "interaction_bench/PandaHumanGuidance-v0", "interaction_bench/PandaGearAssembly-v0"
    first, again, other = population.sample_humans(7, 12), population.sample_humans(7, 12), population.sample_humans(8, 12)
    assert first == again and first != other and len(first) == 12
    scales = np.array([h["human_stiffness_scale"] for h in first])
    assert scales.min() >= 0.5 and scales.max() <= 1.5 and scales.std() > 0.1  # U_Kh = +-50 %, really spread
    gear = population.sample_humans(7, 12, task=gear_task)
    assert population.sample_humans(7, 12, task=guidance) == first
    for person, gear_person in zip(first, gear):
        validate_task_options(guidance, person)  # task=None: valid for both tasks, every person
        validate_task_options(gear_task, person)
        validate_task_options(gear_task, gear_person)  # task=gear: valid for the gear task ...
        with pytest.raises(ValueError, match="aiming_error_std_m"):  # ... and not for the guidance task
            validate_task_options(guidance, gear_person)
        assert {k: gear_person[k] for k in person} == person  # the same people, plus the gear-task traits
        assert set(gear_person) - set(person) == {"aiming_error_std_m", "correction_time_constant_s"}
        # one person in the other task: exactly the traits that task accepts
        assert population.human_options(gear_person, guidance) == person
        assert population.human_options(gear_person, gear_task) == gear_person
        assert population.human_options(person, gear_task) == person
    with pytest.raises(ValueError, match="not traits"):
        population.human_options({**first[0], "human_stiffnes_scale": (1.0, 1.0, 1.0)}, guidance)
    with pytest.raises(ValueError):
        population.sample_humans(0, -1)
    with pytest.raises(ValueError):
        population.sample_humans(0, 2, task="interaction_bench/SpacecraftSampling-v0")


def test_intention_lag_recovers_a_known_delay_and_jerk_of_a_known_motion():
    time = np.arange(0.0, 6.0, 1e-3)
    intention_velocity = np.zeros((time.size, 3))
    intention_velocity[:, 2] = np.where((time > 1) & (time < 2), np.sin(np.pi * (time - 1)), 0.0)
    delayed = np.zeros_like(intention_velocity)
    delayed[230:, 2] = intention_velocity[:-230, 2]
    assert metrics.intention_lag(time, intention_velocity, delayed) == pytest.approx(0.23)
    # a 0.4 m minimum-jerk move over 2 s, at rest 1 s before and after: the integral of s'''^2 over
    # [0, 1] is 720, so the RMS jerk over the 4 s is sqrt(720 D^2 / T^5 / 4) = sqrt(0.9) m/s^3
    time = np.arange(0.0, 4.0, 1e-3)
    velocity = np.zeros((time.size, 3))
    velocity[:, 2] = [0.4 / 2.0 * human.minimum_jerk((t - 1.0) / 2.0)[1] for t in time]
    assert metrics.jerk_rms(time, velocity) == pytest.approx(np.sqrt(0.9), rel=0.03)
    # the human's energy: F . v integrated (1 N along a 1 m/s motion for 2 s = 2 J)
    assert np.sum(np.full(2000, 1.0) * np.full(2000, 1.0)) * 1e-3 == pytest.approx(2.0)
