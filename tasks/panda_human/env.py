"""``PandaHumanGuidance-v0`` and ``PandaGearAssembly-v0``: a torque-controlled Panda guided by a spring-modelled human.

papers/002 (Roveda et al., CEP 2023), Sec. 2.3, 4 and 5. A Franka Panda
(Craig DH kinematics, Gaz et al. 2019 inertials, :mod:`parameters`) with a
force–torque sensor and a handle at its flange; a simulated human
(:mod:`human`) pulls the handle with the spring force of Eq. (22),
``F_h = K_h (x_h0 - x)``, towards an intention ``x_h0(t)`` that moves
between targets (:mod:`scenario`).

Control interface (the real robot's libfranka torque interface, Sec. 4.4)
-------------------------------------------------------------------------
One ``env.step`` = one 1 ms control period. The action is the 7 joint
torques [N m] *on top of* the low-level layer, limited to +-87 (joints 1–4)
and +-12 N m (joints 5–7) (values beyond are clipped and counted). The
low-level layer, like the robot's (the paper's ``mu_dyn``, Sec. 2.1), adds:

* **gravity compensation**: MuJoCo's body ``gravcomp`` — a passive joint
  force ``-sum_b J_b^T m_b g`` evaluated at every physics step from the
  current configuration, not through the motors (libfranka's command also
  excludes gravity). Why not an explicit torque: the same exact g(q) with no
  lag and no Python cost; a payload the robot's model does not know exactly
  is expressed by that body's gravcomp factor ``nominal / true mass`` (the
  gear's realism draw ``gear_mass_offset``/``_spread``), so the
  compensation is the nominal one.
* **joint friction and its compensation**: the plant has Gaz et al.'s
  identified friction ``tau_f(qdot)`` times ``1 + d_j`` per joint (realism
  ``joint_friction_offset``/``_spread``, 0 by default); the layer
  compensates the nominal ``tau_f`` at the same joint velocity
  (``friction_compensation``). Only their difference is applied (as
  ``qfrc_applied``), so with the defaults (true = nominal, compensated) the
  two cancel exactly and nothing is computed.
* **virtual walls** (guidance task, Sec. 4.1): a unilateral stiff
  spring–damper along z at the handle,
  ``F_z = -k (z - z_upper) - d zdot`` above the upper wall (and the mirror
  image below the lower one), only ever pushing back into the allowed band,
  rendered by the motors as ``J_p^T F`` (``qfrc_applied``, beyond the
  action's torque limits): the FT sensor does not see it, the human feels
  it through the handle. Not a MuJoCo collision.

Physics per control period, ``n = control period / physics step`` times:
(1) the human's intention, the spring force (applied with ``xfrc_applied``
on the handle at the grasp point) and the wall/friction torques are
computed from the *current* kinematics; (2) ``mj_step2`` (dynamics, the FT
sensor, integration); (3) ``mj_step1`` (kinematics of the new state). The
observation's pose and twist are therefore those of the returned state; the
FT reading is the sample taken in the last physics step (under the force
that acted over it).

Two implementations of that step, bit-identical (``tests/test_panda_speed.py``):
the readable Python reference (:meth:`PandaHumanEnv._step_python`:
:meth:`~PandaHumanEnv._apply_task_forces`, :class:`human.HumanIntention`,
``_observe``, ``_ground_truth``), and :mod:`step_kernel`, the same
operations compiled with numba in one call per control period (MuJoCo's C
functions by address), used whenever numba is available
(``INTERACTION_BENCH_NO_NUMBA=1`` or ``env.unwrapped.use_compiled(False)``
selects the reference).

Observations (Dict, world = robot base frame unless noted)
----------------------------------------------------------
``joint_position_rad`` (7), ``joint_velocity_rad_s`` (7),
``end_effector_position_m`` (3, the handle's grasp point, site ``handle``),
``end_effector_quaternion`` (4, w x y z, the flange/handle frame in the world),
``end_effector_velocity_m_s`` (3), ``end_effector_angular_velocity_rad_s`` (3),
``interaction_force_N`` (3): the force applied to the handle from outside,
as the FT sensor measures it: ``-R_s f_s`` (the sensor reports what it
exerts on the handle, in its frame) minus the static weight of the nominal
tool beyond the sensor (tared); it still contains the tool's inertial force
``m a`` (0.35 kg handle, + the gear). In the gear task the gear hangs below
the handle, so contact forces on the gear add to the human's — like the
Panda's own external-wrench estimate the paper uses.
``interaction_torque_N_m`` (3): the torque of the same wrench about the
grasp point (tared).
``virtual_wall_active`` (1): 1 while a wall pushes; ``virtual_wall_force_N``
(3): the force the wall renders at the handle.

Ground truth (``info["ground_truth"]``, metrics only): the intention
``human_intention_m`` (tremor included) and its velocity, the true
stiffness ``human_stiffness_N_per_m``, the applied ``human_force_N``, the
handle's true ``handle_position_m`` / ``handle_velocity_m_s``, the wall
penetration, and in the gear task the gear's state and the contact force on
it in the last physics step.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium
import mujoco
import numpy as np

from interaction_bench.mujoco_env import MujocoTaskEnv, check_action, load_model, model_path
from interaction_bench.options import require
from interaction_bench.tasks.panda_human import metrics, scenario, step_kernel
from interaction_bench.tasks.panda_human.options import (
    PandaGearAssemblyOptions,
    PandaHumanGuidanceOptions,
)
from interaction_bench.tasks.panda_human import parameters as P
from interaction_bench.tasks.panda_human.human import HumanIntention, tremor_signal
from interaction_bench.tasks.panda_human.step_kernel import END_OF_EPISODE, INVALID_ACTION, OUT_SIZE, TERMINATED
from interaction_bench.tasks.panda_human.model_builder import (
    MODEL_FILE_GEAR,
    MODEL_FILE_GUIDANCE,
    NOMINAL_FILE,
    NOMINAL_GEAR_FILE,
    bore_segment_layout,
)

JOINT_NAMES = tuple(f"joint{i}" for i in range(1, P.NUMBER_OF_JOINTS + 1))
#: end-effector orientation of both tasks: flange z pointing down, flange x along world x
HANDLE_ROTATION = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
#: nullspace reference for the start configuration (Franka's "ready" pose)
READY_POSE_RAD = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)
_BAD_STATE_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC)
#: visual scale of the force arrow [m per N]
FORCE_ARROW_M_PER_N = 0.008
#: the human's hand, spring and force arrow are drawn this far towards the person (world +x)
#: from the grasp point, so they do not hide inside the tool
HUMAN_DRAW_OFFSET_M = np.array([0.075, 0.0, 0.0])


#: where step_kernel's output buffer holds the ground truth's scalars (|F_h|, move index, moving, task)
_TRUTH_SCALARS = step_kernel.TRUTH_SCALARS
_GEAR_CONTACT_FORCE = step_kernel.GEAR_CONTACT_FORCE


def _observation_views(buffer: np.ndarray) -> dict[str, np.ndarray]:
    """The observation dict as views of ``buffer`` (layout of ``PandaHumanEnv._obs_slices``; literal slices: fast)."""
    return {
        "joint_position_rad": buffer[0:7],
        "joint_velocity_rad_s": buffer[7:14],
        "end_effector_position_m": buffer[14:17],
        "end_effector_quaternion": buffer[17:21],
        "end_effector_velocity_m_s": buffer[21:24],
        "end_effector_angular_velocity_rad_s": buffer[24:27],
        "interaction_force_N": buffer[27:30],
        "interaction_torque_N_m": buffer[30:33],
        "virtual_wall_active": buffer[33:34],
        "virtual_wall_force_N": buffer[34:37],
    }


def solve_start_posture(
    model: mujoco.MjModel,
    site: str,
    position_m,
    rotation=HANDLE_ROTATION,
    seed_rad=READY_POSE_RAD,
    iterations: int = 200,
) -> np.ndarray:
    """Joint angles putting ``site`` at ``position_m`` with ``rotation`` (damped least squares).

    Deterministic; the redundancy is resolved towards ``seed_rad`` (a
    nullspace pull). Raises ValueError if the pose is not reached within
    1e-9 m / 1e-9 rad or violates the joint limits.
    """
    data = mujoco.MjData(model)
    site_id = model.site(site).id
    q = np.array(seed_rad, dtype=float)
    seed = q.copy()
    target = np.asarray(position_m, dtype=float)
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    error = np.inf
    for iteration in range(iterations):
        data.qpos[:7] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        position_error = target - data.site_xpos[site_id]
        current = data.site_xmat[site_id].reshape(3, 3)
        skew = rotation @ current.T
        rotation_error = 0.5 * np.array([skew[2, 1] - skew[1, 2], skew[0, 2] - skew[2, 0], skew[1, 0] - skew[0, 1]])
        error_vector = np.concatenate([position_error, rotation_error])
        error = float(np.max(np.abs(error_vector)))
        if error < 1e-10:
            break
        mujoco.mj_jacSite(model, data, jacp, jacr, site_id)
        jacobian = np.vstack([jacp[:, :7], jacr[:, :7]])
        # damped steps with a pull towards the seed posture first, then plain Gauss-Newton to converge
        polishing = iteration >= iterations // 2
        damping = 1e-12 if polishing else 1e-6
        pinv = jacobian.T @ np.linalg.inv(jacobian @ jacobian.T + damping * np.eye(6))
        q = q + pinv @ error_vector
        if not polishing:
            q = q + (np.eye(7) - pinv @ jacobian) @ (0.2 * (seed - q))
    low = np.array(P.JOINT_POSITION_MIN_RAD)
    high = np.array(P.JOINT_POSITION_MAX_RAD)
    if error > 1e-9 or np.any(q < low) or np.any(q > high):
        raise ValueError(f"start pose {tuple(position_m)} is not reachable (residual {error:.2e})")
    return q


class PandaHumanEnv(MujocoTaskEnv):
    """Shared machinery of the two Panda–human tasks (see module docstring)."""

    default_camera = "overview"
    nominal_file: str = NOMINAL_FILE
    task_name: str = ""

    video_overlay = {"series": "info.ground_truth.human_force_norm_N", "label": "|F_h| [N]"}

    # ---------------------------------------------------------------- setup
    @property
    def control_period_s(self) -> float:
        return P.CONTROL_PERIOD_S

    def _build_model(self) -> mujoco.MjModel:
        model = load_model(self.model_file)
        model.opt.timestep = self.config.physics_timestep_s
        return model

    def _setup(self) -> None:
        m = self.model
        self._joint_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in JOINT_NAMES])
        assert np.array_equal(self._joint_qpos, np.arange(7)), "the arm's joints must come first"
        self._handle_site = m.site("handle").id
        self._sensor_site = m.site("ft_sensor").id
        self._handle_body = m.body("handle").id
        self._force_adr = int(m.sensor_adr[m.sensor("ft_force").id])
        self._torque_adr = int(m.sensor_adr[m.sensor("ft_torque").id])
        self._torque_limit = np.array(P.JOINT_TORQUE_MAX_N_M)
        self.action_space = gymnasium.spaces.Box(-self._torque_limit, self._torque_limit, dtype=np.float64)
        box = lambda n: gymnasium.spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)  # noqa: E731
        self.observation_space = gymnasium.spaces.Dict(
            {
                "joint_position_rad": box(7),
                "joint_velocity_rad_s": box(7),
                "end_effector_position_m": box(3),
                "end_effector_quaternion": box(4),
                "end_effector_velocity_m_s": box(3),
                "end_effector_angular_velocity_rad_s": box(3),
                "interaction_force_N": box(3),
                "interaction_torque_N_m": box(3),
                "virtual_wall_active": gymnasium.spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float64),
                "virtual_wall_force_N": box(3),
            }
        )
        # observation layout: the sensors' block (same order), then the wall state
        layout = (
            ("joint_position_rad", 7),
            ("joint_velocity_rad_s", 7),
            ("end_effector_position_m", 3),
            ("end_effector_quaternion", 4),
            ("end_effector_velocity_m_s", 3),
            ("end_effector_angular_velocity_rad_s", 3),
            ("interaction_force_N", 3),
            ("interaction_torque_N_m", 3),
            ("virtual_wall_active", 1),
            ("virtual_wall_force_N", 3),
        )
        self._obs_slices = []
        offset = 0
        for key, size in layout:
            self._obs_slices.append((key, slice(offset, offset + size)))
            offset += size
        self._obs_size = offset
        # _observation_views uses literal slices of this layout (fast), step_kernel writes it: keep them in step
        assert [part.start for _, part in self._obs_slices] == [0, 7, 14, 17, 21, 24, 27, 30, 33, 34]
        assert self._obs_size == step_kernel.OBS_SIZE and step_kernel.TRUTH == 37 and step_kernel.OUT_SIZE == _TRUTH_SCALARS + 10
        self._sensor_size = int(m.nsensordata)
        self._wrench_offset = self._force_adr
        assert self._force_adr == 27 and self._torque_adr == 30 and self._sensor_size == 33, "sensor block layout"
        self._torque_limit_list = [float(v) for v in P.JOINT_TORQUE_MAX_N_M]
        self._warning_numbers = self.data.warning.number  # live view of every warning counter
        # views into MjData's buffers (fixed for the data's lifetime): each binding access costs ~0.3 us
        d = self.data
        self._handle_xpos = d.site_xpos[self._handle_site]
        self._sensor_xpos = d.site_xpos[self._sensor_site]
        self._sensor_xmat = d.site_xmat[self._sensor_site]
        self._handle_xfrc = d.xfrc_applied[self._handle_body, :3]
        self._arm_qfrc = d.qfrc_applied[:7]
        self._arm_qvel = d.qvel[:7]
        self._ctrl = d.ctrl
        self._sensordata = d.sensordata
        self._xipos = d.xipos
        self._arm_bodies = [m.body(f"link{i}").id for i in range(1, 8)] + [m.body("ft_sensor").id, self._handle_body]
        self._tool_bodies = [self._handle_body]  # bodies beyond the sensor (tared)
        self._hand_mocap = int(m.body_mocapid[m.body("human_hand").id])
        self._spring_mocap = int(m.body_mocapid[m.body("human_spring").id])
        self._arrow_mocap = int(m.body_mocapid[m.body("force_arrow").id])
        self._spring_geom = m.geom("human_spring").id
        self._arrow_geom = m.geom("force_arrow").id
        self._nominal_body_mass = m.body_mass.copy()
        self._nominal_body_inertia = m.body_inertia.copy()
        self._velocity6 = np.zeros(6)
        self._quat = np.zeros(4)
        self._jacp = np.zeros((3, m.nv))
        self._posture_cache: dict[tuple, np.ndarray] = {}
        self._nominal_mjcf = model_path(self.nominal_file).read_text()
        self._setup_task()
        # the compiled step (step_kernel) when numba and libmujoco are there, else the Python step
        step_kernel.report_backend()
        self._kernel = step_kernel.StepKernel(self) if step_kernel.AVAILABLE else None

    def use_compiled(self, enabled: bool) -> None:
        """Run :mod:`step_kernel` (True, the default where available) or the Python step (False).

        Both give the same trajectories (``tests/test_panda_speed.py``); the
        switch may happen mid-episode (the state is copied across).
        """
        if not enabled:
            if self._kernel is not None:
                self._kernel.pull()
            self._kernel = None
            return
        if not step_kernel.AVAILABLE:
            raise RuntimeError("the compiled Panda step needs numba and libmujoco (INTERACTION_BENCH_NO_NUMBA unset)")
        if self._kernel is None:
            self._kernel = step_kernel.StepKernel(self)
            if self._needs_reset is None:  # mid-episode: take over the current state
                self._kernel.push()

    def _sync_python_state(self) -> None:
        """After compiled steps, write the kernel's state back into the Python objects (before reading them)."""
        if self._kernel is not None:
            self._kernel.pull()

    def _setup_task(self) -> None:
        """Task-specific ids."""

    # ------------------------------------------------------- episode start
    def _start_handle_position(self, config) -> tuple[float, float, float]:
        raise NotImplementedError

    def _moves(self, config, aim_rng: np.random.Generator) -> list:
        raise NotImplementedError

    def _reset_task(self, config) -> None:
        require(
            config.physics_timestep_s == self.config.physics_timestep_s,
            "physics_timestep_s can only be set when the env is made, not in reset(options=...)",
        )
        m, d = self.model, self.data
        self._configure_plant(config)  # before setting the state: mj_setConst uses data as scratch
        start = self._start_handle_position(config)
        key = tuple(round(v, 12) for v in start)
        if key not in self._posture_cache:
            self._posture_cache[key] = solve_start_posture(m, "handle", start)
        d.qpos[:7] = self._posture_cache[key]
        d.qvel[:] = 0.0
        self._start_joint_position = d.qpos[:7].copy()
        self._dt = float(m.opt.timestep)
        self._substeps = self.n_substeps
        # the low-level layer
        gravcomp = 1.0 if config.gravity_compensation else 0.0
        for body in self._arm_bodies:
            m.body_gravcomp[body] = gravcomp
        self._configure_payload_gravcomp(config, gravcomp)
        # friction: plant = (1 + d) tau_f (realism draw d per joint), compensation = tau_f when on
        friction_true = self.realism.plant_value("joint_friction", np.ones(7))
        residual = np.asarray(friction_true, dtype=float) - (1.0 if config.friction_compensation else 0.0)
        self._friction_residual = residual if np.any(residual != 0.0) else None
        # the human: independent seeded streams for the tremor and the aiming error
        streams = np.random.SeedSequence(int(self.np_random.integers(0, 2**63))).spawn(2)
        tremor_rng, aim_rng = (np.random.default_rng(s) for s in streams)
        self._tremor = tremor_signal(tremor_rng, config.max_episode_duration_s + 1.0, self._dt, config.tremor_rms_m)
        self._tremor_last = self._tremor.shape[0] - 1
        self._tremor_chunk_index = -1
        self._tremor_chunk: list = []
        # K_h of this person (option) and this episode (realism draw around it)
        person = np.array(P.HUMAN_STIFFNESS_N_PER_M) * np.array(config.human_stiffness_scale)
        self._stiffness_base_list = tuple(
            float(v) for v in np.broadcast_to(self.realism.plant_value("human_stiffness", person), (3,))
        )
        self._stiffening_gain = config.stopping_stiffness_factor - 1.0
        self._human_damping_list = tuple(float(v) for v in config.human_damping_N_s_per_m)
        self._human_damped = any(v > 0 for v in self._human_damping_list)
        moves = self._moves(config, aim_rng)
        self._intention = HumanIntention(
            start, moves, config.initial_hold_s, config.reaction_delay_s, config.dwell_s, config.arrival_timeout_s
        )
        self._max_duration = config.max_episode_duration_s
        self._force = (0.0, 0.0, 0.0)
        self._goal = tuple(start)
        self._stiffness_now = self._stiffness_base_list
        self._wall_force = [0.0, 0.0, 0.0]
        self._wall_active = 0.0
        self._wall_penetration = 0.0
        self._qfrc_applied_on = False
        self._reset_task_state(config)
        # forces of the first physics step act in the reset observation's sensor sample too
        mujoco.mj_forward(m, d)
        self._after_physics_step()
        self._apply_task_forces()
        if self._kernel is not None:
            self._kernel.push()

    def _configure_plant(self, config) -> None:
        """Task-specific plant changes at reset (masses, geometry)."""

    def _configure_payload_gravcomp(self, config, gravcomp: float) -> None:
        """Gravity compensation factor of payload bodies (nominal / true mass)."""

    def _reset_task_state(self, config) -> None:
        """Task-specific episode state."""

    # ----------------------------------------------------------- the step
    def step(self, action):
        """One control period: :mod:`step_kernel` in one compiled call where available, else :meth:`_step_python`.

        The compiled step hands out views of one fresh buffer per step (never
        an array a previous step returned).
        """
        kernel = self._kernel
        if kernel is None:
            return self._step_python(action)
        array = np.asarray(action, dtype=np.float64)
        out = np.empty(OUT_SIZE)
        was_clipped = False
        status = INVALID_ACTION
        if array.shape == (7,) and not self.realism.actuation_active and self._friction_residual is None:
            # checks finiteness and the limits first (and does nothing if they fail)
            status = step_kernel.advance(array, self.data.time, out, *kernel.arguments)
        if status == INVALID_ACTION:
            status, was_clipped = self._advance_checked(action, out)
        self._failure = self._divergence()
        self.step_count += 1  # the Python objects are stale from here (StepKernel.pull)
        if self._failure is not None:
            kernel.pull()
            return self._step_result(was_clipped)
        observation = _observation_views(out)
        if self.realism.sensing_active:
            observation = self.realism.measure(observation)
        terminated = status & TERMINATED != 0
        truncated = status & END_OF_EPISODE != 0
        info = self._compiled_info(out, was_clipped)
        if terminated or truncated:
            kernel.pull()  # the metrics read the Python objects next
        return observation, 0.0, terminated, truncated, info

    def _advance_checked(self, action, out: np.ndarray) -> tuple[int, bool]:
        """The compiled step's general path: the action checked (ValueError), clipped and through the
        realism layer; with a friction residual, NumPy evaluates it before each physics step (one per call).
        Returns the kernel's status and whether the action was clipped."""
        clipped, was_clipped = self._checked_action(action)
        arguments = self._kernel.arguments
        if self._friction_residual is None:
            return step_kernel.advance(clipped, self.data.time, out, *arguments), was_clipped
        friction = self._kernel.state[step_kernel.FRICTION_TORQUE : step_kernel.FRICTION_TORQUE + 7]
        for _ in range(self._substeps):
            friction[:] = self._low_level_friction()
            status = step_kernel.advance(clipped, self.data.time, out, *arguments)
        return status, was_clipped

    def _checked_action(self, action) -> tuple[np.ndarray, bool]:
        """The torques to apply and whether they were clipped: ValueError on a wrong shape, NaN or inf;
        clipped to the limits (counted); through the realism layer's actuator."""
        array = np.asarray(action, dtype=np.float64)
        in_range = False
        if array.shape == (7,):
            # fast path: every value finite and within the smallest limit (12 N m); else the full check
            values = array.tolist()
            total = sum(values)
            low, high = min(values), max(values)
            in_range = total - total == 0.0 and -12.0 <= low and high <= 12.0
            if not in_range and total - total == 0.0:
                in_range = all(-limit <= v <= limit for v, limit in zip(values, self._torque_limit_list))
        if in_range:
            clipped, was_clipped = array, False
        else:
            array = check_action(action, (7,))  # raises ValueError on a wrong shape, NaN or inf
            clipped = np.minimum(np.maximum(array, -self._torque_limit), self._torque_limit)
            was_clipped = True
            self.action_clipped_count += 1
        if self.realism.actuation_active:
            clipped = np.minimum(np.maximum(self.realism.actuate(clipped), -self._torque_limit), self._torque_limit)
        return clipped, was_clipped

    def _step_python(self, action):
        """The reference step (pure Python and MuJoCo's bindings; :mod:`step_kernel` is its compiled twin)."""
        clipped, was_clipped = self._checked_action(action)
        m, d = self.model, self.data
        self._ctrl[:] = clipped
        for _ in range(self._substeps):
            self._apply_task_forces()
            mujoco.mj_step2(m, d)
            mujoco.mj_step1(m, d)
            self._after_physics_step()
        self._failure = self._divergence()
        self.step_count += 1
        return self._step_result(was_clipped)

    def _step_result(self, was_clipped: bool):
        """Observation, reward, terminated, truncated, info of the state reached (the Python path)."""
        observation = self._observe()
        if self.realism.sensing_active:
            observation = self.realism.measure(observation)
        if self._failure is not None:
            observation = self._sanitize(observation)
        terminated = self._failure is None and self._terminated()
        truncated = self._failure is not None or self._end_of_episode()
        return observation, 0.0, terminated, truncated, self._full_info(clipped=was_clipped)

    def _compiled_info(self, out: np.ndarray, was_clipped: bool) -> dict[str, Any]:
        """``_full_info`` of a compiled step: the ground truth as views of ``out`` (step_kernel's layout)."""
        scalars = out[_TRUTH_SCALARS:_GEAR_CONTACT_FORCE].tolist()  # |F_h|, move index, moving, the task's (4)
        truth = {
            "human_intention_m": out[37:40],
            "human_intention_velocity_m_s": out[40:43],
            "human_stiffness_N_per_m": out[43:46],
            "human_force_N": out[46:49],
            "human_force_norm_N": scalars[0],
            "handle_position_m": out[49:52],
            "handle_velocity_m_s": out[52:55],
            "move_index": int(scalars[1]),
            "moving": scalars[2],
        }
        info = self._compiled_task_info(out, truth, scalars)
        info["time_s"] = self.data.time
        info["action_clipped"] = was_clipped
        info["action_clipped_count"] = self.action_clipped_count
        if self.realism.deviations:
            self._add_plant_truth(info)
        return info

    def _compiled_task_info(self, out: np.ndarray, truth: dict[str, Any], scalars: list[float]) -> dict[str, Any]:
        """The task's part of ``_info`` from the kernel's task scalars (``scalars[3:]``, ``step_kernel.TASK_SCALARS``)."""
        raise NotImplementedError

    def _warning_counts(self) -> list[int]:
        return self._warning_numbers.tolist()

    def _divergence(self) -> str | None:
        """MuJoCo's own checks in every step (mj_checkPos/Vel/Acc) flag a NaN or huge state as a
        warning (and reset the data): one comparison of the live warning counters per step."""
        counts = self._warning_numbers.tolist()
        if counts == self._warning_baseline:
            return None
        bad = [w for w in _BAD_STATE_WARNINGS if counts[int(w)] > self._warning_baseline[int(w)]]
        self._warning_baseline = counts  # other warnings (e.g. a full contact buffer) are logged only
        if bad:
            names = ", ".join(w.name for w in bad)
            return f"physics divergence: MuJoCo warning {names} at t={self.data.time:.6f} s"
        if not (np.isfinite(self.data.qpos).all() and np.isfinite(self.data.qvel).all()):
            return f"physics divergence: non-finite state at t={self.data.time:.6f} s"
        return None

    def _apply_task_forces(self) -> None:
        """Human spring (22) on the handle, wall and friction residual torques; from the current kinematics.

        Float arithmetic on purpose: this runs every physics step and NumPy's
        per-call overhead on 3-vectors would dominate the env step.
        """
        t = self.data.time
        x = self._handle_xpos
        xx, xy, xz = x.tolist()
        intention = self._intention
        intention.update(t, (xx, xy, xz), self._seated, self._lateral_error())
        px, py, pz = intention.position
        index = min(int(t / self._dt + 0.5), self._tremor_last)
        chunk = index // 1024
        if chunk != self._tremor_chunk_index:  # rows as Python floats, 1024 at a time (cheaper than a NumPy row per step)
            self._tremor_chunk = self._tremor[chunk * 1024 : (chunk + 1) * 1024].tolist()
            self._tremor_chunk_index = chunk
        tx, ty, tz = self._tremor_chunk[index - chunk * 1024]
        gx, gy, gz = px + tx, py + ty, pz + tz
        self._goal = (gx, gy, gz)
        kx, ky, kz = self._stiffness_base_list
        if self._stiffening_gain != 0.0:
            scale = 1.0 + self._stiffening_gain * intention.stiffening
            kx, ky, kz = kx * scale, ky * scale, kz * scale
        self._stiffness_now = (kx, ky, kz)
        fx, fy, fz = kx * (gx - xx), ky * (gy - xy), kz * (gz - xz)
        velocity = None
        if self._human_damped:
            velocity = self._handle_velocity()
            vx, vy, vz = velocity.tolist()
            ivx, ivy, ivz = intention.velocity
            dx, dy, dz = self._human_damping_list
            fx += dx * (ivx - vx)
            fy += dy * (ivy - vy)
            fz += dz * (ivz - vz)
        self._force = (fx, fy, fz)
        self._handle_xfrc[:] = self._force
        torque = self._low_level_torques(xz, velocity)
        if torque is not None:
            self._arm_qfrc[:] = torque
            self._qfrc_applied_on = True
        elif self._qfrc_applied_on:
            self._arm_qfrc[:] = 0.0
            self._qfrc_applied_on = False

    def _low_level_torques(self, handle_z, velocity) -> np.ndarray | None:
        """Friction residual (and walls in the guidance task) as joint torques, or None."""
        if self._friction_residual is None:
            return None
        return self._low_level_friction()

    def _low_level_friction(self) -> np.ndarray:
        """The plant's friction minus its compensation at the current joint velocity."""
        return -self._friction_residual * P.friction_torque(self._arm_qvel)

    def _handle_velocity(self) -> np.ndarray:
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._handle_site, self._velocity6, 0)
        return self._velocity6[3:]

    #: set by the gear task after every physics step
    _seated = False

    def _lateral_error(self):
        """What the human sees of the part's lateral misalignment (goal minus part), or None."""
        return None

    def _after_physics_step(self) -> None:
        """Bookkeeping after each physics step (fresh kinematics of the new state)."""

    # ------------------------------------------------------------ observe
    def _world_wrench(self, fx, fy, fz, tx, ty, tz) -> tuple[float, float, float, float, float, float]:
        """Tared external wrench on the handle from the sensor's site-frame reading (see ``measured_interaction_wrench``)."""
        r = self._sensor_xmat.tolist()
        force_x = -(r[0] * fx + r[1] * fy + r[2] * fz)
        force_y = -(r[3] * fx + r[4] * fy + r[5] * fz)
        force_z = -(r[6] * fx + r[7] * fy + r[8] * fz)
        torque_x = -(r[0] * tx + r[1] * ty + r[2] * tz)
        torque_y = -(r[3] * tx + r[4] * ty + r[5] * tz)
        torque_z = -(r[6] * tx + r[7] * ty + r[8] * tz)
        px, py, pz = self._handle_xpos.tolist()
        sx, sy, sz = self._sensor_xpos.tolist()
        lx, ly, lz = sx - px, sy - py, sz - pz
        torque_x += ly * force_z - lz * force_y
        torque_y += lz * force_x - lx * force_z
        torque_z += lx * force_y - ly * force_x
        force_z += self._tare_weight_N
        if self._tare_lever_body is not None:
            cx, cy, _ = self._xipos[self._tare_lever_body].tolist()
            w = self._tare_lever_weight_N
            torque_x += (cy - py) * w
            torque_y -= (cx - px) * w
        return force_x, force_y, force_z, torque_x, torque_y, torque_z

    def measured_interaction_wrench(self) -> tuple[np.ndarray, np.ndarray]:
        """Tared FT reading in the world: force applied to the handle and its torque about the grasp point.

        MuJoCo's sensors give the force ``f_s`` and torque ``t_s`` (about the
        site) that the sensor exerts on the handle subtree, in the sensor
        frame ``R_s``. The external wrench on that subtree, from its statics
        with the nominal masses: ``F = -R_s f_s + m g z_up`` and, about the
        grasp point p, ``tau = -R_s t_s + (p_s - p) x (-R_s f_s) + sum_b (c_b - p) x (m_b g z_up)``.
        (Plain float arithmetic: NumPy's cross costs ~30 us a call.)
        """
        reading = self.data.sensordata[self._force_adr : self._force_adr + 6].tolist()
        wrench = self._world_wrench(*reading)
        return np.array(wrench[:3]), np.array(wrench[3:])

    def _observe(self) -> dict[str, np.ndarray]:
        self._sync_python_state()
        buffer = np.empty(self._obs_size)
        sensors = self._sensordata
        buffer[: self._sensor_size] = sensors
        offset = self._wrench_offset
        buffer[offset : offset + 6] = self._world_wrench(*sensors[offset : offset + 6].tolist())
        buffer[33] = self._wall_active
        buffer[34:37] = self._wall_force
        return _observation_views(buffer)

    def _ground_truth(self) -> dict[str, Any]:
        self._sync_python_state()
        fx, fy, fz = self._force
        intention = self._intention
        # one array for every 3-vector, a view per key (fewer small allocations on the hot path)
        block = np.empty(18)
        block[0:12] = (*self._goal, *intention.velocity, *self._stiffness_now, fx, fy, fz)
        block[12:15] = self._sensordata[14:17]  # true handle position and velocity (before realism)
        block[15:18] = self._sensordata[21:24]
        return {
            "human_intention_m": block[0:3],
            "human_intention_velocity_m_s": block[3:6],
            "human_stiffness_N_per_m": block[6:9],
            "human_force_N": block[9:12],
            "human_force_norm_N": math.sqrt(fx * fx + fy * fy + fz * fz),
            "handle_position_m": block[12:15],
            "handle_velocity_m_s": block[15:18],
            "move_index": intention.index,
            "moving": float(intention._current is not None and intention._arrived_s is None),
        }

    def _info(self) -> dict[str, Any]:
        return {"ground_truth": self._ground_truth()}

    def _full_info(self, clipped: bool) -> dict[str, Any]:
        """The base class's info (time, clipping, plant draws, failure), built in one place (hot path)."""
        info = self._info()
        info["time_s"] = self.data.time
        info["action_clipped"] = clipped
        info["action_clipped_count"] = self.action_clipped_count
        if self.realism.deviations:
            self._add_plant_truth(info)
        if self._failure is not None:
            info["failure"] = self._failure
        return info

    def _add_plant_truth(self, info: dict[str, Any]) -> None:
        plant = self.realism.ground_truth()
        if plant:
            # copies: the realism layer hands out the same arrays every step
            info["ground_truth"]["plant"] = {k: np.array(v) if isinstance(v, np.ndarray) else v for k, v in plant.items()}

    def _end_of_episode(self) -> bool:
        return self._intention.done or self.data.time >= self._max_duration - 0.5 * self._dt

    # ---------------------------------------------------------- published
    def _task_info_common(self) -> dict[str, Any]:
        config = self.episode_config
        return {
            "task": self.task_name,
            "paper": "papers/002 (Roveda, Mantovani, Maccarini, Braghin, Piga, CEP 2023)",
            "control_period_s": self.control_period_s,
            "physics_timestep_s": float(self.model.opt.timestep),
            "nominal_robot_mjcf": self._nominal_mjcf,
            "joint_names": list(JOINT_NAMES),
            "end_effector_site": "handle",
            "handle_site": "handle",
            "flange_site": "flange",
            "ft_sensor_site": "ft_sensor",
            "torque_limits_N_m": list(P.JOINT_TORQUE_MAX_N_M),
            "joint_position_limits_rad": [list(P.JOINT_POSITION_MIN_RAD), list(P.JOINT_POSITION_MAX_RAD)],
            "joint_velocity_limits_rad_s": list(P.JOINT_VELOCITY_MAX_RAD_S),
            "gravity_compensated": bool(config.gravity_compensation),
            "friction_compensated": bool(config.friction_compensation),
            "gravity_m_s2": [0.0, 0.0, -P.GRAVITY_M_S2],
            "human_stiffness_nominal_N_per_m": list(P.HUMAN_STIFFNESS_N_PER_M),
            "human_stiffness_uncertainty": P.HUMAN_STIFFNESS_UNCERTAINTY,
            "start_joint_position_rad": self._start_joint_position.tolist(),
            "end_effector_rotation": HANDLE_ROTATION.tolist(),
            "action": "7 joint torques [N m] added to the low-level gravity (and friction) compensation; "
            "clipped to +-torque_limits_N_m",
            "frames": "world = robot base frame (z up, gravity -z); end_effector_* refer to site 'handle' "
            "(the grasp point on the T-bar, axes of the flange frame: z along the tool, pointing down at start); "
            "end_effector_quaternion is w x y z of that frame in the world; twist in the world frame; "
            "interaction_force_N is the force applied to the handle from outside (the human, and in the gear "
            "task the gear's contacts), world frame, from the FT sensor with the nominal tool weight tared; "
            "interaction_torque_N_m its torque about the grasp point, world frame",
            "ft_sensor": {
                "sample": "the last physics step's sample (1 ms before the pose at the default step)",
                "tared_mass_kg": self._tare_weight_N / P.GRAVITY_M_S2,
            },
        }

    def compute_metrics(self, trajectory) -> dict[str, Any]:
        self._sync_python_state()
        return metrics.compute_metrics(trajectory, self._intention.records, self._metrics_context())

    def _metrics_context(self) -> dict[str, Any]:
        return {}

    # ------------------------------------------------------------ rendering
    def _prepare_replay_frame(self, extra) -> None:
        d = self.data
        intention = extra.get("ground_truth.human_intention_m")
        force = np.asarray(d.xfrc_applied[self._handle_body, :3])
        grasp = d.site_xpos[self._handle_site] + HUMAN_DRAW_OFFSET_M
        hidden = (0.0, 0.0, -1.0)
        if intention is None or not np.all(np.isfinite(intention)):
            d.mocap_pos[self._hand_mocap] = hidden
            d.mocap_pos[self._spring_mocap] = hidden
        else:
            hand = np.asarray(intention, dtype=float) + HUMAN_DRAW_OFFSET_M
            # the hand sits at x_h0; the (yellow) spring joins it to the grasp point: its
            # stretch x_h0 - x is F_h / K_h, Eq. (22)
            d.mocap_pos[self._hand_mocap] = hand
            self._place_capsule(self._spring_mocap, self._spring_geom, grasp, hand)
        magnitude = float(np.linalg.norm(force))
        if magnitude < 0.5:
            d.mocap_pos[self._arrow_mocap] = hidden
        else:
            # beside the hand (towards the default camera) so the two do not overlap
            base = grasp + (0.0, -0.05, 0.0)
            self._place_capsule(self._arrow_mocap, self._arrow_geom, base, base + FORCE_ARROW_M_PER_N * force)
        mujoco.mj_kinematics(self.model, d)

    def _place_capsule(self, mocap: int, geom: int, start, end) -> None:
        start = np.asarray(start, float)
        vector = np.asarray(end, float) - start
        length = float(np.linalg.norm(vector))
        d = self.data
        if length < 1e-4:
            d.mocap_pos[mocap] = (0.0, 0.0, -1.0)
            return
        self.model.geom_size[geom, 1] = 0.5 * length
        d.mocap_pos[mocap] = start + 0.5 * vector
        quat = np.empty(4)
        mujoco.mju_quatZ2Vec(quat, vector / length)
        d.mocap_quat[mocap] = quat


