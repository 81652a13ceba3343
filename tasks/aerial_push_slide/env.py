"""``interaction_bench/AerialPushSlide-v0``: a tilt-rotor hexacopter pushing on a wall and sliding.

The platform and scenario of papers/001 (Peric et al.), Sec. II and IV: a
fully actuated hexacopter (six tilting arms, two counter-rotating rotors per
arm, 5.2 kg) with a horizontal tube, a force-torque sensor and a rubber-ball
end effector; the reference brings the ball into contact with a whiteboard,
slides it 0.8 m along the board at up to 0.6 m/s while pressing with 3 N
(5 N option), holds, and detaches (:mod:`reference`).

Physics: MuJoCo, 2 ms ``implicitfast`` steps, 5 per 10 ms control period
(100 Hz, the paper's rate). Each physics step the task (i) moves the tilt
servo setpoints toward their targets at most 8 rad/s (MuJoCo cannot
rate-limit a position actuator), (ii) in the wrench interface, sets each
arm's thrust from its demanded force projected on the arm's *measured* tilt
(:func:`allocation.arm_thrust_along_tilt`), (iii) applies the bristle
stick-slip friction (:mod:`friction`) on the ball and its reaction on the
wall, (iv) samples the FT sensor (gravity-compensated for the ball, seeded
Gaussian noise, first-order low-pass).

Action levels (option ``action_level``):

* ``"wrench"`` (default): ``[f_a (3), tau_a (3)]`` body-frame force [N] and
  torque [N m] about the geometric centre O_B (the paper's f_a, tau_a,
  Eq. (2)); the task allocates it (:mod:`allocation`; the CoM torque is the
  controller's feedforward, see ``task_info["com_offset_m"]``).
* ``"actuator"``: 12 rotor speeds [rad/s] ordered ``[arm0 top, arm0 bottom,
  arm1 top, ...]`` then 6 tilt angles [rad] (targets; rate-limited, taken
  modulo 2 pi to the nearest equivalent of the current setpoint).

Observations (Dict, world frame unless noted): ``end_effector_position_m``
(ball centre), ``end_effector_velocity_m_s``, ``body_position_m``,
``body_velocity_m_s``, ``attitude_quaternion`` (w, x, y, z; body in world),
``angular_velocity_rad_s`` (body frame), ``contact_force_N`` (measured force
the end effector exerts on the environment: filtered, noisy, tared, world
frame), ``actuator_force_N`` / ``actuator_torque_N_m`` (wrench the rotors
produce now, body frame, about O_B), ``tilt_angle_rad``, and the reference at
the observation time: ``reference_position_m``, ``reference_velocity_m_s``,
``reference_acceleration_m_s2``, ``reference_force_N``,
``reference_quaternion``, ``reference_contact`` (1 while a force is commanded).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import Any

import gymnasium
import mujoco
import numpy as np

from interaction_bench.mujoco_env import MujocoTaskEnv
from interaction_bench.options import TaskOptions, require
from interaction_bench.tasks.aerial_push_slide import allocation, metrics
from interaction_bench.tasks.aerial_push_slide import parameters as P
from interaction_bench.tasks.aerial_push_slide import reference as ref
from interaction_bench.tasks.aerial_push_slide.friction import (
    BristleState,
    FrictionParameters,
    bristle_friction,
)
from interaction_bench.tasks.aerial_push_slide.model_builder import MODEL_FILE

#: mode codes a controller may report as ``diagnostics()["mode"]`` (paper Table I)
MODES = {0: "free_flight", 1: "static_force_control", 2: "dynamic_force_control"}
#: visual scale of the force arrow [m per N]
FORCE_ARROW_M_PER_N = 0.05


class ActionLevel(enum.Enum):
    """Which interface the action addresses."""

    WRENCH = "wrench"
    ACTUATOR = "actuator"


@dataclasses.dataclass(frozen=True)
class AerialPushSlideOptions(TaskOptions):
    """Options of the aerial push-and-slide task (defaults: papers/001, Sec. IV-B, 3 N case)."""

    action_level: ActionLevel = ActionLevel.WRENCH
    #: normal force reference [N]; the paper's second case is 5 N (Fig. 4)
    normal_force_N: float = 3.0
    slide_length_m: float = 0.8
    slide_peak_speed_m_s: float = 0.6
    number_of_slides: int = 1
    #: free-flight distance of the ball from the wall at start and after detaching
    standoff_m: float = 0.3
    #: surface-frame origin O_S (point on the board's face where the slide is centred)
    wall_position_m: tuple[float, ...] = (1.5, 0.0, 1.5)
    #: yaw of the wall's normal z_S about world z (0: z_S = +x_W); the wall is vertical
    wall_yaw_rad: float = 0.0
    wall_stiffness_N_per_m: float = P.WALL_STIFFNESS_N_PER_M
    wall_damping_N_s_per_m: float = P.WALL_DAMPING_N_S_PER_M
    static_friction_coefficient: float = P.STATIC_FRICTION_COEFFICIENT
    sliding_friction_coefficient: float = P.SLIDING_FRICTION_COEFFICIENT
    bristle_stiffness_N_per_m: float = P.BRISTLE_STIFFNESS_N_PER_M
    #: FT sensor: white noise per sample at the physics rate (seeded), low-pass cutoff (choice)
    force_noise_std_N: float = 0.05
    force_filter_cutoff_hz: float = 15.0
    #: arm thrust from the demand projected on the measured tilt (True) or the allocated thrust
    thrust_from_measured_tilt: bool = True
    #: true rotor thrust constant / the published nominal one (model mismatch; 1 = exact)
    thrust_constant_scale: float = 1.0
    #: constant external force on the vehicle's CoM, world frame [N] (unmodelled
    #: aerodynamics / tether pull; not seen by the FT sensor)
    disturbance_force_N: tuple[float, ...] = (0.0, 0.0, 0.0)
    #: random initial position offset of the vehicle (uniform per axis, seeded) [m]
    initial_position_noise_m: float = 0.0
    #: episode length; None = the reference's duration
    episode_duration_s: float | None = None

    def validate(self) -> None:
        require(self.normal_force_N >= 0, f"normal_force_N must be >= 0, got {self.normal_force_N}")
        require(self.slide_length_m >= 0, f"slide_length_m must be >= 0, got {self.slide_length_m}")
        require(self.slide_peak_speed_m_s > 0, f"slide_peak_speed_m_s must be > 0, got {self.slide_peak_speed_m_s}")
        require(self.number_of_slides >= 1, f"number_of_slides must be >= 1, got {self.number_of_slides}")
        require(self.standoff_m > 0, f"standoff_m must be > 0, got {self.standoff_m}")
        require(len(self.wall_position_m) == 3, f"wall_position_m needs 3 values, got {self.wall_position_m}")
        require(all(math.isfinite(v) for v in self.wall_position_m), "wall_position_m must be finite")
        require(self.wall_position_m[2] > 0.8, f"wall_position_m z must be > 0.8 m (board above the floor), got {self.wall_position_m[2]}")
        require(math.isfinite(self.wall_yaw_rad), "wall_yaw_rad must be finite")
        require(self.wall_stiffness_N_per_m > 0, f"wall_stiffness_N_per_m must be > 0, got {self.wall_stiffness_N_per_m}")
        require(self.wall_damping_N_s_per_m >= 0, f"wall_damping_N_s_per_m must be >= 0, got {self.wall_damping_N_s_per_m}")
        require(self.sliding_friction_coefficient >= 0, "sliding_friction_coefficient must be >= 0")
        require(
            self.static_friction_coefficient >= self.sliding_friction_coefficient,
            f"static_friction_coefficient ({self.static_friction_coefficient}) must be >= "
            f"sliding_friction_coefficient ({self.sliding_friction_coefficient})",
        )
        require(self.bristle_stiffness_N_per_m > 0, "bristle_stiffness_N_per_m must be > 0")
        require(self.force_noise_std_N >= 0, f"force_noise_std_N must be >= 0, got {self.force_noise_std_N}")
        require(self.force_filter_cutoff_hz > 0, f"force_filter_cutoff_hz must be > 0, got {self.force_filter_cutoff_hz}")
        require(self.initial_position_noise_m >= 0, "initial_position_noise_m must be >= 0")
        require(0.5 <= self.thrust_constant_scale <= 1.5, f"thrust_constant_scale must be in [0.5, 1.5], got {self.thrust_constant_scale}")
        require(
            len(self.disturbance_force_N) == 3 and all(math.isfinite(v) for v in self.disturbance_force_N),
            f"disturbance_force_N needs 3 finite values, got {self.disturbance_force_N}",
        )
        require(
            self.episode_duration_s is None or self.episode_duration_s > 0,
            f"episode_duration_s must be > 0 or None, got {self.episode_duration_s}",
        )

    def reference_parameters(self) -> ref.ReferenceParameters:
        rotation = surface_rotation(self.wall_yaw_rad)
        return ref.ReferenceParameters(
            surface_origin_m=tuple(float(v) for v in self.wall_position_m),
            surface_rotation=tuple(rotation.ravel().tolist()),
            ball_radius_m=P.BALL_RADIUS_M,
            standoff_m=self.standoff_m,
            start_lateral_m=-0.5 * self.slide_length_m,
            slide_length_m=self.slide_length_m,
            slide_peak_speed_m_s=self.slide_peak_speed_m_s,
            number_of_slides=self.number_of_slides,
            normal_force_N=self.normal_force_N,
        )


def surface_rotation(wall_yaw_rad: float) -> np.ndarray:
    """R_S of a vertical wall: z_S = (cos yaw, sin yaw, 0) into the wall, y_S up, x_S = y_S x z_S."""
    c, s = math.cos(wall_yaw_rad), math.sin(wall_yaw_rad)
    z_s = np.array([c, s, 0.0])
    y_s = np.array([0.0, 0.0, 1.0])
    x_s = np.cross(y_s, z_s)
    return np.column_stack([x_s, y_s, z_s])


def composite_inertia(model: mujoco.MjModel, data: mujoco.MjData, root_body: int) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, CoM in the root body's frame, 3x3 inertia about the CoM in its axes) of a subtree."""
    root_rotation = data.xmat[root_body].reshape(3, 3)
    root_position = data.xpos[root_body]
    bodies = [b for b in range(model.nbody) if _in_subtree(model, b, root_body)]
    mass = float(sum(model.body_mass[b] for b in bodies))
    com_world = sum(model.body_mass[b] * data.xipos[b] for b in bodies) / mass
    inertia = np.zeros((3, 3))
    for b in bodies:
        rotation = data.ximat[b].reshape(3, 3)
        body_inertia = rotation @ np.diag(model.body_inertia[b]) @ rotation.T
        d = data.xipos[b] - com_world
        inertia += body_inertia + model.body_mass[b] * (d @ d * np.eye(3) - np.outer(d, d))
    com_body = root_rotation.T @ (com_world - root_position)
    return mass, com_body, root_rotation.T @ inertia @ root_rotation


