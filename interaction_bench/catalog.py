"""The catalog of tasks and controllers: one table each, entry points as strings.

The core never imports a task or a controller module until it is used, and
tasks and controllers never import each other: a controller is told which
task it serves only through the task's published ``task_info``.

Adding a task: append a :class:`TaskSpec`; adding a controller: append a
:class:`ControllerSpec` naming the task ids it supports.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium

NAMESPACE = "interaction_bench"


@dataclass(frozen=True)
class TaskSpec:
    name: str  # e.g. "SpacecraftSampling-v0"
    entry_point: str  # "module:Class"
    summary: str
    paper: str
    #: ``spec.max_episode_steps`` (Gymnasium's TimeLimit), in control steps: at least the length
    #: of every built-in scenario and preset, which end by themselves first (truncated by the
    #: task). Options that lengthen an episode beyond it need
    #: ``gymnasium.make(id, max_episode_steps=N)`` (or ``-1``: the task's own limits only);
    #: ``rollout`` warns when the wrapper, not the task, ended an episode.
    max_episode_steps: int | None = None

    @property
    def id(self) -> str:
        return f"{NAMESPACE}/{self.name}"


@dataclass(frozen=True)
class ControllerSpec:
    name: str  # CLI name, unique per task
    entry_point: str
    tasks: tuple[str, ...]  # task names (without namespace) it supports
    summary: str
    default_options: dict[str, Any] = field(default_factory=dict)


TASKS: tuple[TaskSpec, ...] = (
    TaskSpec(
        name="SpacecraftSampling-v0",
        entry_point="interaction_bench.tasks.spacecraft_sampling.env:SpacecraftSamplingEnv",
        summary="Two-link sampling arm on a 420 kg spacecraft regulating 25 N contact force "
        "on an unknown Kelvin-Voigt / Hunt-Crossley surface (2 kHz torque control).",
        paper="papers/000 (Mohseni, Bernstein, Quadrelli, JGCD 2023)",
        max_episode_steps=60_000,  # the default 30 s max_time at 2 kHz
    ),
    TaskSpec(
        name="AerialPushSlide-v0",
        entry_point="interaction_bench.tasks.aerial_push_slide.env:AerialPushSlideEnv",
        summary="Fully actuated tilt-rotor hexacopter with a force-torque sensor at its "
        "end effector pushing on a wall and sliding along it (100 Hz control).",
        paper="papers/001 (Peric, Brunner, Bodie, Tognon, Siegwart)",
        max_episode_steps=2_000,  # 20 s at 100 Hz: every built-in scenario and preset (longest: fig4_5N under lab, 19.3 s)
    ),
    TaskSpec(
        name="PandaHumanGuidance-v0",
        entry_point="interaction_bench.tasks.panda_human.env:PandaHumanGuidanceEnv",
        summary="Torque-controlled Franka Panda guided along z by a spring-modelled human hand "
        "between virtual walls at 0.3 m and 0.7 m: 2 slow + 2 fast up-and-down motions (1 kHz).",
        paper="papers/002 (Roveda, Mantovani, Maccarini, Braghin, Piga, CEP 2023), Sec. 4",
        max_episode_steps=60_000,  # the default 60 s max_episode_duration_s at 1 kHz
    ),
    TaskSpec(
        name="PandaGearAssembly-v0",
        entry_point="interaction_bench.tasks.panda_human.env:PandaGearAssemblyEnv",
        summary="The human guides a gear held by the Panda onto a shaft (clearance fit, real "
        "contact, 3 translational DoFs); success when seated (1 kHz).",
        paper="papers/002 (Roveda, Mantovani, Maccarini, Braghin, Piga, CEP 2023), Sec. 5",
        max_episode_steps=60_000,  # the default 60 s max_episode_duration_s at 1 kHz
    ),
)

CONTROLLERS: tuple[ControllerSpec, ...] = (
    ControllerSpec(
        name="joint_pd",
        entry_point="interaction_bench.controllers.spacecraft.joint_hold:JointHoldController",
        tasks=("SpacecraftSampling-v0",),
        summary="Baseline: joint PD that holds the arm at its initial configuration "
        "(no force control).",
    ),
    ControllerSpec(
        name="robust",
        entry_point="interaction_bench.controllers.spacecraft.robust:RobustController",
        tasks=("SpacecraftSampling-v0",),
        summary="Feedback linearization (30)-(31) + robust LMI gain (39)-(41).",
    ),
    ControllerSpec(
        name="pcac",
        entry_point="interaction_bench.controllers.spacecraft.pcac.controller:PcacController",
        tasks=("SpacecraftSampling-v0",),
        summary="Feedback linearization + robust gain + PCAC augmentation "
        "(RLS with F-test forgetting, BOCF, QP MPC; Algorithms 1-2).",
    ),
    ControllerSpec(
        name="pd_pose",
        entry_point="interaction_bench.controllers.aerial.pd_pose:PdPoseController",
        tasks=("AerialPushSlide-v0",),
        summary="Baseline: PD pose controller with gravity feedforward through the "
        "wrench interface (no force control).",
    ),
    ControllerSpec(
        name="impedance_pi",
        entry_point="interaction_bench.controllers.aerial.impedance_pi:ImpedancePiController",
        tasks=("AerialPushSlide-v0",),
        summary="The paper's comparison controller: axis-selective impedance with a PI loop "
        "on the measured end-effector force along the surface normal (Bodie et al.).",
    ),
    ControllerSpec(
        name="admittance",
        entry_point="interaction_bench.controllers.panda.admittance:AdmittanceController",
        tasks=("PandaHumanGuidance-v0", "PandaGearAssembly-v0"),
        summary="Baseline: Cartesian impedance whose setpoint follows the measured handle "
        "force (an admittance: virtual mass-damper), walls as a setpoint constraint.",
    ),
    ControllerSpec(
        name="nmpc",
        entry_point="interaction_bench.controllers.aerial.nmpc.controller:NmpcController",
        tasks=("AerialPushSlide-v0",),
        summary="Direct force and pose NMPC with free-flight / static / dynamic force-control "
        "modes and an EKF disturbance observer (papers/001 Sec. III; RTI + HPIPM).",
    ),
    ControllerSpec(
        name="pvfc_lqr",
        entry_point="interaction_bench.controllers.panda.pvfc_lqr:PvfcLqrController",
        tasks=("PandaHumanGuidance-v0", "PandaGearAssembly-v0"),
        summary="PVFC inner loop + Cartesian impedance + robust LQR setpoint deformation "
        "(papers/002 Sec. 2); gains tunable by GLISp (`interaction-bench tune`).",
    ),
)


def _load(entry_point: str):
    module_name, _, attr = entry_point.partition(":")
    return getattr(importlib.import_module(module_name), attr)


def task_spec(task_id: str) -> TaskSpec:
    name = task_id.removeprefix(f"{NAMESPACE}/")
    for spec in TASKS:
        if spec.name == name:
            return spec
    known = ", ".join(s.id for s in TASKS)
    raise ValueError(f"unknown task {task_id!r}; known tasks: {known}")


def controllers_for(task_id: str) -> list[ControllerSpec]:
    name = task_spec(task_id).name
    return [c for c in CONTROLLERS if name in c.tasks]


def controller_spec(task_id: str, controller_name: str) -> ControllerSpec:
    """A catalogued controller, or a controller given by entry point (``package.module:Class``)."""
    if ":" in controller_name:
        try:
            _load(controller_name)
        except (ImportError, AttributeError, ValueError) as error:
            raise ValueError(f"cannot load controller {controller_name!r}: {error}") from None
        return ControllerSpec(
            name=controller_name,
            entry_point=controller_name,
            tasks=(task_spec(task_id).name,),
            summary="controller given by entry point",
        )
    for spec in controllers_for(task_id):
        if spec.name == controller_name:
            return spec
    known = ", ".join(c.name for c in controllers_for(task_id))
    raise ValueError(
        f"unknown controller {controller_name!r} for {task_id}; known controllers: {known}"
    )


def controller_class(task_id: str, controller_name: str):
    return _load(controller_spec(task_id, controller_name).entry_point)


def task_options_class(task_id: str):
    """The task's options class (declared options; see :mod:`interaction_bench.options`)."""
    return _load(task_spec(task_id).entry_point).options_class


