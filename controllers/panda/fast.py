"""Compiled fast path of one ``pvfc_lqr`` control step (numba): the same math, fewer Python calls.

The readable reference implementation is :mod:`setpoint_law` (robust LQR, (33)),
:mod:`impedance` (19)-(21) and :mod:`pvfc` (3)-(18), driven by
:meth:`PvfcLqrController._act_reference`. This module computes the same
quantities, in the same order, in three compiled calls per control step around
the MuJoCo calls that stay in Python (M(q); C(q, q_dot) V by two RNE calls; the
site pose and Jacobian at q^d):

1. :func:`_outer_middle`: the LQR setpoint of every LQR axis (force-error limit,
   wall clamp with back-calculation) and the impedance step (translation and
   ZYX-Euler rotation);
2. :func:`_reference_field`: the joint reference (21) with CLIK, the damped
   pseudo-inverse (a 6 x 6 solve) and the null-space term, then the PVFC's
   flywheel payment, the velocity field (18) and its saturation (10);
3. :func:`_pvfc_finish`: the rest of the PVFC law (14)-(17), the capped energy PI,
   tau and the flywheel, torque clipping to the limits and the tracking error.

All state lives in a few flat arrays (:class:`FastState`; slot indices below),
so a call passes ~10 arrays. The reference objects (``controller.impedance``,
``.reference``, ``.pvfc``, ``.laws``) are brought up to date from these arrays
only when they are read (:meth:`FastState.store`). Matrix-vector products are
loops here and BLAS calls in the reference, so the two paths agree to rounding,
not bit for bit (``tests/test_panda_controller_fast.py``: every torque of a
recorded episode, replayed through both, within 1e-9 N m).

numba is optional: :data:`AVAILABLE` is False without it and the controller runs
the reference path (``fast_path`` option). Compilation is cached on disk
(``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np

from interaction_bench.compiled import numba  # None without numba or with INTERACTION_BENCH_NO_NUMBA=1

AVAILABLE = numba is not None

N = 7  # joints

# ---- float state ``s`` (slots) ----
S_SETPOINT = 0  # 3: the impedance setpoint x^d
S_POS = 3  # 3: compliant frame position
S_VEL = 6  # 3
S_ACC = 9  # 3
S_ANG = 12  # 3: phi_cd (roll, pitch, yaw)
S_RATE = 15  # 3: phi_cd_dot
S_ROT = 18  # 9: compliant frame rotation (row major)
S_OMEGA = 27  # 3: compliant frame angular velocity (world)
S_RATEM = 30  # 9: S_omega(phi) (row major)
S_TROT = 39  # 9: target rotation (row major)
S_INTEGRAL = 48  # 3: LQR force-error integral per axis
S_Q = 51  # 7: q^d
S_QD = 58  # 7: q_dot^d
S_QDD = 65  # 7: q_ddot^d
S_PREV_TORQUE = 72  # 7: torque held over the last period (what the flywheel pays for)
S_PREV_Q = 79  # 7
S_TAU = 86
S_TAU_DOT = 87
S_FLYWHEEL_ENERGY = 88
S_ENERGY_INTEGRAL = 89
S_INJECTED = 90
S_HAS_PREVIOUS = 91  # 1.0 once a torque has been held
S_MAX_ERROR = 92
# PVFC's ``last`` values
S_LAST_ENERGY = 93
S_LAST_ENERGY_ERROR = 94
S_LAST_SATURATED = 95
S_LAST_LIMITED = 96
S_LAST_FLYWHEEL_SPEED = 97
S_LAST_EMPTY = 98
S_LAST_POWER_BALANCE = 99
# work slots between the kernels
S_FIELD = 100  # 8: V (n + 1), after saturation
S_SCALE = 108
S_FLYWHEEL_FIELD = 109  # V_f
S_FLYWHEEL_SPEED = 110  # q_f_dot at the start of the step
S_SATURATED = 111
S_TORQUE = 112  # 7: the action
S_LAST_DEMAND_RATIO = 119  # max_j |mu_j| / limit_j before clipping (> 1: clipped)
S_SIZE = 120

# ---- float parameters ``p`` (slots) ----
P_DT = 0
P_INITIAL = 1  # 3: position at start (the setpoint of axes without LQR)
P_MASS = 4  # 3
P_STIFFNESS = 7  # 3
P_DAMPING = 10  # 3
P_INERTIA = 13  # 3
P_ROT_STIFFNESS = 16  # 3
P_ROT_DAMPING = 19  # 3
P_LQR_ACTIVE = 22  # 3: 1.0 on LQR axes
P_ORIGIN = 25  # 3
P_G1 = 28  # 3
P_G2 = 31  # 3
P_G3 = 34  # 3
P_DESIRED = 37  # 3
P_LIMIT = 40  # 3: force-error limit (inf: none)
P_WALL_AXIS = 43  # -1 or 0..2
P_WALL_LOWER = 44
P_WALL_UPPER = 45
P_CLIK = 46
P_PINV_DAMPING = 47
P_NULLSPACE = 48
P_HAS_JOINT_LIMITS = 49
P_JOINT_LOWER = 50  # 7
P_JOINT_UPPER = 57  # 7
P_POSTURE = 64  # 7
P_FIELD_GAINS = 71  # 7
P_TOTAL_ENERGY = 78
P_FLYWHEEL_MASS = 79
P_FEEDBACK_GAIN = 80
P_KP = 81
P_KI = 82
P_BUDGET = 83
P_MARGIN = 84
P_TORQUE_LIMITS = 85  # 7
P_SIZE = 92

# ---- integer counters ``c`` ----
C_LIMITED = 0  # 3: per-axis force-error-limited steps
C_SATURATED = 3
C_BUDGET_LIMITED = 4
C_EMPTY = 5
C_CLIPPED = 6
C_SIZE = 7


def _njit(function):
    if numba is None:
        return None
    return numba.njit(cache=True, nogil=True, fastmath=False)(function)


# --------------------------------------------------------------- kernel 1
def _outer_middle(s, p, c, force, torque):
    """LQR setpoint (33, shipped reading) and impedance step (19)-(20). Returns 1 if an input is not finite."""
    for k in range(3):
        if not (math.isfinite(force[k]) and math.isfinite(torque[k])):
            return 1
    dt = p[P_DT]
    wall = int(p[P_WALL_AXIS])
    for i in range(3):
        value = p[P_INITIAL + i]
        if p[P_LQR_ACTIVE + i] != 0.0:
            position = s[S_POS + i]
            velocity = s[S_VEL + i]
            origin = p[P_ORIGIN + i]
            error = p[P_DESIRED + i] - force[i]
            limit = p[P_LIMIT + i]
            if not (-limit <= error <= limit):
                error = limit if error > limit else -limit
                c[C_LIMITED + i] += 1
            s[S_INTEGRAL + i] += error * dt
            g1, g2, g3 = p[P_G1 + i], p[P_G2 + i], p[P_G3 + i]
            value = origin - (g1 * velocity + g2 * (position - origin) + g3 * s[S_INTEGRAL + i])
            if i == wall:
                lower, upper = p[P_WALL_LOWER], p[P_WALL_UPPER]
                if value < lower or value > upper:
                    value = min(max(value, lower), upper)
                    s[S_INTEGRAL + i] = (origin - value - g1 * velocity - g2 * (position - origin)) / g3
        s[S_SETPOINT + i] = value
    # translational impedance: M x_ddot = -D x_dot - K (x - x^d) + f_h
    for i in range(3):
        acceleration = (-p[P_DAMPING + i] * s[S_VEL + i] - p[P_STIFFNESS + i] * (s[S_POS + i] - s[S_SETPOINT + i])
                        + force[i]) / p[P_MASS + i]
        s[S_ACC + i] = acceleration
        s[S_VEL + i] = s[S_VEL + i] + acceleration * dt
        s[S_POS + i] = s[S_POS + i] + s[S_VEL + i] * dt
    # rotational impedance: phi_ddot = M^-1 (-D phi_dot - K phi + S_omega^T R_d^T mu)
    torque_target = np.empty(3)
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += s[S_TROT + 3 * k + i] * torque[k]
        torque_target[i] = acc
    for i in range(3):
        projected = 0.0
        for k in range(3):
            projected += s[S_RATEM + 3 * k + i] * torque_target[k]
        angle_acceleration = (-p[P_ROT_DAMPING + i] * s[S_RATE + i] - p[P_ROT_STIFFNESS + i] * s[S_ANG + i]
                              + projected) / p[P_INERTIA + i]
        s[S_RATE + i] = s[S_RATE + i] + angle_acceleration * dt
        s[S_ANG + i] = s[S_ANG + i] + s[S_RATE + i] * dt
    roll, pitch, yaw = s[S_ANG], s[S_ANG + 1], s[S_ANG + 2]
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    rate_matrix = np.array([[cy * cp, -sy, 0.0], [sy * cp, cy, 0.0], [-sp, 0.0, 1.0]])
    euler = np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])
    for i in range(3):
        for j in range(3):
            s[S_RATEM + 3 * i + j] = rate_matrix[i, j]
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                acc += s[S_TROT + 3 * i + k] * euler[k, j]
            s[S_ROT + 3 * i + j] = acc
    omega_target = np.empty(3)
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += rate_matrix[i, k] * s[S_RATE + k]
        omega_target[i] = acc
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += s[S_TROT + 3 * i + k] * omega_target[k]
        s[S_OMEGA + i] = acc
    return 0


# --------------------------------------------------------------- kernel 2
def _reference_field(s, p, c, q, q_dot, mass_matrix, site_position, site_rotation, jacobian):
    """Joint reference (21) + CLIK + null space, then the PVFC's payment, field (18) and (10).

    ``site_*`` and ``jacobian`` are the end-effector site's pose and 6 x n Jacobian at the
    previous q^d (MuJoCo). Returns 0; 2 if the field's kinetic energy is not finite; 3 if
    J J^T + lambda^2 I is singular (lambda = 0 at a singularity).
    """
    dt = p[P_DT]
    clik = p[P_CLIK]
    # rotation_error(R_c, R_actual): axis-angle of R_c R_actual^T
    R = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                acc += s[S_ROT + 3 * i + k] * site_rotation[j, k]
            R[i, j] = acc
    ax = 0.5 * (R[2, 1] - R[1, 2])
    ay = 0.5 * (R[0, 2] - R[2, 0])
    az = 0.5 * (R[1, 0] - R[0, 1])
    norm = math.sqrt(ax * ax + ay * ay + az * az)
    cosine = max(-1.0, min(1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    if norm > 1e-12:
        angle = math.atan2(norm, cosine)
        ax, ay, az = ax * (angle / norm), ay * (angle / norm), az * (angle / norm)
    task_velocity = np.empty(6)
    for i in range(3):
        task_velocity[i] = s[S_VEL + i] + clik * (s[S_POS + i] - site_position[i])
    task_velocity[3] = s[S_OMEGA] + clik * ax
    task_velocity[4] = s[S_OMEGA + 1] + clik * ay
    task_velocity[5] = s[S_OMEGA + 2] + clik * az
    # q_dot = psi + J^T (J J^T + lambda^2 I)^-1 (v - J psi)
    posture_velocity = np.empty(N)
    for j in range(N):
        posture_velocity[j] = p[P_NULLSPACE] * (p[P_POSTURE + j] - s[S_Q + j])
    gram = np.empty((6, 6))
    for i in range(6):
        for k in range(6):
            acc = 0.0
            for j in range(N):
                acc += jacobian[i, j] * jacobian[k, j]
            gram[i, k] = acc
        gram[i, i] += p[P_PINV_DAMPING] ** 2
    rhs = np.empty(6)
    for i in range(6):
        acc = 0.0
        for j in range(N):
            acc += jacobian[i, j] * posture_velocity[j]
        rhs[i] = task_velocity[i] - acc
    # LU with partial pivoting (the algorithm of LAPACK's gesv behind np.linalg.solve; written out
    # because numba's np.linalg.solve takes seconds to compile)
    for col in range(6):
        pivot = col
        for r in range(col + 1, 6):
            if abs(gram[r, col]) > abs(gram[pivot, col]):
                pivot = r
        if gram[pivot, col] == 0.0:
            return 3
        if pivot != col:
            for k in range(6):
                gram[col, k], gram[pivot, k] = gram[pivot, k], gram[col, k]
            rhs[col], rhs[pivot] = rhs[pivot], rhs[col]
        for r in range(col + 1, 6):
            factor = gram[r, col] / gram[col, col]
            for k in range(col + 1, 6):
                gram[r, k] -= factor * gram[col, k]
            rhs[r] -= factor * rhs[col]
    multiplier = np.empty(6)
    for r in range(5, -1, -1):
        acc = rhs[r]
        for k in range(r + 1, 6):
            acc -= gram[r, k] * multiplier[k]
        multiplier[r] = acc / gram[r, r]
    for j in range(N):
        acc = 0.0
        for i in range(6):
            acc += jacobian[i, j] * multiplier[i]
        new_q_dot = posture_velocity[j] + acc
        s[S_QDD + j] = (new_q_dot - s[S_QD + j]) / dt
        s[S_QD + j] = new_q_dot
        value = s[S_Q + j] + new_q_dot * dt
        if p[P_HAS_JOINT_LIMITS] != 0.0:
            value = min(max(value, p[P_JOINT_LOWER + j]), p[P_JOINT_UPPER + j])
        s[S_Q + j] = value

    # ---- PVFC: the flywheel pays the exact work of the held torque
    if s[S_HAS_PREVIOUS] != 0.0:
        work = 0.0
        for j in range(N):
            work += s[S_PREV_TORQUE + j] * (q[j] - s[S_PREV_Q + j])
        s[S_FLYWHEEL_ENERGY] -= work
    energy_f = s[S_FLYWHEEL_ENERGY]
    flywheel_mass = p[P_FLYWHEEL_MASS]
    s[S_FLYWHEEL_SPEED] = math.sqrt(2.0 * energy_f / flywheel_mass) if energy_f > 0 else 0.0
    # V = [q_dot^d - h sin(q - q^d); 1] (18), evaluated at the new q^d
    for j in range(N):
        s[S_FIELD + j] = s[S_QD + j] - p[P_FIELD_GAINS + j] * math.sin(q[j] - s[S_Q + j])
    s[S_FIELD + N] = 1.0
    quadratic = 0.0
    for i in range(N):
        row = 0.0
        for j in range(N):
            row += mass_matrix[i, j] * s[S_FIELD + j]
        quadratic += s[S_FIELD + i] * row
    demand = 0.5 * quadratic + 0.5 * s[S_FIELD + N] ** 2
    total = p[P_TOTAL_ENERGY]
    limit = (1.0 - p[P_MARGIN]) * total
    saturated = not demand <= limit
    scale = 1.0
    if saturated:
        if not math.isfinite(demand):
            return 2
        factor = math.sqrt(limit / demand)
        for j in range(N + 1):
            s[S_FIELD + j] = s[S_FIELD + j] * factor
        demand = limit
        c[C_SATURATED] += 1
        scale = s[S_FIELD + N]
    s[S_FLYWHEEL_FIELD] = math.sqrt(2.0 / flywheel_mass * (total - demand))
    s[S_SATURATED] = 1.0 if saturated else 0.0
    s[S_SCALE] = scale
    return 0


# --------------------------------------------------------------- kernel 3
def _pvfc_finish(s, p, c, q, q_dot, mass_matrix, coriolis_field):
    """(12)-(17), the capped energy PI, tau, the flywheel, clipping; the torque is s[S_TORQUE:]."""
    n = N
    dt = p[P_DT]
    flywheel_mass = p[P_FLYWHEEL_MASS]
    total = p[P_TOTAL_ENERGY]
    scale = s[S_SCALE]
    flywheel = s[S_FLYWHEEL_FIELD]
    flywheel_speed = s[S_FLYWHEEL_SPEED]
    tau_dot = s[S_TAU_DOT]
    field_q_dot = np.empty(n)
    for j in range(n):
        field_q_dot[j] = scale * (s[S_QDD + j] - p[P_FIELD_GAINS + j] * math.cos(q[j] - s[S_Q + j]) * (q_dot[j] - s[S_QD + j]))
    Mv = np.empty(n)
    Mqd = np.empty(n)
    Mfd = np.empty(n)
    for i in range(n):
        a = 0.0
        b = 0.0
        d = 0.0
        for j in range(n):
            m = mass_matrix[i, j]
            a += m * s[S_FIELD + j]
            b += m * q_dot[j]
            d += m * field_q_dot[j]
        Mv[i] = a
        Mqd[i] = b
        Mfd[i] = d
    energy_rate = 0.0
    for j in range(n):
        energy_rate += field_q_dot[j] * Mv[j]
    corr = 0.0
    for j in range(n):
        corr += s[S_FIELD + j] * coriolis_field[j]
    energy_rate += corr
    flywheel_dot = -energy_rate / (flywheel_mass * max(flywheel, 1e-6))

    m = n + 2
    velocity = np.empty(m)
    momentum = np.empty(m)
    desired = np.empty(m)
    rate = np.empty(m)
    for j in range(n):
        velocity[j] = q_dot[j]
        momentum[j] = Mqd[j]
        desired[j] = Mv[j]
        rate[j] = Mfd[j] + coriolis_field[j]
    velocity[n], velocity[n + 1] = tau_dot, flywheel_speed
    momentum[n], momentum[n + 1] = tau_dot, flywheel_mass * flywheel_speed
    desired[n], desired[n + 1] = s[S_FIELD + n], flywheel_mass * flywheel
    rate[n], rate[n + 1] = 0.0, flywheel_mass * flywheel_dot
    P_dot_v = 0.0
    p_dot_v = 0.0
    w_dot_v = 0.0
    for j in range(m):
        P_dot_v += desired[j] * velocity[j]
        p_dot_v += momentum[j] * velocity[j]
        w_dot_v += rate[j] * velocity[j]
    gamma = p[P_FEEDBACK_GAIN]
    control = np.empty(m)
    power_balance = 0.0
    for j in range(m):
        feedback = gamma * (desired[j] * p_dot_v - momentum[j] * P_dot_v)
        feedforward = (rate[j] * P_dot_v - desired[j] * w_dot_v) / (2.0 * total)
        control[j] = feedback + feedforward
        power_balance += velocity[j] * control[j]

    # energy PI on the flywheel, capped by the passivity budget
    kinetic = 0.0
    for j in range(n):
        kinetic += q_dot[j] * momentum[j]
    energy = 0.5 * kinetic + (0.5 * tau_dot**2 + s[S_FLYWHEEL_ENERGY])
    energy_error = total - energy
    power = p[P_KP] * energy_error + p[P_KI] * s[S_ENERGY_INTEGRAL]
    remaining = p[P_BUDGET] - s[S_INJECTED]
    limited = False
    if power * dt > remaining:
        power = max(remaining, 0.0) / dt
        limited = True
        c[C_BUDGET_LIMITED] += 1
    else:
        s[S_ENERGY_INTEGRAL] += energy_error * dt
    s[S_INJECTED] += power * dt
    s[S_FLYWHEEL_ENERGY] += power * dt
    tau_energy = 0.5 * tau_dot**2
    tau_dot = tau_dot + control[n] * dt
    s[S_TAU_DOT] = tau_dot
    s[S_TAU] += tau_dot * dt
    s[S_FLYWHEEL_ENERGY] -= 0.5 * tau_dot**2 - tau_energy
    empty = s[S_FLYWHEEL_ENERGY] <= 0.0
    if empty:
        c[C_EMPTY] += 1
    clipped = False
    ratio = 0.0
    for j in range(n):
        value = 0.0 if empty else control[j]
        limit = p[P_TORQUE_LIMITS + j]
        if abs(value) > limit:
            clipped = True
        ratio = max(ratio, abs(value) / limit)
        s[S_TORQUE + j] = value
    s[S_LAST_DEMAND_RATIO] = ratio
    if clipped:
        c[C_CLIPPED] += 1
        for j in range(n):
            limit = p[P_TORQUE_LIMITS + j]
            s[S_TORQUE + j] = min(max(s[S_TORQUE + j], -limit), limit)
    error = 0.0
    for j in range(n):
        s[S_PREV_TORQUE + j] = s[S_TORQUE + j]
        s[S_PREV_Q + j] = q[j]
        error = max(error, abs(q[j] - s[S_Q + j]))
    s[S_HAS_PREVIOUS] = 1.0
    if error > s[S_MAX_ERROR]:
        s[S_MAX_ERROR] = error
    s[S_LAST_ENERGY] = energy
    s[S_LAST_ENERGY_ERROR] = energy_error
    s[S_LAST_SATURATED] = s[S_SATURATED]
    s[S_LAST_LIMITED] = 1.0 if limited else 0.0
    s[S_LAST_FLYWHEEL_SPEED] = flywheel_speed
    s[S_LAST_EMPTY] = 1.0 if empty else 0.0
    s[S_LAST_POWER_BALANCE] = power_balance


outer_middle = _njit(_outer_middle)
reference_field = _njit(_reference_field)
pvfc_finish = _njit(_pvfc_finish)


class FastState:
    """The controller's per-step state as flat arrays, loaded from and stored back into the reference objects."""

    def __init__(self) -> None:
        self.s = np.zeros(S_SIZE)
        self.p = np.zeros(P_SIZE)
        self.c = np.zeros(C_SIZE, dtype=np.int64)
        self.site_position = np.zeros(3)
        self.site_rotation = np.zeros((3, 3))
        self.jacobian = np.zeros((6, N))
        self.coriolis_field = np.zeros(N)
        self.torque = self.s[S_TORQUE : S_TORQUE + N]  # a view: the action
        self.field = self.s[S_FIELD : S_FIELD + N]  # a view: V's joint part after saturation

    # ------------------------------------------------------------ load
    def load(self, controller) -> None:
        """Copy parameters and the state after ``_start`` from the reference objects."""
        s, p, c = self.s, self.p, self.c
        s[:] = 0.0
        p[:] = 0.0
        c[:] = 0
        imp, ref, pvfc = controller._impedance, controller._reference, controller._pvfc
        pv = pvfc.parameters
        jr = ref.parameters
        p[P_DT] = controller.dt
        p[P_INITIAL : P_INITIAL + 3] = controller.initial_position
        p[P_MASS : P_MASS + 3] = imp.mass
        p[P_STIFFNESS : P_STIFFNESS + 3] = imp.stiffness
        p[P_DAMPING : P_DAMPING + 3] = imp.damping
        p[P_INERTIA : P_INERTIA + 3] = imp.inertia
        p[P_ROT_STIFFNESS : P_ROT_STIFFNESS + 3] = imp.rotational_stiffness
        p[P_ROT_DAMPING : P_ROT_DAMPING + 3] = imp.rotational_damping
        p[P_LIMIT : P_LIMIT + 3] = math.inf
        p[P_G3 : P_G3 + 3] = 1.0
        for i, law in controller._laws.items():
            p[P_LQR_ACTIVE + i] = 1.0
            p[P_ORIGIN + i] = law.origin_m
            p[P_G1 + i], p[P_G2 + i], p[P_G3 + i] = law.gain_velocity, law.gain_position, law.gain_force_integral
            p[P_DESIRED + i] = law.desired_force_N
            if law.force_error_limit_N is not None:
                p[P_LIMIT + i] = law.force_error_limit_N
            s[S_INTEGRAL + i] = law.force_error_integral_N_s
            c[C_LIMITED + i] = law.limited_steps
        p[P_WALL_AXIS] = -1.0 if controller.wall_axis is None else float(controller.wall_axis)
        if controller.wall_axis is not None:
            p[P_WALL_LOWER], p[P_WALL_UPPER] = controller.wall_bounds
        p[P_CLIK], p[P_PINV_DAMPING], p[P_NULLSPACE] = jr.clik_gain_per_s, jr.damping, jr.nullspace_gain_per_s
        if ref.joint_lower is not None:
            p[P_HAS_JOINT_LIMITS] = 1.0
            p[P_JOINT_LOWER : P_JOINT_LOWER + N] = ref.joint_lower
            p[P_JOINT_UPPER : P_JOINT_UPPER + N] = ref.joint_upper
        p[P_POSTURE : P_POSTURE + N] = ref.posture
        p[P_FIELD_GAINS : P_FIELD_GAINS + N] = pvfc.field_gains
        p[P_TOTAL_ENERGY], p[P_FLYWHEEL_MASS], p[P_FEEDBACK_GAIN] = pv.total_energy_J, pv.flywheel_mass, pv.feedback_gain
        p[P_KP], p[P_KI], p[P_BUDGET], p[P_MARGIN] = pv.energy_kp_per_s, pv.energy_ki_per_s2, pv.energy_budget_J, pv.energy_margin
        p[P_TORQUE_LIMITS : P_TORQUE_LIMITS + N] = controller.torque_limits
        s[S_SETPOINT : S_SETPOINT + 3] = controller._setpoint
        s[S_POS : S_POS + 3] = imp.position
        s[S_VEL : S_VEL + 3] = imp.velocity
        s[S_ACC : S_ACC + 3] = imp.acceleration
        s[S_ANG : S_ANG + 3] = imp.angles
        s[S_RATE : S_RATE + 3] = imp.angle_rates
        s[S_ROT : S_ROT + 9] = imp.rotation.ravel()
        s[S_OMEGA : S_OMEGA + 3] = imp.angular_velocity
        s[S_RATEM : S_RATEM + 9] = imp._rate_matrix.ravel()
        s[S_TROT : S_TROT + 9] = imp.target_rotation.ravel()
        s[S_Q : S_Q + N] = ref.q
        s[S_QD : S_QD + N] = ref.q_dot
        s[S_QDD : S_QDD + N] = ref.q_ddot
        if pvfc._previous_torque is not None:
            s[S_HAS_PREVIOUS] = 1.0
            s[S_PREV_TORQUE : S_PREV_TORQUE + N] = pvfc._previous_torque
            s[S_PREV_Q : S_PREV_Q + N] = pvfc._previous_q
        s[S_TAU], s[S_TAU_DOT] = pvfc.tau, pvfc.tau_dot
        s[S_FLYWHEEL_ENERGY], s[S_ENERGY_INTEGRAL], s[S_INJECTED] = (
            pvfc.flywheel_energy_J, pvfc.energy_error_integral, pvfc.injected_energy_J)
        s[S_MAX_ERROR] = controller._max_tracking_error_rad
        c[C_SATURATED], c[C_BUDGET_LIMITED], c[C_EMPTY] = pvfc.saturated_steps, pvfc.budget_limited_steps, pvfc.empty_steps
        c[C_CLIPPED] = controller._clipped_steps

    # ----------------------------------------------------------- store
    def store(self, controller) -> None:
        """Write the state back into the reference objects (when someone reads them)."""
        s, c = self.s, self.c
        imp, ref, pvfc = controller._impedance, controller._reference, controller._pvfc
        controller._setpoint = s[S_SETPOINT : S_SETPOINT + 3].copy()
        imp.position = s[S_POS : S_POS + 3].copy()
        imp.velocity = s[S_VEL : S_VEL + 3].copy()
        imp.acceleration = s[S_ACC : S_ACC + 3].copy()
        imp.angles = s[S_ANG : S_ANG + 3].copy()
        imp.angle_rates = s[S_RATE : S_RATE + 3].copy()
        imp.rotation = s[S_ROT : S_ROT + 9].reshape(3, 3).copy()
        imp.angular_velocity = s[S_OMEGA : S_OMEGA + 3].copy()
        imp._rate_matrix = s[S_RATEM : S_RATEM + 9].reshape(3, 3).copy()
        for i, law in controller._laws.items():
            law.force_error_integral_N_s = float(s[S_INTEGRAL + i])
            law.limited_steps = int(c[C_LIMITED + i])
        ref.q = s[S_Q : S_Q + N].copy()
        ref.q_dot = s[S_QD : S_QD + N].copy()
        ref.q_ddot = s[S_QDD : S_QDD + N].copy()
        if s[S_HAS_PREVIOUS] != 0.0:
            pvfc._previous_torque = s[S_PREV_TORQUE : S_PREV_TORQUE + N].copy()
            pvfc._previous_q = s[S_PREV_Q : S_PREV_Q + N].copy()
        pvfc.tau, pvfc.tau_dot = float(s[S_TAU]), float(s[S_TAU_DOT])
        pvfc.flywheel_energy_J = float(s[S_FLYWHEEL_ENERGY])
        pvfc.energy_error_integral = float(s[S_ENERGY_INTEGRAL])
        pvfc.injected_energy_J = float(s[S_INJECTED])
        pvfc.saturated_steps, pvfc.budget_limited_steps, pvfc.empty_steps = (
            int(c[C_SATURATED]), int(c[C_BUDGET_LIMITED]), int(c[C_EMPTY]))
        pvfc.last = self.last()
        controller._clipped_steps = int(c[C_CLIPPED])
        controller._max_tracking_error_rad = float(s[S_MAX_ERROR])
        controller._last_torque = s[S_TORQUE : S_TORQUE + N].copy()
        controller._torque_demand_ratio = float(s[S_LAST_DEMAND_RATIO])

    def last(self) -> dict[str, float]:
        s = self.s
        return {
            "energy_J": float(s[S_LAST_ENERGY]),
            "energy_error_J": float(s[S_LAST_ENERGY_ERROR]),
            "injected_energy_J": float(s[S_INJECTED]),
            "energy_saturated": float(s[S_LAST_SATURATED]),
            "energy_budget_limited": float(s[S_LAST_LIMITED]),
            "flywheel_speed": float(s[S_LAST_FLYWHEEL_SPEED]),
            "flywheel_empty": float(s[S_LAST_EMPTY]),
            "power_balance": float(s[S_LAST_POWER_BALANCE]),
        }