def _cross3(a, b) -> np.ndarray:
    """Cross product of two 3-vectors (numpy's cross costs ~30 us per call here)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _in_subtree(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = model.body_parentid[body]
    return root == 0


class AerialPushSlideEnv(MujocoTaskEnv):
    """Tilt-rotor hexacopter push-and-slide task (see module docstring)."""

    model_file = MODEL_FILE
    options_class = AerialPushSlideOptions
    default_camera = "overview"

    @property
    def video_overlay(self) -> dict[str, Any]:
        """Strip under the video: the true normal force against the commanded one."""
        target = self.episode_config.normal_force_N
        return {
            "series": "info.ground_truth.normal_force_N",
            "label": "normal force [N]",
            "target": target,
            "target_label": f"commanded {target:g} N",
        }

    #: figures of ``interaction-bench run`` (world-frame components; with the default
    #: wall, x is the normal z_S and y the sliding direction x_S)
    plot_panels = (
        {
            "file": "contact_force.png",
            "title": "contact force",
            "panels": [
                {
                    "series": ["info.ground_truth.normal_force_N", "obs.reference_force_N"],
                    "ylabel": "normal force [N]",
                },
                {"series": ["obs.contact_force_N"], "ylabel": "measured (filtered) [N]"},
                {
                    "series": ["info.ground_truth.friction_force_N", "info.ground_truth.sliding"],
                    "ylabel": "friction [N] / sliding",
                },
            ],
        },
        {
            "file": "pose.png",
            "title": "end-effector pose",
            "panels": [
                {"series": ["obs.end_effector_position_m", "obs.reference_position_m"], "ylabel": "position [m]"},
                {"series": ["obs.attitude_quaternion"], "ylabel": "attitude quaternion"},
                {
                    "series": ["info.saturation.force_shortfall_N", "info.saturation.torque_shortfall_N_m"],
                    "ylabel": "wrench shortfall",
                },
            ],
        },
    )

    # ---------------------------------------------------------------- setup
    @property
    def control_period_s(self) -> float:
        return P.CONTROL_PERIOD_S

    def _setup(self) -> None:
        m = self.model
        self._vehicle = m.body("vehicle").id
        self._ball_body = m.body("end_effector").id
        self._wall_body = m.body("wall").id
        self._arrow_body = m.body("force_arrow").id
        self._arrow_mocap = int(m.body_mocapid[self._arrow_body])
        self._arrow_geom = m.geom("force_arrow").id
        self._ball_geom = m.geom("ball").id
        self._wall_geom = m.geom("wall_surface").id
        self._floor_geom = m.geom("floor").id
        self._wall_joint = m.joint("wall_normal").id
        self._wall_qpos = int(m.jnt_qposadr[self._wall_joint])
        self._wall_dof = int(m.jnt_dofadr[self._wall_joint])
        free_joint = m.joint("vehicle_free").id
        self._free_qpos = int(m.jnt_qposadr[free_joint])
        self._free_dof = int(m.jnt_dofadr[free_joint])
        self._ball_site = m.site("ball_center").id
        self._sensor_site = m.site("ft_sensor").id
        self._rotor_sites = np.array([m.site(f"rotor{k}_{r}").id for k in range(6) for r in ("top", "bottom")])
        self._rotor_actuators = np.array([m.actuator(f"rotor{k}_{r}").id for k in range(6) for r in ("top", "bottom")])
        self._tilt_actuators = np.array([m.actuator(f"tilt{k}").id for k in range(6)])
        self._tilt_qpos = np.array([m.jnt_qposadr[m.joint(f"tilt{k}").id] for k in range(6)])
        self._tilt_dof = np.array([m.jnt_dofadr[m.joint(f"tilt{k}").id] for k in range(6)])
        self._rotor_act = np.array([m.actuator_actadr[a] for a in self._rotor_actuators])
        self._rotor_drag = m.actuator_gear[self._rotor_actuators, 5].copy()
        force_sensor = m.sensor("ft_force").id
        self._force_adr = int(m.sensor_adr[force_sensor])
        kp = m.actuator_gainprm[self._tilt_actuators[0], 0]
        kv = -m.actuator_biasprm[self._tilt_actuators[0], 2]
        self._servo_velocity_feedforward = kv / kp
        self._vehicle_geoms = {
            g for g in range(m.ngeom) if _in_subtree(m, int(m.geom_bodyid[g]), self._vehicle) and m.geom_contype[g]
        }
        self._crash_geoms = self._vehicle_geoms - {self._ball_geom}
        self._dt = m.opt.timestep
        self._allocation_matrix = allocation.allocation_matrix()
        self._allocation_pinv = np.linalg.pinv(self._allocation_matrix)
        self._max_rotor_thrust = float(m.actuator_ctrlrange[self._rotor_actuators[0], 1])
        self._max_arm_thrust = 2.0 * self._max_rotor_thrust
        self._ball_mass = float(m.body_mass[self._ball_body])
        # nominal mass properties (zero tilt, identity attitude)
        data = mujoco.MjData(m)
        mujoco.mj_forward(m, data)
        self._mass, self._com_offset, self._inertia = composite_inertia(m, data, self._vehicle)
        self._end_effector_offset = np.array([P.BALL_CENTER_X_M, 0.0, 0.0])
        self._setup_spaces()
        self._bristle = BristleState()
        self._velocity_buffer = np.empty(6)
        self._friction_applied = False
        self._reference_params = self.config.reference_parameters()
        self._duration = self.config.episode_duration_s or self._reference_params.duration_s

    def _setup_spaces(self) -> None:
        if self.config.action_level is ActionLevel.WRENCH:
            max_force = 12 * self._max_rotor_thrust
            max_torque = 60.0
            high = np.array([max_force] * 3 + [max_torque] * 3)
            self.action_space = gymnasium.spaces.Box(-high, high, dtype=np.float64)
        else:
            low = np.array([0.0] * 12 + [-math.pi] * 6)
            high = np.array([P.MAX_ROTOR_SPEED_RAD_S] * 12 + [math.pi] * 6)
            self.action_space = gymnasium.spaces.Box(low, high, dtype=np.float64)

        def box(n: int, bound: float = np.inf) -> gymnasium.spaces.Box:
            return gymnasium.spaces.Box(-bound, bound, shape=(n,), dtype=np.float64)

        self.observation_space = gymnasium.spaces.Dict(
            {
                "end_effector_position_m": box(3),
                "end_effector_velocity_m_s": box(3),
                "body_position_m": box(3),
                "body_velocity_m_s": box(3),
                "attitude_quaternion": box(4, 1.0),
                "angular_velocity_rad_s": box(3),
                "contact_force_N": box(3),
                "actuator_force_N": box(3),
                "actuator_torque_N_m": box(3),
                "tilt_angle_rad": box(6),
                "reference_position_m": box(3),
                "reference_velocity_m_s": box(3),
                "reference_acceleration_m_s2": box(3),
                "reference_force_N": box(3),
                "reference_quaternion": box(4, 1.0),
                "reference_contact": gymnasium.spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float64),
            }
        )

    # ---------------------------------------------------------------- reset
    def _reset_task(self, config: AerialPushSlideOptions) -> None:
        m, d = self.model, self.data
        self._reference_params = config.reference_parameters()
        rotation_s = surface_rotation(config.wall_yaw_rad)
        m.body_pos[self._wall_body] = np.asarray(config.wall_position_m, dtype=float)
        m.body_quat[self._wall_body] = ref.rotation_to_quaternion(rotation_s)
        m.jnt_stiffness[self._wall_joint] = config.wall_stiffness_N_per_m
        m.dof_damping[self._wall_dof] = config.wall_damping_N_s_per_m
        self._friction_params = FrictionParameters(
            static_coefficient=config.static_friction_coefficient,
            sliding_coefficient=config.sliding_friction_coefficient,
            stiffness_N_per_m=config.bristle_stiffness_N_per_m,
        )
        m.actuator_gainprm[self._rotor_actuators, 0] = config.thrust_constant_scale
        self._disturbance_force = np.asarray(config.disturbance_force_N, dtype=float)
        self._bristle.reset()
        self._duration = config.episode_duration_s or self._reference_params.duration_s
        # initial pose: end effector at the reference start, reference attitude, hovering
        start = ref.evaluate(self._reference_params, 0.0)
        body_rotation = self._reference_params.attitude_rotation()
        body_position = start.position_m[0] - body_rotation @ self._end_effector_offset
        if config.initial_position_noise_m > 0:
            body_position = body_position + self.np_random.uniform(
                -config.initial_position_noise_m, config.initial_position_noise_m, 3
            )
        d.qpos[self._free_qpos : self._free_qpos + 3] = body_position
        d.qpos[self._free_qpos + 3 : self._free_qpos + 7] = start.quaternion[0]
        # actuators start in hover equilibrium (motors spun up, tilts at the allocation)
        self._tilt_setpoint = np.zeros(6)
        self._tilt_rate = np.zeros(6)
        hover = allocation.hover_wrench(self._mass, self._com_offset, body_rotation)
        self._apply_wrench_command(hover)
        self._tilt_setpoint = self._tilt_target.copy()
        d.qpos[self._tilt_qpos] = self._tilt_setpoint
        rotor_thrust = allocation.split_arm_thrust(self._arm_thrust_target)
        d.act[self._rotor_act] = rotor_thrust
        d.ctrl[self._rotor_actuators] = rotor_thrust
        d.ctrl[self._tilt_actuators] = self._tilt_setpoint
        d.xfrc_applied[self._vehicle, :3] = self._disturbance_force
        self._rotor_thrust_command = None if config.action_level is ActionLevel.WRENCH else rotor_thrust
        # sensor and contact state
        self._normal_force = 0.0
        self._friction_world = np.zeros(3)
        self._in_contact = False
        self._friction_applied = False
        self._crash: str | None = None
        self._force_filtered = np.zeros(3)
        self._filter_gain = 1.0 - math.exp(-2.0 * math.pi * config.force_filter_cutoff_hz * self._dt)
        self._noise_std = config.force_noise_std_N
        self._peak_normal_force = 0.0
        mujoco.mj_forward(m, d)
        self._actuator_wrench = self._produced_wrench()
        self._update_force_arrow_data()
        self._reference_sample = ref.evaluate(self._reference_params, d.time)

    # --------------------------------------------------------------- action
    def _apply_wrench_command(self, wrench: np.ndarray) -> None:
        arm_thrust, tilt, virtual = allocation.allocate(
            wrench, self._allocation_pinv, self._max_arm_thrust, self._tilt_setpoint
        )
        deliverable = self._allocation_matrix @ virtual
        shortfall = np.asarray(wrench, dtype=float) - deliverable
        self._commanded_wrench = np.asarray(wrench, dtype=float).copy()
        self._virtual_target = virtual
        self._arm_thrust_target = arm_thrust
        self._tilt_target = tilt
        self._saturation = {
            "force_shortfall_N": float(np.linalg.norm(shortfall[:3])),
            "torque_shortfall_N_m": float(np.linalg.norm(shortfall[3:])),
            "force_shortfall_fraction": float(np.linalg.norm(shortfall[:3]) / max(np.linalg.norm(wrench[:3]), 1e-9)),
            "torque_shortfall_fraction": float(np.linalg.norm(shortfall[3:]) / max(np.linalg.norm(wrench[3:]), 1e-9)),
            "saturated_arms": int(np.count_nonzero(arm_thrust >= self._max_arm_thrust * (1 - 1e-12))),
        }

    def _apply_action(self, action: np.ndarray) -> None:
        if self.config.action_level is ActionLevel.WRENCH:
            self._apply_wrench_command(action)
            self._rotor_thrust_command = None
        else:
            self._rotor_thrust_command = allocation.thrust_from_rotor_speed(action[:12])
            self._tilt_target = allocation.unwrap_to(action[12:], self._tilt_setpoint)
            self._commanded_wrench = None
            self._saturation = {
                "force_shortfall_N": 0.0,
                "torque_shortfall_N_m": 0.0,
                "force_shortfall_fraction": 0.0,
                "torque_shortfall_fraction": 0.0,
                "saturated_arms": int(np.count_nonzero(action[:12] >= P.MAX_ROTOR_SPEED_RAD_S)) // 2,
            }

    # ------------------------------------------------------------ substeps
    def _before_substep(self) -> None:
        d = self.data
        # (i) rate-limited tilt setpoints, servo with velocity feed-forward
        max_step = P.TILT_RATE_LIMIT_RAD_S * self._dt
        step = np.clip(self._tilt_target - self._tilt_setpoint, -max_step, max_step)
        self._tilt_setpoint = self._tilt_setpoint + step
        self._tilt_rate = step / self._dt
        d.ctrl[self._tilt_actuators] = self._tilt_setpoint + self._servo_velocity_feedforward * self._tilt_rate
        # (ii) rotor thrust commands
        if self._rotor_thrust_command is not None:
            d.ctrl[self._rotor_actuators] = self._rotor_thrust_command
        else:
            if self.config.thrust_from_measured_tilt:
                arm_thrust = allocation.arm_thrust_along_tilt(
                    self._virtual_target, d.qpos[self._tilt_qpos], self._max_arm_thrust
                )
            else:
                arm_thrust = self._arm_thrust_target
            d.ctrl[self._rotor_actuators] = allocation.split_arm_thrust(arm_thrust)
        # (iii) bristle friction on the ball, reaction on the wall
        self._apply_friction()

    def _apply_friction(self) -> None:
        d = self.data
        if not self._in_contact and not self._bristle.in_contact:
            if self._friction_applied:
                d.xfrc_applied[self._ball_body] = 0.0
                d.xfrc_applied[self._wall_body] = 0.0
                self._friction_world = np.zeros(3)
                self._friction_applied = False
            return
        rotation_s = d.xmat[self._wall_body].reshape(3, 3)
        normal = rotation_s[:, 2]
        ball = d.site_xpos[self._ball_site]
        lever = P.BALL_RADIUS_M * normal
        contact_point = ball + lever
        velocity = self._velocity_buffer
        mujoco.mj_objectVelocity(self.model, d, mujoco.mjtObj.mjOBJ_SITE, self._ball_site, velocity, 0)
        point_velocity = velocity[3:] + _cross3(velocity[:3], lever) - d.qvel[self._wall_dof] * normal
        relative = rotation_s.T @ point_velocity
        surface = rotation_s.T @ (contact_point - d.xpos[self._wall_body])
        normal_force = self._normal_force if self._in_contact else 0.0
        force_surface = bristle_friction(
            self._bristle, surface[:2], relative[:2], normal_force, self._friction_params
        )
        force = rotation_s[:, 0] * force_surface[0] + rotation_s[:, 1] * force_surface[1]
        self._friction_world = force
        self._friction_applied = True
        d.xfrc_applied[self._ball_body, :3] = force
        d.xfrc_applied[self._ball_body, 3:] = _cross3(contact_point - d.xipos[self._ball_body], force)
        d.xfrc_applied[self._wall_body, :3] = -force
        d.xfrc_applied[self._wall_body, 3:] = _cross3(contact_point - d.xipos[self._wall_body], -force)

    def _after_substep(self) -> None:
        d = self.data
        normal_force = 0.0
        in_contact = False
        force6 = np.empty(6)
        for i in range(d.ncon):
            contact = d.contact[i]
            g1, g2 = int(contact.geom[0]), int(contact.geom[1])
            pair = {g1, g2}
            if self._ball_geom in pair and self._wall_geom in pair:
                mujoco.mj_contactForce(self.model, d, i, force6)
                normal_force += max(force6[0], 0.0)
                in_contact = True
            elif pair & self._crash_geoms and (self._wall_geom in pair or self._floor_geom in pair):
                part = self.model.geom((pair & self._crash_geoms).pop()).name
                other = "wall" if self._wall_geom in pair else "floor"
                self._crash = self._crash or f"crash: vehicle geom '{part}' hit the {other} at t={d.time:.3f} s"
            elif self._ball_geom in pair and self._floor_geom in pair:
                self._crash = self._crash or f"crash: the end effector hit the floor at t={d.time:.3f} s"
        self._normal_force = normal_force
        self._in_contact = in_contact and normal_force > 0.0
        self._peak_normal_force = max(self._peak_normal_force, normal_force)
        # (iv) FT sensor sample: gravity-compensate the ball, add noise, low-pass
        site_rotation = d.site_xmat[self._sensor_site].reshape(3, 3)
        raw = d.sensordata[self._force_adr : self._force_adr + 3]
        ball_weight_reading = site_rotation.T @ np.array([0.0, 0.0, self._ball_mass * P.GRAVITY_M_S2])
        sample = raw - ball_weight_reading
        if self._noise_std > 0:
            sample = sample + self.np_random.normal(0.0, self._noise_std, 3)
        self._force_filtered += self._filter_gain * (sample - self._force_filtered)

    def _after_control_step(self) -> None:
        self._actuator_wrench = self._produced_wrench()
        self._update_force_arrow_data()
        self._reference_sample = ref.evaluate(self._reference_params, self.data.time)

    # ---------------------------------------------------------- quantities
    def _produced_wrench(self) -> np.ndarray:
        """Body wrench about O_B of the rotors' current thrust and drag (body frame)."""
        d = self.data
        body_rotation = d.xmat[self._vehicle].reshape(3, 3)
        thrust = d.actuator_force[self._rotor_actuators]
        axes = d.site_xmat[self._rotor_sites].reshape(-1, 3, 3)[:, :, 2] @ body_rotation
        positions = (d.site_xpos[self._rotor_sites] - d.xpos[self._vehicle]) @ body_rotation
        forces = thrust[:, None] * axes
        moments = np.column_stack(
            [
                positions[:, 1] * forces[:, 2] - positions[:, 2] * forces[:, 1],
                positions[:, 2] * forces[:, 0] - positions[:, 0] * forces[:, 2],
                positions[:, 0] * forces[:, 1] - positions[:, 1] * forces[:, 0],
            ]
        )
        torques = moments + (self._rotor_drag * thrust)[:, None] * axes
        return np.concatenate([forces.sum(axis=0), torques.sum(axis=0)])

    def measured_contact_force_world(self) -> np.ndarray:
        site_rotation = self.data.site_xmat[self._sensor_site].reshape(3, 3)
        return site_rotation @ self._force_filtered

    def _true_contact_force_world(self) -> np.ndarray:
        """Force the ball exerts on the wall: normal along z_S plus the reaction of friction."""
        normal = self.data.xmat[self._wall_body].reshape(3, 3)[:, 2]
        return self._normal_force * normal - self._friction_world

    def _update_force_arrow_data(self) -> None:
        self.data.userdata[:3] = self.measured_contact_force_world()
        self._place_force_arrow()

    def _place_force_arrow(self) -> None:
        """Point the visual arrow from the contact point along the force on the end effector."""
        d = self.data
        force_on_ee = -np.asarray(d.userdata[:3])
        magnitude = float(np.linalg.norm(force_on_ee))
        if magnitude < 0.2:
            d.mocap_pos[self._arrow_mocap] = (0.0, 0.0, -1.0)
            return
        direction = force_on_ee / magnitude
        half_length = 0.5 * FORCE_ARROW_M_PER_N * magnitude
        normal = d.xmat[self._wall_body].reshape(3, 3)[:, 2]
        contact_point = d.site_xpos[self._ball_site] + P.BALL_RADIUS_M * normal
        self.model.geom_size[self._arrow_geom, 1] = half_length
        d.mocap_pos[self._arrow_mocap] = contact_point + half_length * direction
        quat = np.empty(4)
        mujoco.mju_quatZ2Vec(quat, direction)
        d.mocap_quat[self._arrow_mocap] = quat

    def _prepare_replay_frame(self, extra) -> None:
        self._place_force_arrow()
        mujoco.mj_kinematics(self.model, self.data)

    def _reference_now(self) -> ref.ReferenceSample:
        """The reference at the current time (cached once per control step)."""
        if self._reference_sample.time_s[0] != self.data.time:
            self._reference_sample = ref.evaluate(self._reference_params, self.data.time)
        return self._reference_sample

    # ----------------------------------------------------- observe / info
    def _observe(self) -> dict[str, np.ndarray]:
        d = self.data
        velocity = np.empty(6)
        mujoco.mj_objectVelocity(self.model, d, mujoco.mjtObj.mjOBJ_SITE, self._ball_site, velocity, 0)
        body_velocity = np.empty(6)
        mujoco.mj_objectVelocity(self.model, d, mujoco.mjtObj.mjOBJ_XBODY, self._vehicle, body_velocity, 0)
        r = self._reference_now()
        quaternion = np.array(d.qpos[self._free_qpos + 3 : self._free_qpos + 7])
        quaternion /= np.linalg.norm(quaternion)
        return {
            "end_effector_position_m": np.array(d.site_xpos[self._ball_site]),
            "end_effector_velocity_m_s": velocity[3:].copy(),
            "body_position_m": np.array(d.xpos[self._vehicle]),
            "body_velocity_m_s": body_velocity[3:].copy(),
            "attitude_quaternion": quaternion,
            "angular_velocity_rad_s": np.array(d.qvel[self._free_dof + 3 : self._free_dof + 6]),
            "contact_force_N": self.measured_contact_force_world(),
            "actuator_force_N": self._actuator_wrench[:3].copy(),
            "actuator_torque_N_m": self._actuator_wrench[3:].copy(),
            "tilt_angle_rad": np.array(d.qpos[self._tilt_qpos]),
            "reference_position_m": r.position_m[0],
            "reference_velocity_m_s": r.velocity_m_s[0],
            "reference_acceleration_m_s2": r.acceleration_m_s2[0],
            "reference_force_N": r.force_N[0],
            "reference_quaternion": r.quaternion[0],
            "reference_contact": r.contact_commanded[:1].copy(),
        }

    def _info(self) -> dict[str, Any]:
        d = self.data
        phase_index = int(self._reference_now().phase_index[0])
        info: dict[str, Any] = {
            "phase": ref.PHASES[phase_index],
            "phase_index": phase_index,
            "saturation": dict(self._saturation),
            # ground truth (metrics only; stripped before a controller sees info). Force
            # convention as the sensor's: what the end effector exerts on the wall (world)
            "ground_truth": {
                "normal_force_N": self._normal_force,
                "contact_force_N": self._true_contact_force_world(),
                "friction_force_N": -self._friction_world.copy(),
                "in_contact": float(self._in_contact),
                "sliding": float(self._bristle.sliding and self._bristle.in_contact),
                "wall_deflection_m": float(d.qpos[self._wall_qpos]),
                "peak_normal_force_N": self._peak_normal_force,
            },
        }
        if self._commanded_wrench is not None:
            info["commanded_wrench"] = self._commanded_wrench.copy()
        if self._crash is not None:
            info["termination"] = self._crash
        return info

    def _terminated(self) -> bool:
        return self._crash is not None

    def _end_of_episode(self) -> bool:
        return self.data.time >= self._duration - 0.5 * self._dt

    # -------------------------------------------------------- published
    @property
    def task_info(self) -> dict[str, Any]:
        params = self._reference_params
        rotation_s = params.rotation
        return {
            "task": "AerialPushSlide-v0",
            "paper": "papers/001 (Peric, Brunner, Bodie, Tognon, Siegwart)",
            "control_period_s": self.control_period_s,
            "physics_timestep_s": float(self.model.opt.timestep),
            "integrator": P.INTEGRATOR,
            "action_level": self.config.action_level.value,
            "action_low": self.action_space.low.tolist(),
            "action_high": self.action_space.high.tolist(),
            "action_layout": (
                "wrench: [f_a (3) N, tau_a (3) N m] in F_B about O_B"
                if self.config.action_level is ActionLevel.WRENCH
                else "actuator: rotor speeds rad/s [arm0 top, arm0 bottom, ..., arm5 bottom], tilt angles rad [arm0..arm5]"
            ),
            "gravity_m_s2": [0.0, 0.0, -P.GRAVITY_M_S2],
            "mass_kg": self._mass,
            "inertia_kg_m2": self._inertia.tolist(),
            "com_offset_m": self._com_offset.tolist(),
            "end_effector_offset_m": self._end_effector_offset.tolist(),
            "ball_radius_m": P.BALL_RADIUS_M,
            "allocation_matrix": self._allocation_matrix.tolist(),
            "arm_azimuths_rad": list(P.ARM_AZIMUTHS_RAD),
            "arm_length_m": P.ARM_LENGTH_M,
            "thrust_constant_N_per_rad2_s2": P.THRUST_CONSTANT_N_PER_RAD2_S2,
            "drag_constant_top_m": P.DRAG_CONSTANT_TOP_M,
            "drag_constant_bottom_m": P.DRAG_CONSTANT_BOTTOM_M,
            "max_rotor_speed_rad_s": P.MAX_ROTOR_SPEED_RAD_S,
            "max_rotor_thrust_N": self._max_rotor_thrust,
            "motor_time_constant_s": P.MOTOR_TIME_CONSTANT_S,
            "tilt_rate_limit_rad_s": P.TILT_RATE_LIMIT_RAD_S,
            "surface_origin_m": list(params.surface_origin_m),
            "surface_rotation": rotation_s.tolist(),
            "surface_normal": rotation_s[:, 2].tolist(),
            "force_sensor": {
                "filter_cutoff_hz": self.config.force_filter_cutoff_hz,
                "noise_std_N": self.config.force_noise_std_N,
                "convention": "force the end effector exerts on the environment, world frame, ball weight compensated",
            },
            "reference": {
                "parameters": dataclasses.asdict(params),
                "phases": list(ref.PHASES),
                "phase_boundaries_s": [list(b) for b in params.phase_boundaries_s()],
                "contact_window_s": list(params.contact_window_s),
                "force_commanded_window_s": list(params.force_commanded_window_s),
                "duration_s": self._duration,
                "attitude_quaternion": params.attitude_quaternion().tolist(),
                "samples": ref.sample_table(params, self.control_period_s),
            },
            "modes": {str(k): v for k, v in MODES.items()},
        }

    def compute_metrics(self, trajectory) -> dict[str, Any]:
        return metrics.compute_metrics(trajectory, self._reference_params)