class PandaHumanGuidanceEnv(PandaHumanEnv):
    """``interaction_bench/PandaHumanGuidance-v0`` (papers/002 Sec. 4.1)."""

    model_file = MODEL_FILE_GUIDANCE
    options_class = PandaHumanGuidanceOptions
    task_name = "PandaHumanGuidance-v0"

    plot_panels = (
        {
            "file": "force.png",
            "title": "human force",
            "panels": [
                {"series": ["info.ground_truth.human_force_N"], "ylabel": "true F_h [N]"},
                {"series": ["obs.interaction_force_N"], "ylabel": "measured (FT) [N]"},
                {"series": ["info.ground_truth.human_stiffness_N_per_m"], "ylabel": "K_h [N/m]"},
            ],
        },
        {
            "file": "position_vs_intention.png",
            "title": "handle height vs the human's intention, virtual walls",
            "panels": [
                {
                    "series": [
                        "info.ground_truth.handle_z_m",
                        "info.ground_truth.human_intention_z_m",
                        "info.virtual_wall_lower_m",
                        "info.virtual_wall_upper_m",
                    ],
                    "ylabel": "z [m]",
                    "labels": {
                        "info.ground_truth.handle_z_m": "handle z",
                        "info.ground_truth.human_intention_z_m": "intention x_h0,z",
                        "info.virtual_wall_lower_m": "lower wall",
                        "info.virtual_wall_upper_m": "upper wall",
                    },
                },
                {"series": ["obs.end_effector_velocity_m_s"], "ylabel": "handle velocity [m/s]"},
            ],
        },
        {
            "file": "walls.png",
            "title": "virtual walls",
            "panels": [
                {"series": ["info.ground_truth.wall_penetration_m"], "ylabel": "penetration [m]"},
                {"series": ["obs.virtual_wall_force_N"], "ylabel": "wall force [N]"},
            ],
        },
    )

    def _start_handle_position(self, config) -> tuple[float, float, float]:
        # at rest just above the lower wall (half the arrival tolerance)
        z = float(config.wall_lower_m) + 0.5 * float(config.arrival_tolerance_m)
        return (float(config.handle_xy_m[0]), float(config.handle_xy_m[1]), z)

    def _moves(self, config, aim_rng):
        return scenario.guidance_moves(
            self._start_handle_position(config),
            config.wall_lower_m,
            config.wall_upper_m,
            config.slow_cycles,
            config.fast_cycles,
            config.slow_move_duration_s,
            config.fast_move_duration_s,
            config.human_speed_scale,
            config.target_overshoot_m,
            config.arrival_tolerance_m,
        )

    def _setup_task(self) -> None:
        self._tare_weight_N = P.HANDLE_MASS_KG * P.GRAVITY_M_S2
        self._tare_lever_body = None
        self._tare_lever_weight_N = 0.0
        m = self.model
        self._wall_bodies = (m.body("wall_lower").id, m.body("wall_upper").id)
        self._wall_visuals = [g for g in range(m.ngeom) if m.geom_bodyid[g] in self._wall_bodies]
        self._wall_alpha = m.geom_rgba[self._wall_visuals, 3].copy()

    def _reset_task_state(self, config) -> None:
        self._walls_on = bool(config.virtual_walls) and config.wall_stiffness_N_per_m + config.wall_damping_N_s_per_m > 0
        self._wall_lower = float(config.wall_lower_m)
        self._wall_upper = float(config.wall_upper_m)
        self._wall_k = float(config.wall_stiffness_N_per_m)
        self._wall_d = float(config.wall_damping_N_s_per_m)
        x, y = config.handle_xy_m
        for body, z in zip(self._wall_bodies, (self._wall_lower, self._wall_upper)):
            self.model.body_pos[body] = (x, y, z)
        self.model.geom_rgba[self._wall_visuals, 3] = self._wall_alpha if config.virtual_walls else 0.0

    def _low_level_torques(self, handle_z, velocity):
        torque = super()._low_level_torques(handle_z, velocity)
        z = handle_z
        penetration = 0.0
        if self._walls_on:
            if z > self._wall_upper:
                penetration, sign = z - self._wall_upper, -1.0
            elif z < self._wall_lower:
                penetration, sign = self._wall_lower - z, 1.0
        self._wall_penetration = penetration
        if penetration == 0.0:
            if self._wall_active:
                self._wall_force[2] = 0.0
                self._wall_active = 0.0
            return torque
        velocity_z = float(self._handle_velocity()[2]) if velocity is None else float(velocity[2])
        # spring pushes back into the band; damping only resists motion, the force never pulls
        force_z = sign * (self._wall_k * penetration) - self._wall_d * velocity_z
        force_z = max(force_z, 0.0) if sign > 0 else min(force_z, 0.0)
        self._wall_force[2] = force_z
        self._wall_active = 1.0 if force_z != 0.0 else 0.0
        mujoco.mj_jacSite(self.model, self.data, self._jacp, None, self._handle_site)
        wall_torque = force_z * self._jacp[2, :7]
        return wall_torque if torque is None else torque + wall_torque

    def _ground_truth(self) -> dict[str, Any]:
        truth = super()._ground_truth()
        truth["wall_penetration_m"] = self._wall_penetration
        truth["handle_z_m"] = float(self._handle_xpos[2])
        truth["human_intention_z_m"] = self._goal[2]
        return truth

    def _info(self) -> dict[str, Any]:
        info = super()._info()
        info["virtual_wall_lower_m"] = self._wall_lower
        info["virtual_wall_upper_m"] = self._wall_upper
        return info

    def _compiled_task_info(self, out, truth, scalars):
        truth["wall_penetration_m"], truth["handle_z_m"], truth["human_intention_z_m"] = scalars[3], scalars[4], scalars[5]
        return {"ground_truth": truth, "virtual_wall_lower_m": self._wall_lower, "virtual_wall_upper_m": self._wall_upper}

    @property
    def task_info(self) -> dict[str, Any]:
        config = self.episode_config
        info = self._task_info_common()
        info["virtual_walls"] = (
            {
                "axis": "z",
                "lower_m": float(config.wall_lower_m),
                "upper_m": float(config.wall_upper_m),
                "point": "end_effector_site",
                "rendering": "unilateral spring-damper at the handle by the low-level layer (J^T F, not seen by the FT sensor)",
                "stiffness_N_per_m": float(config.wall_stiffness_N_per_m),
                "damping_N_s_per_m": float(config.wall_damping_N_s_per_m),
            }
            if config.virtual_walls
            else None
        )
        info["motion"] = {
            "description": "the human moves the handle along z between the walls: "
            f"{config.slow_cycles} slow then {config.fast_cycles} fast up-and-down cycles (Sec. 4.1)",
            "start_position_m": list(self._start_handle_position(config)),
            "targets_z_m": [float(config.wall_upper_m), float(config.wall_lower_m)],
            "moves": [move.label for move in self._intention.moves],
        }
        return info

    def _metrics_context(self) -> dict[str, Any]:
        config = self.episode_config
        return {
            "walls": (float(config.wall_lower_m), float(config.wall_upper_m)),
            "arrival_tolerance_m": float(config.arrival_tolerance_m),
        }


