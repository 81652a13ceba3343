"""interaction_bench: MuJoCo interaction-control tasks as Gymnasium environments.

Importing the package registers every task with Gymnasium under the
``interaction_bench/`` namespace (see :mod:`interaction_bench.catalog`), so
``gymnasium.make("interaction_bench/SpacecraftSampling-v0")`` works after
``import interaction_bench``.

Off-screen rendering goes through EGL: when the user has not chosen a GL
backend, ``MUJOCO_GL=egl`` is set here, before MuJoCo is imported (it works
on CPU-only machines through Mesa).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from interaction_bench.catalog import CONTROLLERS, TASKS, make_controller, register_tasks  # noqa: E402
from interaction_bench.controller import Controller  # noqa: E402
from interaction_bench.rollout import RolloutResult, Trajectory, rollout  # noqa: E402

__version__ = "0.1.0"

register_tasks()

__all__ = [
    "CONTROLLERS",
    "TASKS",
    "Controller",
    "RolloutResult",
    "Trajectory",
    "make_controller",
    "register_tasks",
    "rollout",
]
