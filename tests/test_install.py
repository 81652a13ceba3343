"""A non-editable install ships the MJCF models and maps tasks/controllers into the namespace."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    target = tmp_path_factory.mktemp("site")
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation", "--no-index",
         "--quiet", "--target", str(target), str(ROOT)],
        check=True,
        cwd=tmp_path_factory.mktemp("build-cwd"),
    )
    return target


def test_wheel_has_no_top_level_tasks_or_controllers(installed):
    names = {p.name for p in installed.iterdir()}
    assert "interaction_bench" in names
    assert "tasks" not in names and "controllers" not in names and "models" not in names
    assert (installed / "interaction_bench" / "models" / "spacecraft_sampler.xml").exists()


def test_gymnasium_make_works_from_another_directory(installed, tmp_path):
    code = (
        "import gymnasium, interaction_bench, numpy as np;"
        "env = gymnasium.make('interaction_bench/SpacecraftSampling-v0');"
        "env.reset(seed=0); env.step(np.zeros(2));"
        "import interaction_bench.tasks.spacecraft_sampling.env as m;"
        "print(m.__file__)"
    )
    env = {**os.environ, "PYTHONPATH": str(installed), "PYTHONNOUSERSITE": "1"}
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, check=True,
                         capture_output=True, text=True)
    assert out.stdout.strip().startswith(str(installed))
