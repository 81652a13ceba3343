"""The true plant of an episode: where it differs from the published model, and the disturbances.

The realism layer draws the deviations (seeded, per episode; see
``options.PLANT_PARAMETERS``); this module writes them into the MuJoCo model:

* **mass, CoM, inertia** — the mass difference is added to the core body
  (frame, battery, computer) at its CoM; the core's CoM is then shifted so
  that the *composite* CoM lands on the drawn one (exact: the composite CoM
  is linear in the core's); finally the core's inertia is changed so that the
  composite inertia about the new CoM has the drawn principal moments on its
  body-axis diagonal (off-diagonal terms as they come). MuJoCo 4 caches
  constant mass-matrix entries, so the env calls ``mj_setConst`` afterwards
  (a test checks that the changed mass reaches the dynamics).
* **wall** — the true face is shifted along the published normal and yawed
  about world z through the shifted origin.
* **rotors** — each rotor's actuator gain is its true thrust constant over
  the nominal one, times ``1 - loss`` for the bottom rotor of each arm
  (coaxial loss); the motor time constants per rotor.
* **gusts** — :class:`Gusts`: piecewise-constant steps at Poisson times and
  first-order filtered noise, world-frame force at the CoM and body-frame
  torque (the paper's Delta f in F_W and Delta tau in F_B, Eq. (2d)-(2e)),
  seeded from the episode seed, updated once per control period.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import mujoco
import numpy as np


def episode_generator(entropy: int, episode: int, key: str) -> np.random.Generator:
    """An independent generator for one task-side random process of one episode."""
    sequence = np.random.SeedSequence(entropy=entropy, spawn_key=(episode, zlib.crc32(f"task:{key}".encode())))
    return np.random.default_rng(sequence)


@dataclass(frozen=True)
class Inertial:
    """Mass, CoM (body frame) and 3x3 inertia about that CoM (body axes) of a body or a subtree."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def body_inertial(model: mujoco.MjModel, body: int) -> Inertial:
    """One body's own inertial in its body frame (from MuJoCo's principal representation)."""
    rotation = np.empty(9)
    mujoco.mju_quat2Mat(rotation, model.body_iquat[body])
    rotation = rotation.reshape(3, 3)
    inertia = rotation @ np.diag(model.body_inertia[body]) @ rotation.T
    return Inertial(float(model.body_mass[body]), model.body_ipos[body].copy(), inertia)


def set_body_inertial(model: mujoco.MjModel, body: int, inertial: Inertial) -> None:
    """Write a body's mass, CoM and full inertia (as principal moments and axes)."""
    moments, axes = np.linalg.eigh(0.5 * (inertial.inertia + inertial.inertia.T))
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    a, b, c = moments
    if min(moments) <= 0 or a + b < c * (1 - 1e-9) or a + c < b * (1 - 1e-9) or b + c < a * (1 - 1e-9):
        raise ValueError(
            f"the drawn mass / CoM / inertia cannot be realised by this vehicle: body {model.body(body).name!r} "
            f"would need principal moments {np.round(moments, 5).tolist()} kg m^2 (not a rigid body: triangle "
            "inequality); reduce inertia_offset/inertia_spread or com_position_offset/com_position_spread"
        )
    quaternion = np.empty(4)
    mujoco.mju_mat2Quat(quaternion, axes.ravel())
    model.body_mass[body] = inertial.mass
    model.body_ipos[body] = inertial.com
    model.body_inertia[body] = moments
    model.body_iquat[body] = quaternion


