"""The common step loop: every controller of every task runs through :func:`rollout`.

``rollout(env, controller, seed=...)`` resets the env, hands the controller
the task's published ``task_info``, and steps until the episode ends. It
returns a :class:`RolloutResult` with a :class:`Trajectory` (observations,
actions, the task's info fields, controller diagnostics, the wall-clock
time of every controller call, and the MuJoCo states for replay rendering)
and the task's metrics.

The controller gets the observation and the public part of ``info`` only
(``info["ground_truth"]`` is removed, see :func:`interaction_bench.controller.public_info`).
"""

from __future__ import annotations

import json
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from interaction_bench.controller import public_info

#: steps between two calls of a rollout's ``progress`` callback
PROGRESS_EVERY = 500


def flatten(prefix: str, value: Any, out: dict[str, Any]) -> dict[str, Any]:
    """Flatten nested mappings into ``out`` with dotted keys (``ground_truth.contact_force_N``)."""
    if isinstance(value, Mapping):
        for key, item in value.items():
            flatten(f"{prefix}.{key}" if prefix else str(key), item, out)
    else:
        out[prefix] = value
    return out


def _numeric(value: Any) -> bool:
    if isinstance(value, (bool, int, float, np.number, np.bool_)):
        return True
    return isinstance(value, np.ndarray) and value.dtype.kind in "biuf"


class _SeriesLog:
    """Collects per-step dicts into arrays; numeric keys only, late or missing keys padded with NaN.

    Hot path of the rollout: values are stored as-is and converted once in :meth:`arrays`.
    """

    def __init__(self) -> None:
        self.columns: dict[str, list[Any]] = {}
        self.skipped: set[str] = set()
        self.length = 0

    def append(self, record: Mapping[str, Any]) -> None:
        flat: dict[str, Any] = {}
        for key, value in record.items():
            if isinstance(value, Mapping):
                flatten(str(key), value, flat)
            else:
                flat[key] = value
        columns = self.columns
        length = self.length
        for key, value in flat.items():
            column = columns.get(key)
            if column is None:
                if key in self.skipped:
                    continue
                if not _numeric(value):
                    self.skipped.add(key)
                    continue
                column = columns[key] = [None] * length
            # copy arrays: an env or controller may hand out the same buffer every step
            column.append(value.copy() if isinstance(value, np.ndarray) else value)
        self.length = length + 1
        if len(flat) < len(columns):
            for column in columns.values():
                if len(column) < self.length:
                    column.append(None)

    def arrays(self) -> dict[str, np.ndarray]:
        out = {}
        for key, column in self.columns.items():
            template = np.asarray(next(v for v in column if v is not None), dtype=np.float64)
            if any(v is None for v in column):
                column = [v if v is not None else np.full(template.shape, np.nan) for v in column]
            try:
                out[key] = np.asarray(column, dtype=np.float64)
            except (TypeError, ValueError):  # a key that changed shape or type: skip it
                continue
        return out


