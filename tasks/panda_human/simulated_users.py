"""Simulated users of the Panda-human tasks: hidden preference costs over the task metrics.

They replace the paper's volunteers (papers/002 Sec. 4.3: "each user might have
his/her own intrinsic (and maybe unknown even to herself/himself) cost
function (minimize the effort, fast and reactive collaboration, slow, robust,
and stable collaboration, etc.)"). A :class:`SimulatedUser` has

* a human (stiffness, speed, reaction delay, tremor, ...) drawn from the task's
  population (:func:`interaction_bench.tasks.panda_human.population.sample_humans`):
  the task options of every rollout it judges;
* a hidden cost, a weighted sum of normalized metrics of ``metrics.json``::

      cost = sum_k w_k * metric_k / scale_k

  over the human effort (RMS and peak force), the smoothness (RMS jerk), the
  intention lag and the wall violation (guidance task) or the insertion time
  and failure to seat (assembly task). Each user blends two archetypes with a
  weight ``reactivity`` in [0, 1]: the *reactive* user (an expert: low effort
  and low lag matter most) and the *stable* user (a novice: smooth, no
  oscillation, no wall violation, and will push harder for it), plus a
  per-user random jitter of every weight;
* a probability of an inconsistent answer (the answer flipped; a tie stays a
  tie), drawn per query from the user's own seeded stream, and an
  indifference threshold: costs closer than ``tie_tolerance`` (relative) are "as
  good as" (pi = 0, Eq. (46)).

``sample_users(seed, n)`` is reproducible from the seed. The archetype weights
and scales are this project's choices (the paper gives none): the scales are
typical magnitudes of each metric for the guidance task at the paper's
parameters, so each term is of order one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: typical magnitudes (normalization) of the metrics
METRIC_SCALES: dict[str, float] = {
    "human_effort_rms_N": 10.0,
    "human_effort_max_N": 30.0,
    "ee_jerk_rms_m_s3": 30.0,
    "intention_lag_s": 0.1,
    "wall_violation_m": 0.005,
    "insertion_time_s": 5.0,
    "not_seated": 1.0,
}

#: archetype weights: an expert who wants a reactive, effortless robot ...
REACTIVE_WEIGHTS: dict[str, float] = {
    "human_effort_rms_N": 1.0,
    "human_effort_max_N": 0.3,
    "ee_jerk_rms_m_s3": 0.1,
    "intention_lag_s": 1.0,
    "wall_violation_m": 0.1,
    "insertion_time_s": 1.0,
    "not_seated": 5.0,
}
#: ... and a novice who wants a slow, smooth and stable one
STABLE_WEIGHTS: dict[str, float] = {
    "human_effort_rms_N": 0.1,
    "human_effort_max_N": 0.1,
    "ee_jerk_rms_m_s3": 1.0,
    "intention_lag_s": 0.05,
    "wall_violation_m": 1.0,
    "insertion_time_s": 0.2,
    "not_seated": 5.0,
}


def _metric(metrics: Mapping[str, Any], name: str) -> float | None:
    if name == "not_seated":
        seated = metrics.get("seated")
        return None if seated is None else (0.0 if seated else 1.0)
    value = metrics.get(name)
    if value is None or isinstance(value, (dict, list, str, bool)):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


@dataclass
class SimulatedUser:
    """A hidden cost over the task metrics, a human, and inconsistent answers."""

    name: str
    task_options: dict[str, Any]
    weights: dict[str, float]
    reactivity: float
    inconsistency_probability: float = 0.0
    tie_tolerance: float = 0.0
    seed: int = 0
    _rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not 0.0 <= self.inconsistency_probability <= 0.5:
            raise ValueError("inconsistency_probability must be in [0, 0.5]")
        if not (math.isfinite(self.tie_tolerance) and self.tie_tolerance >= 0.0):
            raise ValueError("tie_tolerance must be finite and >= 0")
        if any(not (math.isfinite(w) and w >= 0) for w in self.weights.values()):
            raise ValueError("weights must be finite and >= 0")
        self._rng = np.random.default_rng(self.seed)

    def cost(self, metrics: Mapping[str, Any]) -> float:
        """The hidden cost of one rollout's metrics (lower is better; inf for a failed run)."""
        if metrics.get("failure"):
            return math.inf
        total = 0.0
        for name, weight in self.weights.items():
            value = _metric(metrics, name)
            if value is not None and weight > 0.0:
                total += weight * value / METRIC_SCALES[name]
        return total

    def true_preference(self, metrics_a: Mapping[str, Any], metrics_b: Mapping[str, Any]) -> int:
        """pi(a, b) of (46) from the hidden cost, without inconsistency."""
        cost_a, cost_b = self.cost(metrics_a), self.cost(metrics_b)
        if cost_a == cost_b or abs(cost_a - cost_b) <= self.tie_tolerance * max(abs(cost_a), abs(cost_b)):
            return 0
        return -1 if cost_a < cost_b else 1

    def prefer(self, metrics_a: Mapping[str, Any], metrics_b: Mapping[str, Any], query_index: int = 0) -> int:
        """The user's answer: the true preference, flipped with ``inconsistency_probability``."""
        answer = self.true_preference(metrics_a, metrics_b)
        if answer != 0 and self._rng.uniform() < self.inconsistency_probability:
            return -answer
        return answer

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "reactivity": self.reactivity,
            "weights": dict(self.weights),
            "inconsistency_probability": self.inconsistency_probability,
            "tie_tolerance": self.tie_tolerance,
            "task_options": {k: list(v) if isinstance(v, tuple) else v for k, v in self.task_options.items()},
            "seed": self.seed,
        }