def composite_inertial(model: mujoco.MjModel, root: int) -> Inertial:
    """Composite inertial of ``root``'s subtree at ``qpos0``, in ``root``'s frame."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    rotation = data.xmat[root].reshape(3, 3)
    origin = data.xpos[root]
    bodies = [b for b in range(model.nbody) if _in_subtree(model, b, root)]
    mass = float(sum(model.body_mass[b] for b in bodies))
    com_world = sum(model.body_mass[b] * data.xipos[b] for b in bodies) / mass
    inertia = np.zeros((3, 3))
    for b in bodies:
        frame = data.ximat[b].reshape(3, 3)
        part = frame @ np.diag(model.body_inertia[b]) @ frame.T
        d = data.xipos[b] - com_world
        inertia += part + model.body_mass[b] * (d @ d * np.eye(3) - np.outer(d, d))
    return Inertial(mass, rotation.T @ (com_world - origin), rotation.T @ inertia @ rotation)


def _in_subtree(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = model.body_parentid[body]
    return root == 0


def apply_vehicle_inertial(
    model: mujoco.MjModel,
    core_body: int,
    root_body: int,
    nominal_core: Inertial,
    nominal_composite: Inertial,
    mass: float,
    com: np.ndarray,
    principal_moments: np.ndarray,
) -> Inertial:
    """Change the core body so that the composite has ``mass``, ``com`` and diagonal ``principal_moments``.

    Returns the composite inertial as MuJoCo now has it. The caller runs ``mj_setConst``.
    """
    added = mass - nominal_composite.mass
    core_mass = nominal_core.mass + added
    if core_mass <= 0:
        raise ValueError(f"drawn vehicle mass {mass:.4g} kg leaves a non-positive core mass")
    shift = (mass * np.asarray(com) - nominal_composite.mass * nominal_composite.com - added * nominal_core.com) / core_mass
    core_com = nominal_core.com + shift
    # first pass: new mass and CoM with the nominal core inertia
    set_body_inertial(model, core_body, Inertial(core_mass, core_com, nominal_core.inertia))
    current = composite_inertial(model, root_body)
    correction = np.diag(np.asarray(principal_moments, dtype=float) - np.diag(current.inertia))
    set_body_inertial(model, core_body, Inertial(core_mass, core_com, nominal_core.inertia + correction))
    return composite_inertial(model, root_body)


def rotate_about_z(rotation: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ rotation


class Gusts:
    """Seeded gust process: steps at Poisson times plus first-order filtered noise.

    ``sample()`` advances one control period and returns (force in the world
    frame [N], torque in the body frame [N m]); the noise is an
    Ornstein-Uhlenbeck process with stationary standard deviation ``std`` and
    corner frequency ``cutoff``: ``x <- phi x + std sqrt(1 - phi^2) xi``,
    ``phi = exp(-2 pi f_c T)``, started in its stationary distribution.
    """

    def __init__(self, config, period_s: float, entropy: int, episode: int) -> None:
        self.period = period_s
        self.force_step = float(config.gust_force_step_N or 0.0)
        self.torque_step = float(config.gust_torque_step_N_m or 0.0)
        self.interval = float(config.gust_step_interval_s or 2.0)
        self.force_std = float(config.gust_force_noise_std_N or 0.0)
        self.torque_std = float(config.gust_torque_noise_std_N_m or 0.0)
        cutoff = float(config.gust_noise_cutoff_hz or 1.0)
        self.phi = math.exp(-2.0 * math.pi * cutoff * period_s)
        self.innovation = math.sqrt(1.0 - self.phi * self.phi)
        self.active = any(v > 0 for v in (self.force_step, self.torque_step, self.force_std, self.torque_std))
        self.step_rng = episode_generator(entropy, episode, "gust_steps")
        self.noise_rng = episode_generator(entropy, episode, "gust_noise")
        self.time = 0.0
        self.step_force = np.zeros(3)
        self.step_torque = np.zeros(3)
        self.next_step = self.step_rng.exponential(self.interval)
        self.noise_force = self.force_std * self.noise_rng.standard_normal(3)
        self.noise_torque = self.torque_std * self.noise_rng.standard_normal(3)

    def sample(self) -> tuple[np.ndarray, np.ndarray]:
        if self.force_step > 0 or self.torque_step > 0:
            while self.time >= self.next_step:
                self.step_force = self.force_step * self.step_rng.uniform(-1.0, 1.0, 3)
                self.step_torque = self.torque_step * self.step_rng.uniform(-1.0, 1.0, 3)
                self.next_step += self.step_rng.exponential(self.interval)
        force = self.step_force + self.noise_force
        torque = self.step_torque + self.noise_torque
        if self.force_std > 0:
            self.noise_force = self.phi * self.noise_force + self.force_std * self.innovation * self.noise_rng.standard_normal(3)
        if self.torque_std > 0:
            self.noise_torque = self.phi * self.noise_torque + self.torque_std * self.innovation * self.noise_rng.standard_normal(3)
        self.time += self.period
        return force, torque