@dataclass
class Trajectory:
    """Time series of one episode. Index ``i`` of step arrays is control step ``i``.

    ``observations`` and ``info`` have ``T + 1`` rows (row 0 is the reset);
    ``actions``, ``rewards``, ``diagnostics`` and ``controller_time_s`` have ``T``.
    ``time_s`` has ``T + 1`` entries (simulation time of each observation).
    """

    time_s: np.ndarray
    observations: dict[str, np.ndarray]
    actions: np.ndarray
    rewards: np.ndarray
    info: dict[str, np.ndarray]
    diagnostics: dict[str, np.ndarray]
    controller_time_s: np.ndarray
    states: np.ndarray | None
    terminated: bool
    truncated: bool
    failure: str | None
    task_info: dict[str, Any] = field(default_factory=dict)

    @property
    def num_steps(self) -> int:
        return int(self.actions.shape[0])

    def series(self, key: str) -> np.ndarray:
        """Look up a series by ``"obs.NAME"``, ``"info.NAME"``, ``"diag.NAME"``, ``"action"``."""
        group, _, name = key.partition(".")
        table = {"obs": self.observations, "info": self.info, "diag": self.diagnostics}
        if group == "action":
            return self.actions if not name else self.actions[:, int(name)]
        if group not in table or name not in table[group]:
            raise KeyError(f"no series {key!r}")
        return table[group][name]

    def save(self, path: str | Path) -> None:
        arrays: dict[str, np.ndarray] = {
            "time_s": self.time_s,
            "actions": self.actions,
            "rewards": self.rewards,
            "controller_time_s": self.controller_time_s,
        }
        for group, table in (("obs", self.observations), ("info", self.info), ("diag", self.diagnostics)):
            for key, value in table.items():
                arrays[f"{group}/{key}"] = value
        if self.states is not None:
            arrays["states"] = self.states
        meta = {
            "terminated": self.terminated,
            "truncated": self.truncated,
            "failure": self.failure,
            "task_info": self.task_info,
        }
        arrays["meta_json"] = np.array(json.dumps(meta, default=_json_default))
        np.savez_compressed(path, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> "Trajectory":
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta_json"]))
            groups: dict[str, dict[str, np.ndarray]] = {"obs": {}, "info": {}, "diag": {}}
            for key in data.files:
                group, sep, name = key.partition("/")
                if sep and group in groups:
                    groups[group][name] = data[key]
            return cls(
                time_s=data["time_s"],
                observations=groups["obs"],
                actions=data["actions"],
                rewards=data["rewards"],
                info=groups["info"],
                diagnostics=groups["diag"],
                controller_time_s=data["controller_time_s"],
                states=data["states"] if "states" in data.files else None,
                terminated=meta["terminated"],
                truncated=meta["truncated"],
                failure=meta["failure"],
                task_info=meta["task_info"],
            )


@dataclass
class RolloutResult:
    trajectory: Trajectory
    metrics: dict[str, Any]


def _json_default(value: Any):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    raise TypeError(f"not JSON serializable: {type(value)}")


def controller_timing_metrics(controller_time_s: np.ndarray) -> dict[str, float]:
    if controller_time_s.size == 0:
        return {}
    us = controller_time_s * 1e6
    return {
        "controller_step_us_median": float(np.median(us)),
        "controller_step_us_p99": float(np.percentile(us, 99)),
        "controller_step_us_max": float(np.max(us)),
    }


def rollout(
    env,
    controller,
    *,
    seed: int | None = None,
    options: Mapping[str, Any] | None = None,
    max_steps: int | None = None,
    record_states: bool = True,
    progress: Callable[[int, float], None] | None = None,
) -> RolloutResult:
    """Run one episode of ``controller`` on ``env`` and return trajectory + metrics.

    ``options`` are the task's per-episode options (``env.reset(options=...)``).
    ``max_steps`` stops the episode early (reported as truncated, ``end_reason``
    ``"max_steps"``). ``record_states`` keeps the MuJoCo state of every step for
    replay rendering (cheap; batch sweeps may switch it off). ``progress`` is
    called as ``progress(steps, sim_time_s)`` every :data:`PROGRESS_EVERY` steps.

    ``metrics["end_reason"]`` says how the episode ended: ``"terminated"`` or
    ``"truncated"`` (by the task), ``"failure"`` (``metrics["failure"]`` holds
    the reason), ``"max_steps"``, or ``"time_limit_wrapper"`` (Gymnasium's
    TimeLimit cut it before the task ended it: ``spec.max_episode_steps`` is
    shorter than this configuration's episode; make the env with
    ``max_episode_steps=-1`` or a larger value). After a physics divergence the
    last logged state is the last good one (the step's own state was reset by
    MuJoCo).
    """
    base = env.unwrapped
    observation, info = env.reset(seed=seed, options=dict(options) if options else None)
    task_info = base.task_info
    controller.reset(task_info)
    diagnostics_fn = getattr(controller, "diagnostics", None)

    observations = _SeriesLog()
    infos = _SeriesLog()
    diagnostics = _SeriesLog()
    observations.append(observation if isinstance(observation, Mapping) else {"value": observation})
    infos.append(info)
    actions: list[np.ndarray] = []
    rewards: list[float] = []
    controller_time: list[float] = []
    times = [float(info.get("time_s", base.data.time))]
    states = [base.get_physics_state()] if record_states else None
    terminated = truncated = False
    failure = info.get("failure")

    end_reason = None
    while not (terminated or truncated):
        if max_steps is not None and len(actions) >= max_steps:
            truncated = True
            end_reason = "max_steps"
            break
        if progress is not None and len(actions) % PROGRESS_EVERY == 0:
            progress(len(actions), times[-1])
        start = time.perf_counter()
        action = controller.act(observation, public_info(info))
        controller_time.append(time.perf_counter() - start)
        if diagnostics_fn is not None:
            diagnostics.append(diagnostics_fn())
        observation, reward, terminated, truncated, info = env.step(action)
        actions.append(np.asarray(action, dtype=np.float64))
        rewards.append(float(reward))
        observations.append(observation if isinstance(observation, Mapping) else {"value": observation})
        infos.append(info)
        times.append(float(info.get("time_s", base.data.time)))
        if "failure" in info:
            failure = info["failure"]
        if states is not None:
            # after a divergence MuJoCo has reset the state: keep the last good one
            states.append(base.get_physics_state() if "failure" not in info else states[-1])
    if progress is not None:
        progress(len(actions), times[-1])
    if end_reason is None:
        if failure is not None:
            end_reason = "failure"
        elif terminated:
            end_reason = "terminated"
        elif truncated and getattr(base, "_needs_reset", "") is None:
            end_reason = "time_limit_wrapper"  # the task did not end it: a wrapper did
            spec = getattr(env, "spec", None)  # the wrapped env's spec names the wrapper's limit
            warnings.warn(
                f"Gymnasium's TimeLimit wrapper cut the episode after {len(actions)} steps "
                f"(max_episode_steps={getattr(spec, 'max_episode_steps', None)}) before the task's own "
                "configuration ended it; for an option that lengthens the episode pass "
                "gymnasium.make(id, max_episode_steps=-1) (or a larger N)",
                stacklevel=2,
            )
        else:
            end_reason = "truncated"

    trajectory = Trajectory(
        time_s=np.asarray(times),
        observations=observations.arrays(),
        actions=np.asarray(actions).reshape(len(actions), *base.action_space.shape),
        rewards=np.asarray(rewards),
        info=infos.arrays(),
        diagnostics=diagnostics.arrays(),
        controller_time_s=np.asarray(controller_time),
        states=np.asarray(states) if states is not None else None,
        terminated=bool(terminated),
        truncated=bool(truncated),
        failure=failure,
        task_info=task_info,
    )
    metrics = dict(base.compute_metrics(trajectory))
    metrics.update(controller_timing_metrics(trajectory.controller_time_s))
    episode_metrics = getattr(controller, "episode_metrics", None)
    if episode_metrics is not None:
        metrics["controller"] = dict(episode_metrics())
    metrics["num_steps"] = trajectory.num_steps
    metrics["failure"] = failure
    metrics["end_reason"] = end_reason
    return RolloutResult(trajectory=trajectory, metrics=metrics)


def to_jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays inside nested metrics to plain Python."""
    return json.loads(json.dumps(value, default=_json_default))
