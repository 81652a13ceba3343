"""CLI ``pvfc_lqr``: the three nested loops of papers/002 (Fig. 1) for the Panda-human tasks.

Each control period (1 kHz), from the observation only:

1. **Robust LQR** (outer, :mod:`setpoint_law`, :mod:`riccati`): on each LQR axis the
   impedance setpoint ``x^d`` is deformed by the shipped reading of (33),
   ``x^d = x_origin - b^T S [x_dot_c, x_c - x_origin, int (F^d - F_h) dt]``, with S
   from the closed-form robust Riccati solution for this axis's K_t, D_t,
   q3 and the task's nominal human stiffness K_h (``task_info``).
2. **Cartesian impedance** (middle, :mod:`impedance`): (19)-(20) driven by the
   measured interaction wrench, giving the compliant frame's pose and twist;
   (21) maps it to q^d, q_dot^d, q_ddot^d through the damped pseudo-inverse.
3. **PVFC** (inner, :mod:`pvfc`): (3)-(18) track the joint reference; M(q) and
   C(q, q_dot) come from the controller's own MuJoCo model of the *nominal*
   robot (``task_info["nominal_robot_mjcf"]``), computed once per step.

The action is the PVFC torque, clipped to ``task_info["torque_limits_N_m"]``
(the flywheel pays for the torque actually sent). Gravity and friction are the
task's low-level layer (``task_info["gravity_compensated"]``).

Which axes have the LQR (``lqr_axes="auto"``): z alone when the task declares
virtual walls along z (the guidance task, Sec. 4.1: "the proposed control
approach ... activated along z"), x, y, z otherwise (the assembly task, Sec. 5:
one parameter set for all translational DoFs). Axes without it hold their
initial position with K = 1500 N/m, zeta = 1 (Sec. 4.4.2). The tuned parameters
(K_t, zeta_t, q3; Sec. 4.4.4) apply to every LQR axis. Untuned defaults: K_t =
1500 N/m and zeta_t = 1 (the x, y values of Sec. 4.4.2) and q3 = 1.

Virtual walls known from ``task_info`` bound the LQR setpoint (Remark 4: a
constraint on the task space); the force-error integral stops winding up
while the setpoint is held at a wall. Rendering the walls is the task's job.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from interaction_bench.controller import ControllerBase
from interaction_bench.controllers.panda import fast
from interaction_bench.controllers.panda.impedance import (
    CartesianImpedance,
    ImpedanceParameters,
    JointReference,
    JointReferenceParameters,
)
from interaction_bench.controllers.panda.pvfc import (
    PAPER_FIELD_GAINS,
    PassiveVelocityFieldController,
    PvfcParameters,
)
from interaction_bench.controllers.panda.riccati import (
    PAPER_BETA,
    PAPER_Q1,
    PAPER_Q2,
    TUNED_DAMPING_RATIO_RANGE,
    TUNED_Q3_RANGE,
    TUNED_STIFFNESS_RANGE_N_PER_M,
    damping_from_ratio,
)
from interaction_bench.controllers.panda.rigid_body import RigidBodyModel
from interaction_bench.controllers.panda.setpoint_law import RobustLqrSetpoint
from interaction_bench.options import ControllerOptions, option, require

LOGGER = logging.getLogger("interaction_bench.pvfc_lqr")
SOURCE = "papers/002"
AXES = "xyz"


@dataclasses.dataclass(frozen=True)
class PvfcLqrOptions(ControllerOptions):
    # ---- tuned by GLISp (Sec. 4.4.4), on every LQR axis ----
    stiffness_N_per_m: float = option(1500.0, unit="N/m", low=10.0, high=1e4, doc="K_t of the LQR axes (tuning range [250, 1500])", source=f"{SOURCE} Sec. 4.4.4; default = K_t,x/y of Sec. 4.4.2")
    damping_ratio: float = option(1.0, low=0.05, high=10.0, doc="zeta_t of the LQR axes, D = 2 zeta sqrt(K M) (tuning range [0.4, 2])", source=f"{SOURCE} Sec. 4.4.4; default = zeta_t,x/y of Sec. 4.4.2")
    q3: float = option(1.0, low=1e-4, high=1e3, doc="LQR weight on the force-error state (tuning range [0.02, 10]); untuned default 1 (this project's choice)", source=f"{SOURCE} Eq. (28), Sec. 4.4.4")
    # ---- impedance (Sec. 4.4.2) ----
    mass_kg: float = option(10.0, unit="kg", low=0.1, high=1e3, doc="M_t, translational impedance mass (all axes)", source=f"{SOURCE} Sec. 4.4.2")
    lateral_stiffness_N_per_m: float = option(1500.0, unit="N/m", low=10.0, high=1e4, doc="K_t of the axes without LQR", source=f"{SOURCE} Sec. 4.4.2")
    lateral_damping_ratio: float = option(1.0, low=0.05, high=10.0, doc="zeta_t of the axes without LQR", source=f"{SOURCE} Sec. 4.4.2")
    rotational_stiffness_N_m_per_rad: float = option(100.0, unit="N m/rad", low=1.0, high=1e4, doc="K_r (all rotational axes)", source=f"{SOURCE} Sec. 4.4.2")
    rotational_damping_ratio: float = option(0.75, low=0.05, high=10.0, doc="zeta_r", source=f"{SOURCE} Sec. 4.4.2")
    rotational_inertia_kg_m2: float = option(10.0, unit="kg m^2", low=0.01, high=1e3, doc="M_r", source=f"{SOURCE} Sec. 4.4.2")
    # ---- LQR (Sec. 4.4.3) ----
    lqr_axes: str = option("auto", choices=("auto", "z", "xyz", "none"), doc="axes with the setpoint-deforming LQR; auto: z with z-walls, else xyz", source=f"{SOURCE} Sec. 4.1, 5.1")
    q1: float = option(PAPER_Q1, low=0.0, high=1e3, doc="LQR weight on x_dot", source=f"{SOURCE} Sec. 4.4.3")
    q2: float = option(PAPER_Q2, low=0.0, high=1e3, doc="LQR weight on x", source=f"{SOURCE} Sec. 4.4.3")
    beta: float = option(PAPER_BETA, low=0.0, high=1.0, doc="beta_u of the robust Riccati equation (30)", source=f"{SOURCE} Sec. 4.4.3")
    stiffness_uncertainty_fraction: float = option(0.5, low=-0.9, high=0.9, doc="U_Kh / K_h in A(U) (27) and F_u (31); the paper's +-0.5 (the sign picks the design corner)", source=f"{SOURCE} Sec. 4.4.3")
    lqr_force_limit_N: float | None = option(None, unit="N", low=0.0, low_open=True, high=1e4, doc="clip the force error the LQR integrates to +-this (per axis) before (33); None = the paper (the whole measured force, contact impacts included). A change of method for rigid contact (gear task): see docs/panda_results.md", source="this project (docs/panda_results.md, Contact)")
    respect_virtual_walls: bool = option(True, doc="bound the LQR setpoint by task_info's virtual walls (with anti-windup)", source=f"{SOURCE} Remark 4")
    # ---- PVFC (Sec. 4.4.1) ----
    total_energy_J: float = option(10.0, unit="J", low=0.6, high=1e4, doc="E_bar, kinetic energy of the augmented system", source=f"{SOURCE} Sec. 4.4.1")
    flywheel_mass: float = option(1.0, unit="kg", low=1e-3, high=1e3, doc="M_f", source=f"{SOURCE} Sec. 4.4.1")
    feedback_gain: float = option(1.0, unit="1/(J s)", low=0.0, high=1e3, low_open=True, doc="gamma of (16)", source=f"{SOURCE} Sec. 4.4.1")
    field_gains: tuple[float, ...] = option(PAPER_FIELD_GAINS, unit="1/s", low=0.0, high=1e4, low_open=True, length=7, doc="h of (7)", source=f"{SOURCE} Sec. 4.4.1")
    energy_kp_per_s: float = option(5.0, unit="1/s", low=0.0, high=1e3, doc="energy PI proportional gain (power = kp e + ki int e); the paper gives none", source="this project")
    energy_ki_per_s2: float = option(5.0, unit="1/s^2", low=0.0, high=1e3, doc="energy PI integral gain", source="this project")
    energy_budget_J: float = option(10.0, unit="J", low=0.0, high=1e4, doc="net energy the PI loop may inject (passivity budget, c^2 of (2))", source=f"{SOURCE} Eq. (2); this project")
    # ---- joint reference (21) ----
    clik_gain_per_s: float = option(50.0, unit="1/s", low=0.0, high=1e3, doc="closed-loop IK gain added to (21) (drift-free q^d)", source="this project")
    nullspace_gain_per_s: float = option(1.0, unit="1/s", low=0.0, high=100.0, doc="null-space pull of q^d to the start posture", source="this project")
    pseudo_inverse_damping: float = option(0.01, low=0.0, high=1.0, doc="lambda of J^T (J J^T + lambda^2 I)^-1", source="this project")
    # ---- implementation ----
    fast_path: bool = option(True, doc="run the compiled (numba) control step when numba is installed; equal to the reference (numpy) path to rounding (tests/test_panda_controller_fast.py)", source="this project (controllers/panda/fast.py)")

    def validate(self) -> None:
        require(self.energy_budget_J <= 1e4, "energy_budget_J too large")


def tuned_parameter_bounds() -> tuple[np.ndarray, np.ndarray]:
    """The GLISp box of Sec. 4.4.4: (K_t [N/m], zeta_t, q3)."""
    lower = np.array([TUNED_STIFFNESS_RANGE_N_PER_M[0], TUNED_DAMPING_RATIO_RANGE[0], TUNED_Q3_RANGE[0]])
    upper = np.array([TUNED_STIFFNESS_RANGE_N_PER_M[1], TUNED_DAMPING_RATIO_RANGE[1], TUNED_Q3_RANGE[1]])
    return lower, upper


TUNED_OPTION_NAMES = ("stiffness_N_per_m", "damping_ratio", "q3")


class PvfcLqrController(ControllerBase):
    """PVFC + Cartesian impedance + robust LQR (papers/002 Sec. 2)."""

    name = "pvfc_lqr"
    options_class = PvfcLqrOptions
    #: the options GLISp tunes and their box (papers/002 Sec. 4.4.4)
    tuning_parameters = {
        "stiffness_N_per_m": TUNED_STIFFNESS_RANGE_N_PER_M,
        "damping_ratio": TUNED_DAMPING_RATIO_RANGE,
        "q3": TUNED_Q3_RANGE,
    }

    def __init__(self, **options: Any) -> None:
        self.options = PvfcLqrOptions().updated(options)
        self._model_key = None
        self.robot: RigidBodyModel | None = None
        self._fast: fast.FastState | None = None
        self._fast_dirty = False

    # The loops' state objects. With the compiled path the state lives in flat arrays
    # (:class:`fast.FastState`); reading one of these brings the objects up to date.
    def _synced(self, name: str):
        if self._fast_dirty:
            self._fast.store(self)
            self._fast_dirty = False
        return getattr(self, name)

    impedance = property(lambda self: self._synced("_impedance"), doc="the middle loop (19)-(20)")
    reference = property(lambda self: self._synced("_reference"), doc="the joint reference (21)")
    pvfc = property(lambda self: self._synced("_pvfc"), doc="the inner loop (3)-(18)")
    laws = property(lambda self: self._synced("_laws"), doc="the LQR setpoint law (33) per LQR axis")
    setpoint = property(lambda self: self._synced("_setpoint"), doc="the impedance setpoint x^d [m]")
    clipped_steps = property(lambda self: self._synced("_clipped_steps"))
    max_tracking_error_rad = property(lambda self: self._synced("_max_tracking_error_rad"))
    last_torque = property(lambda self: self._synced("_last_torque"))

    # -------------------------------------------------------------- reset
    def reset(self, task_info: Mapping[str, Any]) -> None:
        o = self.options
        self.task_info = dict(task_info)
        self.dt = float(task_info["control_period_s"])
        key = (task_info["nominal_robot_mjcf"], tuple(task_info["joint_names"]), task_info["end_effector_site"])
        if key != self._model_key:  # the nominal model is parsed once per task, not per episode
            self.robot = RigidBodyModel(key[0], key[1], key[2])
            self._model_key = key
        limits = np.asarray(task_info["torque_limits_N_m"], dtype=float)
        self.torque_limits = limits
        position_limits = task_info.get("joint_position_limits_rad")
        lower = upper = None
        if position_limits is not None:
            lower = np.asarray(position_limits[0], dtype=float) + 0.01
            upper = np.asarray(position_limits[1], dtype=float) - 0.01
        self._reference = JointReference(
            self.robot,
            JointReferenceParameters(o.clik_gain_per_s, o.pseudo_inverse_damping, o.nullspace_gain_per_s),
            lower, upper,
        )
        walls = task_info.get("virtual_walls")
        axes = o.lqr_axes
        if axes == "auto":
            axes = "z" if walls and walls.get("axis") == "z" else "xyz"
        self.lqr_axis_indices = [] if axes == "none" else [AXES.index(a) for a in axes]
        stiffness = [o.lateral_stiffness_N_per_m] * 3
        damping_ratio = [o.lateral_damping_ratio] * 3
        for i in self.lqr_axis_indices:
            stiffness[i] = o.stiffness_N_per_m
            damping_ratio[i] = o.damping_ratio
        self._impedance = CartesianImpedance(ImpedanceParameters(
            translational_mass_kg=(o.mass_kg,) * 3,
            translational_stiffness_N_per_m=tuple(stiffness),
            translational_damping_ratio=tuple(damping_ratio),
            rotational_inertia_kg_m2=(o.rotational_inertia_kg_m2,) * 3,
            rotational_stiffness_N_m_per_rad=(o.rotational_stiffness_N_m_per_rad,) * 3,
            rotational_damping_ratio=(o.rotational_damping_ratio,) * 3,
        ))
        human_stiffness = np.asarray(task_info["human_stiffness_nominal_N_per_m"], dtype=float)
        self._laws = {}
        for i in self.lqr_axis_indices:
            self._laws[i] = RobustLqrSetpoint(
                o.mass_kg, damping_from_ratio(o.mass_kg, o.stiffness_N_per_m, o.damping_ratio), o.stiffness_N_per_m,
                human_stiffness[i], o.stiffness_uncertainty_fraction * human_stiffness[i], o.q1, o.q2, o.q3, o.beta,
                force_error_limit_N=o.lqr_force_limit_N,
            )
        self.wall_axis = None
        if o.respect_virtual_walls and walls:
            self.wall_axis = AXES.index(walls["axis"])
            self.wall_bounds = (float(walls["lower_m"]), float(walls["upper_m"]))
        self._pvfc = PassiveVelocityFieldController(
            PvfcParameters(
                total_energy_J=o.total_energy_J, flywheel_mass=o.flywheel_mass, feedback_gain=o.feedback_gain,
                field_gains=tuple(o.field_gains), energy_kp_per_s=o.energy_kp_per_s,
                energy_ki_per_s2=o.energy_ki_per_s2, energy_budget_J=o.energy_budget_J,
            ),
            self.robot.n,
        )
        self._started = False
        self._clipped_steps = 0
        self._max_tracking_error_rad = 0.0
        self._setpoint = np.zeros(3)
        self._last_torque = np.zeros(self.robot.n)
        self._torque_demand_ratio = 0.0
        use_fast = o.fast_path and fast.AVAILABLE and self.robot.n == fast.N and self.robot.all_dofs
        if o.fast_path and not fast.AVAILABLE and not PvfcLqrController._warned_no_numba:
            LOGGER.warning("numba is not installed: pvfc_lqr runs its reference (numpy) path")
            PvfcLqrController._warned_no_numba = True
        self._fast = fast.FastState() if use_fast else None
        self._fast_dirty = False

    _warned_no_numba = False
    _zero3 = np.zeros(3)

    def _start(self, q: np.ndarray, q_dot: np.ndarray) -> None:
        position, rotation = self._reference.reset(q)
        self._impedance.reset(position, rotation)
        self.initial_position = position.copy()
        self._setpoint = position.copy()
        for i, law in self._laws.items():
            law.reset(position[i])
        self.robot.update(q, q_dot)
        self._pvfc.reset_fictitious(self.robot.mass_matrix, q_dot)
        self._started = True
        if self._fast is not None:
            self._fast.load(self)

    # ---------------------------------------------------------------- act
    def act(self, observation: Mapping[str, Any], info: Mapping[str, Any]) -> np.ndarray:
        if self._fast is not None:
            return self._act_fast(observation)
        return self._act_reference(observation)

    def _act_fast(self, observation: Mapping[str, Any]) -> np.ndarray:
        """The compiled step (:mod:`fast`): the same math as :meth:`_act_reference`."""
        q = np.asarray(observation["joint_position_rad"], dtype=float)
        q_dot = np.asarray(observation["joint_velocity_rad_s"], dtype=float)
        force = np.asarray(observation["interaction_force_N"], dtype=float)
        torque_measured = observation.get("interaction_torque_N_m")
        torque_measured = self._zero3 if torque_measured is None else np.asarray(torque_measured, dtype=float)
        if not math.isfinite(float(q.sum() + q_dot.sum())):
            raise ValueError("pvfc_lqr: non-finite observation")
        if not self._started:
            if not math.isfinite(float(force.sum() + torque_measured.sum())):
                raise ValueError("pvfc_lqr: non-finite observation")
            self._start(q, q_dot)
        state = self._fast
        s, p, c = state.s, state.p, state.c
        if fast.outer_middle(s, p, c, force, torque_measured) != 0:
            raise ValueError("pvfc_lqr: non-finite observation")
        robot = self.robot
        robot.site_pose_and_jacobian_into(s[fast.S_Q : fast.S_Q + fast.N], state.site_position, state.site_rotation,
                                          state.jacobian)
        robot.update(q, q_dot)
        mass_matrix = robot.mass_matrix
        status = fast.reference_field(s, p, c, q, q_dot, mass_matrix, state.site_position, state.site_rotation,
                                      state.jacobian)
        if status == 2:
            raise FloatingPointError("PVFC velocity field is not finite")
        if status == 3:
            raise np.linalg.LinAlgError("Singular matrix")
        robot.coriolis_times_into(state.field, state.coriolis_field)
        fast.pvfc_finish(s, p, c, q, q_dot, mass_matrix, state.coriolis_field)
        self._fast_dirty = True
        return state.torque.copy()

    def _act_reference(self, observation: Mapping[str, Any]) -> np.ndarray:
        """The readable step: LQR, impedance, joint reference, PVFC (the modules' own code)."""
        q = np.asarray(observation["joint_position_rad"], dtype=float)
        q_dot = np.asarray(observation["joint_velocity_rad_s"], dtype=float)
        force = np.asarray(observation["interaction_force_N"], dtype=float)
        torque_measured = np.asarray(observation.get("interaction_torque_N_m", np.zeros(3)), dtype=float)
        if not math.isfinite(float(q.sum() + q_dot.sum() + force.sum() + torque_measured.sum())):  # a NaN or inf anywhere propagates
            raise ValueError("pvfc_lqr: non-finite observation")
        if not self._started:
            self._start(q, q_dot)
        dt = self.dt
        impedance = self._impedance
        # 1. outer loop: the LQR deforms the impedance setpoint
        setpoint = self.initial_position.copy()
        for i, law in self._laws.items():
            value = law.update(impedance.position[i], impedance.velocity[i], force[i], dt)
            if i == self.wall_axis:
                lower, upper = self.wall_bounds
                if value < lower or value > upper:  # held at a wall: back-calculate the integral (no wind-up)
                    value = min(max(value, lower), upper)
                    law.hold_output(value, impedance.position[i], impedance.velocity[i])
            setpoint[i] = value
        self._setpoint = setpoint
        # 2. middle loop: impedance dynamics and the joint reference (21)
        impedance.step(force, torque_measured, setpoint, dt)
        reference = self._reference
        reference.step(impedance.position, impedance.rotation, impedance.twist, dt)
        # 3. inner loop: PVFC on the nominal model's M(q), C(q, q_dot)
        robot = self.robot
        robot.update(q, q_dot)
        torque = self._pvfc.torque(q, q_dot, robot.mass_matrix, robot.coriolis_times,
                                  reference.q, reference.q_dot, reference.q_ddot, dt)
        limits = self.torque_limits
        self._torque_demand_ratio = float(np.max(np.abs(torque) / limits))
        if np.any(np.abs(torque) > limits):
            self._clipped_steps += 1
            torque = np.minimum(np.maximum(torque, -limits), limits)
            self._pvfc.set_applied_torque(torque)
        error = float(np.max(np.abs(q - reference.q)))
        if error > self._max_tracking_error_rad:
            self._max_tracking_error_rad = error
        self._last_torque = torque
        return torque

    # ------------------------------------------------------- diagnostics
    def diagnostics(self) -> Mapping[str, Any]:
        state = self._fast
        if state is not None and self._started:  # every step: read the flat state, no sync
            st = state.s
            return {
                "setpoint_m": st[fast.S_SETPOINT : fast.S_SETPOINT + 3],
                "compliant_position_m": st[fast.S_POS : fast.S_POS + 3],
                "joint_reference_rad": st[fast.S_Q : fast.S_Q + fast.N],
                "pvfc_energy_J": float(st[fast.S_LAST_ENERGY]),
                "pvfc_injected_energy_J": float(st[fast.S_INJECTED]),
                "pvfc_energy_saturated": float(st[fast.S_LAST_SATURATED]),
                "pvfc_flywheel_energy_J": float(st[fast.S_FLYWHEEL_ENERGY]),
                "torque_demand_over_limit": float(st[fast.S_LAST_DEMAND_RATIO]),
            }
        last = self._pvfc.last
        return {
            "setpoint_m": self._setpoint,
            "compliant_position_m": self._impedance.position,
            "joint_reference_rad": self._reference.q,
            "pvfc_energy_J": last.get("energy_J", math.nan),
            "pvfc_injected_energy_J": last.get("injected_energy_J", math.nan),
            "pvfc_energy_saturated": last.get("energy_saturated", 0.0),
            "pvfc_flywheel_energy_J": self._pvfc.flywheel_energy_J,
            "torque_demand_over_limit": self._torque_demand_ratio,
        }

    def episode_metrics(self) -> Mapping[str, Any]:
        self._synced("_pvfc")
        return {
            "riccati_gain": {AXES[i]: law.gain.tolist() for i, law in self._laws.items()},
            "lqr_axes": "".join(AXES[i] for i in self.lqr_axis_indices),
            "pvfc_saturated_steps": self._pvfc.saturated_steps,
            "pvfc_flywheel_empty_steps": self._pvfc.empty_steps,
            "pvfc_budget_limited_steps": self._pvfc.budget_limited_steps,
            "pvfc_injected_energy_J": self._pvfc.injected_energy_J,
            "torque_clipped_steps": self._clipped_steps,
            "lqr_force_limited_steps": {AXES[i]: law.limited_steps for i, law in self._laws.items()},
            "max_joint_tracking_error_rad": self._max_tracking_error_rad,
        }