class PandaGearAssemblyEnv(PandaHumanEnv):
    """``interaction_bench/PandaGearAssembly-v0`` (papers/002 Sec. 5)."""

    model_file = MODEL_FILE_GEAR
    options_class = PandaGearAssemblyOptions
    nominal_file = NOMINAL_GEAR_FILE
    task_name = "PandaGearAssembly-v0"

    plot_panels = (
        {
            "file": "force.png",
            "title": "human force",
            "panels": [
                {"series": ["info.ground_truth.human_force_N"], "ylabel": "true F_h [N]"},
                {"series": ["obs.interaction_force_N"], "ylabel": "measured (FT) [N]"},
                {"series": ["info.ground_truth.contact_force_N"], "ylabel": "gear contact [N]"},
            ],
        },
        {
            "file": "position_vs_intention.png",
            "title": "handle position vs the human's intention",
            "panels": [
                {"series": ["info.ground_truth.handle_position_m", "info.ground_truth.human_intention_m"], "ylabel": "position [m]"},
                {"series": ["info.ground_truth.gear_height_above_seat_m"], "ylabel": "gear above seat [m]", "hline": 0.0},
                {"series": ["info.ground_truth.gear_radial_offset_m"], "ylabel": "gear-shaft offset [m]"},
            ],
        },
    )

    def _setup_task(self) -> None:
        m = self.model
        self._gear_body = m.body("gear").id
        self._tool_bodies = [self._handle_body, self._gear_body]
        self._gear_bottom_site = m.site("gear_bottom").id
        self._gear_center_site = m.site("gear_center").id
        self._seat_site = m.site("seat").id
        self._shaft_top_site = m.site("shaft_top").id
        self._bore_geoms = [m.geom(f"gear_bore{k}").id for k in range(P.GEAR_BORE_SEGMENTS)]
        self._fixture_geoms = {m.geom(n).id for n in ("shaft_shoulder", "shaft_body", "shaft_tip", "table_top")}
        self._tare_weight_N = (P.HANDLE_MASS_KG + P.GEAR_MASS_KG) * P.GRAVITY_M_S2
        self._tare_lever_body = self._gear_body
        self._tare_lever_weight_N = P.GEAR_MASS_KG * P.GRAVITY_M_S2
        self._gear_cfrc_force = self.data.cfrc_ext[self._gear_body, 3:6]  # view (see _gear_contact_force)
        self._seat_xpos = self.data.site_xpos[self._seat_site]
        self._gear_xpos = self.data.site_xpos[self._gear_center_site]
        m.geom_rgba[m.geom("human_hand").id, 3] = 0.9

    def _start_handle_position(self, config) -> tuple[float, float, float]:
        return tuple(float(v) for v in config.start_position_m)

    def handle_offset_to_gear_bottom_m(self) -> float:
        """Distance from the grasp point to the gear's bottom face along the tool axis."""
        return P.GEAR_HOLDER_LENGTH_M + P.GEAR_THICKNESS_M

    def _moves(self, config, aim_rng):
        sx, sy = P.SHAFT_POSITION_M
        offset = self.handle_offset_to_gear_bottom_m()
        seat_z = P.TABLE_HEIGHT_M + P.SHAFT_SHOULDER_HEIGHT_M
        tip_z = seat_z + P.SHAFT_LENGTH_M
        approach = (sx, sy, tip_z + config.approach_height_m + offset)
        seated = (sx, sy, seat_z + offset)
        aim = aim_rng.normal(0.0, config.aiming_error_std_m, size=2) if config.aiming_error_std_m > 0 else np.zeros(2)
        self._aiming_error = aim
        return scenario.gear_moves(
            approach,
            seated,
            (float(aim[0]), float(aim[1])),
            config.approach_duration_s,
            config.descent_duration_s,
            config.human_speed_scale,
            config.push_depth_m,
            config.correction_time_constant_s,
            min(config.arrival_tolerance_m, 0.01),
            config.insertion_timeout_s,
        )

    def _configure_plant(self, config) -> None:
        m = self.model
        nominal = float(self._nominal_body_mass[self._gear_body])
        self._gear_mass_ratio = self.realism.plant_value("gear_mass", nominal) / nominal
        m.body_mass[self._gear_body] = nominal * self._gear_mass_ratio
        m.body_inertia[self._gear_body] = self._nominal_body_inertia[self._gear_body] * self._gear_mass_ratio
        for geom, (pos, _, _) in zip(self._bore_geoms, bore_segment_layout(config.radial_clearance_m)):
            m.geom_pos[geom] = pos
        friction = float(config.contact_friction)
        for geom in list(self._bore_geoms) + list(self._fixture_geoms):
            m.geom_friction[geom, 0] = friction
        mujoco.mj_setConst(m, self.data)  # derived quantities of the changed gear mass

    def _configure_payload_gravcomp(self, config, gravcomp: float) -> None:
        # the compensation uses the nominal gear mass: factor nominal / true
        self.model.body_gravcomp[self._gear_body] = gravcomp / self._gear_mass_ratio

    def _reset_task_state(self, config) -> None:
        self._seat_tolerance = float(config.seat_tolerance_m)
        self._seated = False
        self._engaged = False
        self._seated_time = None
        self._engaged_time = None
        self._height_above_seat = math.nan
        self._radial_offset = math.nan

    def _gear_state(self) -> None:
        d = self.data
        bottom = d.site_xpos[self._gear_bottom_site]
        seat = d.site_xpos[self._seat_site]
        centre = d.site_xpos[self._gear_center_site]
        self._height_above_seat = float(bottom[2] - seat[2])
        self._radial_offset = math.hypot(centre[0] - seat[0], centre[1] - seat[1])
        tip = d.site_xpos[self._shaft_top_site][2]
        inside = self._radial_offset < P.SHAFT_RADIUS_M
        if not self._engaged and inside and bottom[2] < tip:
            self._engaged = True
            self._engaged_time = float(d.time)
        self._seated = inside and self._height_above_seat <= self._seat_tolerance
        if self._seated and self._seated_time is None:
            self._seated_time = float(d.time)

    def _after_physics_step(self) -> None:
        self._gear_state()

    def _lateral_error(self):
        seat = self._seat_xpos
        centre = self._gear_xpos
        return (float(seat[0] - centre[0]), float(seat[1] - centre[1]))

    def _gear_contact_force(self) -> np.ndarray:
        """Total contact force on the gear in the last physics step, world frame (only the fixtures touch it).

        MuJoCo's ``cfrc_ext`` of the gear body: the external spatial force
        from the contacts solved in that step's ``mj_step2`` (computed there for
        the FT sensor); its linear part does not depend on the reference
        point. Not ``mj_contactForce`` over ``data.contact`` here: after
        ``mj_step1`` those are the *new* state's contacts, with constraint rows
        laid out anew, and ``efc_force`` still holds the last solve's (stale,
        or leftover arena memory when the contact set changed).
        ``tests/test_panda_env.py`` checks it against ``mj_contactForce`` summed
        right after ``mj_step2``.
        """
        return self._gear_cfrc_force.copy()

    def _ground_truth(self) -> dict[str, Any]:
        truth = super()._ground_truth()
        truth["seated"] = float(self._seated)
        truth["engaged"] = float(self._engaged)
        truth["gear_height_above_seat_m"] = self._height_above_seat
        truth["gear_radial_offset_m"] = self._radial_offset
        truth["contact_force_N"] = self._gear_contact_force()
        return truth

    def _compiled_task_info(self, out, truth, scalars):
        truth["seated"], truth["engaged"] = scalars[3], scalars[4]
        truth["gear_height_above_seat_m"], truth["gear_radial_offset_m"] = scalars[5], scalars[6]
        truth["contact_force_N"] = out[_GEAR_CONTACT_FORCE : _GEAR_CONTACT_FORCE + 3]
        return {"ground_truth": truth}

    def _terminated(self) -> bool:
        return self._intention.done and self._seated_time is not None

    def _end_of_episode(self) -> bool:
        return super()._end_of_episode()

    @property
    def task_info(self) -> dict[str, Any]:
        config = self.episode_config
        info = self._task_info_common()
        info["virtual_walls"] = None
        sx, sy = P.SHAFT_POSITION_M
        seat_z = P.TABLE_HEIGHT_M + P.SHAFT_SHOULDER_HEIGHT_M
        info["payload"] = {
            "gear_mass_nominal_kg": P.GEAR_MASS_KG,
            "gear_center_from_handle_m": P.GEAR_HOLDER_LENGTH_M + 0.5 * P.GEAR_THICKNESS_M,
            "note": "the nominal gear is part of nominal_robot_mjcf (body 'gear')",
        }
        info["motion"] = {
            "description": "the human brings the gear above the shaft and pushes it down until seated (Sec. 5)",
            "start_position_m": list(self._start_handle_position(config)),
            "shaft_axis_xy_m": [sx, sy],
            "seated_handle_position_m": [sx, sy, seat_z + self.handle_offset_to_gear_bottom_m()],
            "moves": [move.label for move in self._intention.moves],
        }
        info["gear_fit"] = {
            "shaft_radius_m": P.SHAFT_RADIUS_M,
            "radial_clearance_m": float(config.radial_clearance_m),
            "chamfer_m": P.SHAFT_CHAMFER_M,
        }
        return info

    def _metrics_context(self) -> dict[str, Any]:
        return {
            "seated_time_s": self._seated_time,
            "engaged_time_s": self._engaged_time,
            "seated": self._seated_time is not None,
            "arrival_tolerance_m": min(self.episode_config.arrival_tolerance_m, 0.01),
            "aiming_error_m": [float(v) for v in self._aiming_error],
        }
