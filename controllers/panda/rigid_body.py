"""The controller's own rigid-body model of the robot, built from the nominal MJCF.

The controller never sees the task's MjModel: it builds one from
``task_info["nominal_robot_mjcf"]`` with gravity switched off
(the task's low-level layer compensates gravity and friction, papers/002 Eq. (1)),
and computes from the *measured* q, q_dot, once per control step:

* ``mass_matrix``: M(q) (mj_crb + mj_fullM),
* ``coriolis_times(v)``: C(q, q_dot) v with the Christoffel-symbol C (the one with
  M_dot - 2C skew-symmetric). MuJoCo's RNE gives the quadratic form
  c(v) = C(q, v) v; C(q, a) b is symmetric in (a, b), so by polarization
  ``C(q, q_dot) v = [c(q_dot + v) - c(q_dot - v)] / 4``,
* ``jacobian(q)``: the 6 x n site Jacobian (translation; rotation, world frame) and
  the site pose, at any configuration (a second MjData, for the joint reference).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np


class RigidBodyModel:
    """M(q), C(q, q_dot) v and site kinematics of a fixed-base arm (no gravity)."""

    def __init__(self, mjcf: str | mujoco.MjModel, joint_names: Sequence[str] | None = None, site_name: str | None = None):
        model = mujoco.MjModel.from_xml_string(mjcf) if isinstance(mjcf, str) else mjcf
        model.opt.gravity[:] = 0.0  # gravity is compensated by the task's low-level layer
        self.model = model
        self.data = mujoco.MjData(model)
        self.kinematics_data = mujoco.MjData(model)
        if joint_names is None:
            joint_ids = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
        else:
            joint_ids = []
            for name in joint_names:
                joint_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
                if joint_id < 0:
                    raise ValueError(f"joint {name!r} not in the nominal robot model")
                joint_ids.append(joint_id)
        self.qpos_index = np.array([model.jnt_qposadr[j] for j in joint_ids])
        self.dof_index = np.array([model.jnt_dofadr[j] for j in joint_ids])
        self.n = len(joint_ids)
        self._all_dofs = (self.n == model.nv == model.nq and np.array_equal(self.dof_index, np.arange(model.nv))
                           and np.array_equal(self.qpos_index, np.arange(model.nq)))
        self.site_id = -1
        if site_name is not None:
            self.site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site_name)
            if self.site_id < 0:
                raise ValueError(f"site {site_name!r} not in the nominal robot model")
        self._full_mass = np.zeros((model.nv, model.nv))
        self.mass_matrix = np.zeros((self.n, self.n))
        self._bias = np.zeros(model.nv)
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        self.velocity = np.zeros(self.n)
        self._plus = np.zeros(model.nv)
        self._minus = np.zeros(model.nv)
        self._bias_minus = np.zeros(model.nv)

    @property
    def all_dofs(self) -> bool:
        """The model's dofs are exactly the controlled joints, in order (the buffer-filling methods need it)."""
        return self._all_dofs

    # ---------------------------------------------------------------- dynamics
    def update(self, q: np.ndarray, q_dot: np.ndarray) -> None:
        """Set the measured state; compute M(q) (shared by everything of this step)."""
        data = self.data
        data.qpos[self.qpos_index] = q
        data.qvel[:] = 0.0
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)
        mujoco.mj_crb(self.model, data)
        mujoco.mj_fullM(self.model, data, self._full_mass)
        if self._all_dofs:
            self.mass_matrix[:] = self._full_mass
        else:
            self.mass_matrix[:] = self._full_mass[np.ix_(self.dof_index, self.dof_index)]
        self.velocity[:] = q_dot

    def _quadratic(self, v: np.ndarray) -> np.ndarray:
        """c(v) = C(q, v) v (RNE without acceleration and gravity)."""
        data = self.data
        data.qvel[self.dof_index] = v
        mujoco.mj_comVel(self.model, data)
        mujoco.mj_rne(self.model, data, 0, self._bias)
        return self._bias[self.dof_index].copy()

    def coriolis_times(self, v: np.ndarray) -> np.ndarray:
        """C(q, q_dot) v, by polarization of the RNE quadratic form (module docstring)."""
        return 0.25 * (self._quadratic(self.velocity + v) - self._quadratic(self.velocity - v))

    def coriolis_times_into(self, v: np.ndarray, out: np.ndarray) -> None:
        """:meth:`coriolis_times` written into ``out`` (all-dof models; no temporary arrays)."""
        model, data = self.model, self.data
        np.add(self.velocity, v, out=self._plus)
        np.subtract(self.velocity, v, out=self._minus)
        data.qvel[:] = self._plus
        mujoco.mj_comVel(model, data)
        mujoco.mj_rne(model, data, 0, self._bias)
        data.qvel[:] = self._minus
        mujoco.mj_comVel(model, data)
        mujoco.mj_rne(model, data, 0, self._bias_minus)
        np.subtract(self._bias, self._bias_minus, out=out)
        out *= 0.25

    def coriolis_vector(self) -> np.ndarray:
        """C(q, q_dot) q_dot."""
        return self._quadratic(self.velocity)

    # -------------------------------------------------------------- kinematics
    def site_pose_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position (3,), rotation matrix (3, 3), Jacobian (6, n): [translation; rotation]) at q."""
        if self.site_id < 0:
            raise ValueError("no end-effector site given")
        data = self.kinematics_data
        data.qpos[self.qpos_index] = q
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)
        mujoco.mj_jacSite(self.model, data, self._jacp, self._jacr, self.site_id)
        jacobian = np.empty((6, self.n))
        jacobian[:3] = self._jacp[:, self.dof_index]
        jacobian[3:] = self._jacr[:, self.dof_index]
        return data.site_xpos[self.site_id].copy(), data.site_xmat[self.site_id].reshape(3, 3).copy(), jacobian

    def site_pose_and_jacobian_into(self, q: np.ndarray, position: np.ndarray, rotation: np.ndarray,
                                    jacobian: np.ndarray) -> None:
        """:meth:`site_pose_and_jacobian` written into the given (3,), (3, 3), (6, n) buffers (all-dof models)."""
        data = self.kinematics_data
        data.qpos[:] = q
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)
        mujoco.mj_jacSite(self.model, data, jacobian[:3], jacobian[3:], self.site_id)
        position[:] = data.site_xpos[self.site_id]
        rotation.flat[:] = data.site_xmat[self.site_id]
