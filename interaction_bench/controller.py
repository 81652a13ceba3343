"""The Controller protocol of the common step loop.

A controller sees only what a real one would:

* at reset, the task's published information (``env.unwrapped.task_info``:
  control period, nominal model parameters, references, action semantics);
* at each step, the observation and the *public* part of ``info`` (the
  rollout strips ``info["ground_truth"]``, which exists for metrics only).

``act`` returns the action for the next control period. ``diagnostics``
(optional) returns a flat mapping of scalars / small arrays describing the
last ``act`` call (e.g. the forgetting factor of an RLS identifier); the
rollout logs them as time series. ``episode_metrics`` (optional) returns
controller-side summary numbers (e.g. QP failures) merged into the metrics.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Controller(Protocol):
    """What the rollout loop calls. See the module docstring for the contract."""

    name: str

    def reset(self, task_info: Mapping[str, Any]) -> None: ...

    def act(self, observation: Any, info: Mapping[str, Any]) -> np.ndarray: ...


class ControllerBase:
    """Convenience base: no diagnostics, no episode metrics."""

    name = "controller"

    def reset(self, task_info: Mapping[str, Any]) -> None:  # pragma: no cover - overridden
        self.task_info = dict(task_info)

    def act(self, observation: Any, info: Mapping[str, Any]) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def diagnostics(self) -> Mapping[str, Any]:
        return {}

    def episode_metrics(self) -> Mapping[str, Any]:
        return {}


def public_info(info: Mapping[str, Any]) -> dict[str, Any]:
    """The part of a step's ``info`` a controller may see (no ground truth)."""
    return {k: v for k, v in info.items() if k != "ground_truth"}
