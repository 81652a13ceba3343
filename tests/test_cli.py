"""The command line: list, run (files written), bench (figures present), error handling."""

import json

import numpy as np
import pytest

from interaction_bench.cli import main

TASK = "interaction_bench/SpacecraftSampling-v0"


def test_list_shows_tasks_and_controllers(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert TASK in out and "joint_pd" in out


def test_run_writes_metrics_trajectory_plots_and_video(tmp_path):
    out = tmp_path / "run"
    code = main([
        "run", TASK, "--controller", "joint_pd", "--out", str(out), "--video",
        "--set", "contact_model=hunt_crossley", "--set", "stiffness=2e5", "--set", "restitution=0.9",
        "--set", "initial_height=0.003", "--set", "contact_duration=0.2", "--set", "departure_duration=0.05",
        "--width", "160", "--height", "120", "--fps", "20",
    ])
    assert code == 0
    record = json.loads((out / "metrics.json").read_text())
    assert record["options"]["contact_model"] == "hunt_crossley" and record["options"]["restitution"] == 0.9
    assert record["metrics"]["peak_contact_force_N"] > 0
    assert (out / "trajectory.npz").stat().st_size > 0
    assert (out / "contact_force.png").stat().st_size > 1000
    video = out / "rollout.mp4"
    assert video.stat().st_size > 1000
    assert video.read_bytes()[4:8] == b"ftyp"  # an MP4 container


def test_run_rejects_unknown_option_with_a_clear_message(tmp_path, capsys):
    code = main(["run", TASK, "--controller", "joint_pd", "--out", str(tmp_path), "--set", "stifness=3"])
    assert code == 2
    assert "unknown option" in capsys.readouterr().err


def test_bench_prints_the_spacecraft_figures(tmp_path, capsys):
    path = tmp_path / "bench.json"
    assert main(["bench", "--only", "spacecraft", "--quick", "--json", str(path)]) == 0
    figures = json.loads(path.read_text())
    assert figures["spacecraft.env_steps_per_s"] > 0 and figures["spacecraft.mj_steps_per_s"] > 0
    assert np.isfinite(figures["spacecraft.env_step_overhead_ratio"])
