"""A seeded population of simulated humans for evaluation.

``sample_humans(seed, n, task)`` returns ``n`` people as dicts of task options,
reproducible from ``seed`` (NumPy's PCG64 through ``numpy.random.default_rng``),
each valid for the task asked for (``gymnasium.make(task, **human)`` or
``env.reset(options=human)``):

* ``task=None``: the traits both Panda–human tasks accept (valid for either);
* ``task="interaction_bench/PandaHumanGuidance-v0"``: the same;
* ``task="interaction_bench/PandaGearAssembly-v0"``: the same people with the
  gear-task traits added (aiming, visual correction), which the guidance task
  does not accept.

Every trait is always drawn, so a person is the same whichever task is asked
for. To use one person in the other task, :func:`human_options` keeps exactly
the traits that task accepts (and rejects keys that are no trait at all).
Draws, independent and uniform:

* ``human_stiffness_scale`` per axis in [0.5, 1.5]: the paper's uncertainty
  ``U_Kh = +-0.5 K_h`` (Sec. 4.4.3) around ``K_h = diag(1002, 250, 320) N/m``;
* ``human_speed_scale`` in [0.7, 1.4] (move durations divide by it);
* ``reaction_delay_s`` in [0.15, 0.35] s (simple visual reaction times);
* ``dwell_s`` in [0.2, 0.8] s (pause at each target);
* ``tremor_rms_m`` in [0.05, 0.4] mm (physiological tremor, 8–12 Hz band);
* ``stopping_stiffness_factor`` in [1.0, 2.0] (stiffer arm when stopping);
* ``aiming_error_std_m`` in [0.5, 2.0] mm and ``correction_time_constant_s``
  in [0.3, 1.0] s (gear task: lateral aiming and visual correction).

The ranges other than the stiffness are this project's choices (documented
in docs/panda_human.md). The per-episode noise (tremor, aiming error) is
seeded by the episode seed, not here.
"""

from __future__ import annotations

from typing import Any

import numpy as np

RANGES: dict[str, tuple[float, float]] = {
    "human_speed_scale": (0.7, 1.4),
    "reaction_delay_s": (0.15, 0.35),
    "dwell_s": (0.2, 0.8),
    "tremor_rms_m": (0.5e-4, 4.0e-4),
    "stopping_stiffness_factor": (1.0, 2.0),
    "aiming_error_std_m": (0.5e-3, 2.0e-3),
    "correction_time_constant_s": (0.3, 1.0),
}
#: traits that exist only in the gear task
GEAR_TRAITS = ("aiming_error_std_m", "correction_time_constant_s")
GUIDANCE = "interaction_bench/PandaHumanGuidance-v0"
GEAR = "interaction_bench/PandaGearAssembly-v0"
TASKS = (GUIDANCE, GEAR)
#: every trait a person may carry
TRAITS = ("human_stiffness_scale", *RANGES)
#: the traits each task accepts (None: both)
TASK_TRAITS: dict[str | None, tuple[str, ...]] = {
    None: tuple(t for t in TRAITS if t not in GEAR_TRAITS),
    GUIDANCE: tuple(t for t in TRAITS if t not in GEAR_TRAITS),
    GEAR: TRAITS,
}
#: per-axis relative stiffness range (the paper's U_Kh = +-50 %)
STIFFNESS_SCALE_RANGE = (0.5, 1.5)


def _task_key(task: str | None) -> str | None:
    if task is None:
        return None
    full = task if task.startswith("interaction_bench/") else f"interaction_bench/{task}"
    if full not in TASKS:
        raise ValueError(f"task must be one of {TASKS} or None, got {task!r}")
    return full


def sample_humans(seed: int, n: int, task: str | None = None) -> list[dict[str, Any]]:
    """``n`` simulated humans (task-option dicts), reproducible from ``seed``, valid for ``task``.

    ``task``: None (the traits both tasks accept), the guidance task id (the same)
    or the gear task id (plus the gear-task traits). The people do not depend on ``task``.
    """
    if isinstance(n, bool) or int(n) != n or n < 0:
        raise ValueError(f"n must be a non-negative integer, got {n!r}")
    accepted = TASK_TRAITS[_task_key(task)]
    rng = np.random.default_rng(seed)
    humans = []
    for _ in range(int(n)):
        human: dict[str, Any] = {
            "human_stiffness_scale": tuple(float(v) for v in rng.uniform(*STIFFNESS_SCALE_RANGE, size=3)),
        }
        for name, (low, high) in RANGES.items():
            value = float(rng.uniform(low, high))  # drawn for every task: the same people either way
            if name in accepted:
                human[name] = value
        humans.append(human)
    return humans


def human_options(human: dict[str, Any], task: str | None) -> dict[str, Any]:
    """The traits of ``human`` (a dict from :func:`sample_humans`) that ``task`` accepts.

    A gear-task person used in the guidance task loses its aiming and correction
    traits; a key that is no trait of this population raises ``ValueError``
    (a typo is never silently dropped).
    """
    unknown = sorted(set(human) - set(TRAITS))
    if unknown:
        raise ValueError(f"not traits of the Panda-human population: {unknown}; traits: {list(TRAITS)}")
    accepted = TASK_TRAITS[_task_key(task)]
    return {k: v for k, v in human.items() if k in accepted}
