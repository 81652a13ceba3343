"""A ``dm_env`` adapter, for agents and tools built on dm_control / dm_env.

``DmEnvAdapter(gymnasium.make(task_id))`` exposes any interaction_bench task as a
``dm_env.Environment``: ``observation_spec()`` / ``action_spec()`` built from
the Gymnasium spaces (a Dict observation becomes a dict of ``ArraySpec``), and
``TimeStep``s with ``discount = 0`` on termination and ``1`` on truncation
(dm_env's convention for time limits). dm_control itself is not needed at run
time beyond its ``dm_env`` dependency.
"""

from __future__ import annotations

from typing import Any

import dm_env
import numpy as np
from dm_env import specs
from gymnasium import spaces


def _spec(space: spaces.Space, name: str):
    if isinstance(space, spaces.Dict):
        return {key: _spec(sub, key) for key, sub in space.spaces.items()}
    if isinstance(space, spaces.Box):
        if np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high)):
            return specs.BoundedArray(space.shape, space.dtype, space.low, space.high, name=name)
        return specs.Array(space.shape, space.dtype, name=name)
    if isinstance(space, spaces.Discrete):
        return specs.DiscreteArray(int(space.n), dtype=np.int64, name=name)
    raise TypeError(f"no dm_env spec for space {space!r}")


def _convert(observation: Any, space: spaces.Space):
    if isinstance(space, spaces.Dict):
        return {key: _convert(observation[key], sub) for key, sub in space.spaces.items()}
    if isinstance(space, spaces.Discrete):
        return np.int64(observation)
    return np.asarray(observation, dtype=space.dtype)


class DmEnvAdapter(dm_env.Environment):
    """Wrap a Gymnasium env (an interaction_bench task) as a ``dm_env.Environment``."""

    def __init__(self, env, seed: int | None = None) -> None:
        self.env = env
        self._seed = seed
        self._needs_reset = True
        self.last_info: dict[str, Any] = {}

    def reset(self) -> dm_env.TimeStep:
        observation, self.last_info = self.env.reset(seed=self._seed)
        self._seed = None  # seed the first episode only; later episodes continue the stream
        self._needs_reset = False
        return dm_env.restart(_convert(observation, self.env.observation_space))

    def step(self, action) -> dm_env.TimeStep:
        if self._needs_reset:
            return self.reset()
        observation, reward, terminated, truncated, self.last_info = self.env.step(action)
        observation = _convert(observation, self.env.observation_space)
        if terminated:
            self._needs_reset = True
            return dm_env.termination(reward, observation)
        if truncated:
            self._needs_reset = True
            return dm_env.truncation(reward, observation)
        return dm_env.transition(reward, observation)

    def observation_spec(self):
        return _spec(self.env.observation_space, "observation")

    def action_spec(self):
        return _spec(self.env.action_space, "action")

    @property
    def physics_model(self):
        """The MuJoCo model (``mujoco.MjModel``) of the wrapped task."""
        return self.env.unwrapped.model

    def close(self) -> None:
        self.env.close()