def blended_weights(reactivity: float, jitter: np.ndarray | None = None) -> dict[str, float]:
    """Weights ``reactivity * REACTIVE + (1 - reactivity) * STABLE``, times a per-weight jitter."""
    out = {}
    for k, name in enumerate(METRIC_SCALES):
        weight = reactivity * REACTIVE_WEIGHTS[name] + (1.0 - reactivity) * STABLE_WEIGHTS[name]
        out[name] = weight * (1.0 if jitter is None else float(jitter[k]))
    return out


def sample_users(seed: int, n: int, inconsistency_probability: float = 0.1, tie_tolerance: float = 0.01,
                 human_options: list[dict[str, Any]] | None = None, task: str | None = None) -> list[SimulatedUser]:
    """``n`` simulated users, reproducible from ``seed``.

    Reactivity is spread over [0, 1] (user k near k/(n-1), jittered), so a
    population has reactive and stable users; weights get a log-uniform jitter
    in [0.7, 1.4]; humans come from the task population (same seed) unless
    ``human_options`` is given, with the traits ``task`` accepts
    (:func:`~interaction_bench.tasks.panda_human.population.sample_humans`: None = the
    traits both tasks accept; the gear task adds aiming and visual correction). The
    users (names, weights, answer streams, people) do not depend on ``task``.
    """
    if human_options is None:
        from interaction_bench.tasks.panda_human.population import sample_humans

        human_options = sample_humans(seed, n, task=task)
    if len(human_options) < n:
        raise ValueError(f"need {n} humans, got {len(human_options)}")
    rng = np.random.default_rng([seed, 10])
    users = []
    for k in range(n):
        centre = k / (n - 1) if n > 1 else 0.5
        reactivity = float(np.clip(centre + rng.uniform(-0.1, 0.1), 0.0, 1.0))
        jitter = np.exp(rng.uniform(math.log(0.7), math.log(1.4), len(METRIC_SCALES)))
        users.append(SimulatedUser(
            name=f"user{k:02d}",
            task_options=dict(human_options[k]),
            weights=blended_weights(reactivity, jitter),
            reactivity=reactivity,
            inconsistency_probability=inconsistency_probability,
            tie_tolerance=tie_tolerance,
            seed=int(rng.integers(2**31)),
        ))
    return users