def validate_task_options(task_id: str, options: Mapping[str, Any] | None):
    """Check task options without building the env; return them resolved (presets applied).

    Raises ValueError naming the first bad option (unknown name, type, non-finite,
    out of range, cross-field rule).
    """
    return task_options_class(task_id)().updated(dict(options or {})).resolved()


def validate_controller_options(task_id: str, controller_name: str, options: Mapping[str, Any] | None) -> dict[str, Any]:
    """Check controller options without building the controller; return the keyword arguments.

    A controller class with an ``options_class`` (declared options) is checked
    field by field (type, finiteness, range, cross-field rules); one without is
    checked for unknown names against its constructor's signature.
    """
    spec = controller_spec(task_id, controller_name)
    cls = _load(spec.entry_point)
    merged = {**spec.default_options, **dict(options or {})}
    options_class = getattr(cls, "options_class", None)
    if options_class is not None:
        try:
            return options_class().updated(merged).as_kwargs()
        except ValueError as error:
            raise ValueError(f"controller {controller_name!r}: {error}") from None
    parameters = inspect.signature(cls).parameters
    if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values()):
        unknown = sorted(set(merged) - set(parameters))
        if unknown:
            known = [name for name in parameters if name != "self"]
            raise ValueError(
                f"unknown option(s) {unknown} for controller {controller_name!r}; known options: {known}"
            )
    return merged


def make_controller(task_id: str, controller_name: str, **options: Any):
    """Instantiate a registered controller; its options are validated first (ValueError)."""
    kwargs = validate_controller_options(task_id, controller_name, options)
    return controller_class(task_id, controller_name)(**kwargs)


def register_tasks() -> None:
    """Register every task in :data:`TASKS` with Gymnasium (idempotent)."""
    for spec in TASKS:
        if spec.id in gymnasium.registry:
            continue
        gymnasium.register(
            id=spec.id,
            entry_point=spec.entry_point,
            max_episode_steps=spec.max_episode_steps,
            disable_env_checker=False,
        )
