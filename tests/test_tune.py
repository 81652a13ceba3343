"""Simulated users (hidden costs, inconsistent answers) and `interaction-bench tune`."""

from __future__ import annotations

import json

import numpy as np
import pytest

from interaction_bench.cli import main
from interaction_bench.tasks.panda_human.simulated_users import SimulatedUser, blended_weights, sample_users

HUMANS = [{"human_stiffness_scale": (1.0, 1.0, 1.0)} for _ in range(10)]
CALM = {"human_effort_rms_N": 12.0, "human_effort_max_N": 35.0, "ee_jerk_rms_m_s3": 12.0, "intention_lag_s": 0.15,
        "wall_violation_m": 0.0006, "failure": None}
BRISK = {"human_effort_rms_N": 6.0, "human_effort_max_N": 13.0, "ee_jerk_rms_m_s3": 50.0, "intention_lag_s": 0.05,
         "wall_violation_m": 0.0034, "failure": None}


def test_reactive_and_stable_users_disagree_and_failures_lose():
    reactive = SimulatedUser("r", {}, blended_weights(1.0), 1.0)
    stable = SimulatedUser("s", {}, blended_weights(0.0), 0.0)
    assert reactive.prefer(BRISK, CALM) == -1 and reactive.prefer(CALM, BRISK) == 1
    assert stable.prefer(CALM, BRISK) == -1
    assert reactive.prefer(CALM, dict(CALM)) == 0
    assert reactive.cost({**BRISK, "failure": "diverged"}) == float("inf")
    # the cost is the weighted sum of normalized metrics
    weights = blended_weights(1.0)
    assert reactive.cost(BRISK) == pytest.approx(6.0 / 10 * weights["human_effort_rms_N"] + 13.0 / 30 * weights["human_effort_max_N"]
                                                 + 50.0 / 30 * weights["ee_jerk_rms_m_s3"] + 0.05 / 0.1 * weights["intention_lag_s"]
                                                 + 0.0034 / 0.005 * weights["wall_violation_m"])


def test_inconsistent_answers_flip_at_the_stated_rate_and_are_reproducible():
    user = SimulatedUser("r", {}, blended_weights(1.0), 1.0, inconsistency_probability=0.2, seed=3)
    answers = [user.prefer(BRISK, CALM) for _ in range(2000)]
    assert np.mean(np.array(answers) == 1) == pytest.approx(0.2, abs=0.03)
    again = SimulatedUser("r", {}, blended_weights(1.0), 1.0, inconsistency_probability=0.2, seed=3)
    assert [again.prefer(BRISK, CALM) for _ in range(2000)] == answers


def test_population_spans_reactive_to_stable_and_is_seeded():
    users = sample_users(0, 10, human_options=HUMANS)
    reactivity = [u.reactivity for u in users]
    assert min(reactivity) < 0.15 and max(reactivity) > 0.85
    assert [u.weights for u in sample_users(0, 10, human_options=HUMANS)] == [u.weights for u in users]
    assert [u.weights for u in sample_users(1, 10, human_options=HUMANS)] != [u.weights for u in users]
    with pytest.raises(ValueError):
        SimulatedUser("x", {}, blended_weights(0.5), 0.5, inconsistency_probability=0.7)


def test_users_carry_the_traits_of_the_task_they_are_sampled_for():
    pytest.importorskip("interaction_bench.tasks.panda_human.env")
    from interaction_bench.catalog import validate_task_options

    guidance, gear = "interaction_bench/PandaHumanGuidance-v0", "interaction_bench/PandaGearAssembly-v0"
    for_guidance, for_gear = sample_users(0, 10, task=guidance), sample_users(0, 10, task=gear)
    for a, b in zip(for_guidance, for_gear):
        validate_task_options(guidance, a.task_options)
        validate_task_options(gear, b.task_options)
        assert "correction_time_constant_s" in b.task_options  # the person's own, not the task default
        assert (a.name, a.weights, a.seed) == (b.name, b.weights, b.seed)  # the same users
        assert {k: b.task_options[k] for k in a.task_options} == a.task_options  # the same people


def test_tune_cli_rejects_bad_input_with_exit_2(capsys):
    assert main(["tune", "interaction_bench/SpacecraftSampling-v0", "--controller", "robust", "--out", "/tmp/x"]) == 2
    assert main(["tune", "interaction_bench/PandaHumanGuidance-v0", "--controller", "pvfc_lqr", "--queries", "1",
                 "--out", "/tmp/x"]) == 2
    errors = capsys.readouterr().err.strip().splitlines()
    assert len(errors) == 2 and all(line.startswith("error: ") for line in errors)


def test_tune_cli_runs_a_short_tuning_run_and_writes_history_and_plot(tmp_path):
    pytest.importorskip("interaction_bench.tasks.panda_human.env")
    out = tmp_path / "tune"
    code = main(["tune", "interaction_bench/PandaHumanGuidance-v0", "--controller", "pvfc_lqr", "--queries", "4",
                 "--workers", "1", "--set", "slow_cycles=1", "--set", "fast_cycles=0", "--set", "slow_move_duration_s=1.0",
                 "--set", "initial_hold_s=0.2", "--out", str(out), "--quiet"])
    assert code == 0
    history = [json.loads(line) for line in (out / "history.jsonl").read_text().splitlines()]
    assert len(history) == 4
    assert all(h["candidate_status"] == "ok" for h in history)
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["best"]) == {"stiffness_N_per_m", "damping_ratio", "q3"}
    assert 250 <= summary["best"]["stiffness_N_per_m"] <= 1500
    assert (out / "tuning.png").stat().st_size > 1000
    # the incumbent after each query is the sample the user preferred
    for h in history:
        assert h["best"] == (h["candidate"] if h["preference"] == -1 else h["incumbent"])
