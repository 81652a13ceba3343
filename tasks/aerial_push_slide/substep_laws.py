"""Per-physics-step and per-control-step laws of the aerial task, compiled with numba when available.

Between two MuJoCo steps the task runs three laws (issue 4; what they model
is documented in :mod:`env`, :mod:`allocation` and :mod:`friction`):

1. the tilt-servo setpoint ramp (8 rad/s rate limit, velocity feed-forward);
2. each arm's thrust from the demanded force projected on the *measured*
   tilt (:func:`allocation.arm_thrust_along_tilt`), split between the two
   rotors, optionally through first-order rotor-*speed* dynamics
   (thrust = k_f omega^2);
3. the bristle stick-slip friction of :func:`friction.bristle_friction` on
   the ball, from the ball's pose and twist (computed here from ``qpos`` /
   ``qvel`` of the free joint, i.e. at the state the next step integrates
   from) and the normal force of MuJoCo's touch sensor on the ball.

Written as scalar code on flat arrays so numba can compile it (one call per
physics step costs about 1 us instead of about 25 us of numpy calls). With
numba, :func:`advance` also runs a whole control period — law, MuJoCo's C
``mj_step``, law, ... — in one compiled call. When numba is not installed
(or ``INTERACTION_BENCH_NO_NUMBA=1``; see :mod:`interaction_bench.compiled`), the same functions run as plain
Python in a Python loop around ``mujoco.mj_step``: identical results,
slower (a one-line log says so when the first env is built). ``tests/test_aerial_laws.py`` checks
the Python and the compiled versions against each other and against the
reference implementations in :mod:`allocation` and :mod:`friction`.

State layout: one float64 vector (``S_*`` offsets) and one int64 vector
(``IX_*``) per env, filled by the env at reset and at each control step.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from interaction_bench import compiled

LOGGER = logging.getLogger("interaction_bench.aerial")

# ----------------------------------------------------------- int64 indices
IX_FREE_QPOS = 0
IX_FREE_DOF = 1
IX_WALL_QPOS = 2
IX_WALL_DOF = 3
IX_TILT_QPOS = 4  # 6 entries
IX_BALL_BODY = 10
IX_TOUCH = 11
IX_THRUST_MODE = 12  # 0: wrench along the measured tilt, 1: fixed rotor thrust commands
IX_MOTOR_MODE = 13  # 0: lag on thrust (MuJoCo filter), 1: lag on rotor speed (this law)
IX_ROTOR_CTRL = 14  # first of 12 contiguous rotor controls
IX_TILT_CTRL = 15  # first of 6 contiguous tilt controls
IX_VEHICLE_BODY = 16
IX_SIZE = 17

# --------------------------------------------------------- float64 offsets
S_DT = 0
S_TILT_RATE = 1
S_FEEDFORWARD = 2
S_MAX_ARM = 3
S_MU_S = 4
S_MU_K = 5
S_K = 6
S_C = 7
S_STICK = 8
S_RADIUS = 9
S_BALL_OFFSET = 10  # 3: ball centre in the vehicle frame
S_SURFACE = 13  # 9: true R_S, row-major
S_WALL_ORIGIN = 22  # 3: true wall origin at zero deflection
S_SETPOINT = 25  # 6
S_TARGET = 31  # 6
S_RATE = 37  # 6
S_VIRTUAL = 43  # 12
S_ROTOR_COMMAND = 55  # 12: rotor thrust commands [N] (thrust mode 1)
S_OMEGA = 67  # 12: rotor speeds [rad/s] (motor mode 1)
S_KF = 79  # nominal thrust constant
S_MOTOR_GAIN = 80  # 12: 1 - exp(-dt / tau_i)
S_ANCHOR = 92  # 2
S_SLIDING = 94
S_IN_CONTACT = 95
S_NORMAL = 96
S_FRICTION = 97  # 3: friction force on the ball, world frame
S_PEAK = 100
S_APPLIED = 101
S_SIZE = 104

#: per-arm geometry rows for :func:`true_wrench_into`: tangential t_k (3), hinge p_k (3),
#: top drag coefficient spin*k_m,top, bottom drag coefficient -spin*k_m,bottom
ARM_GEOMETRY_COLUMNS = 8


_JIT = compiled.jit(nogil=True)
COMPILED = compiled.AVAILABLE


def report_backend() -> None:
    """Log once per process which implementation runs (the one-line note for a missing numba)."""
    if not COMPILED:
        compiled.note_fallback("aerial task", "per-substep laws in pure Python, about 3x slower env.step")


# ------------------------------------------------------------------ laws


@compiled.inlinable
def unit_quaternion(qw, qx, qy, qz):
    """(w, x, y, z) divided by its norm."""
    norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    return qw / norm, qx / norm, qy / norm, qz / norm


@compiled.inlinable
def rotation_of_unit_quaternion(qw, qx, qy, qz):
    """Row-major entries r00 ... r22 of the rotation matrix of a unit quaternion (w, x, y, z)."""
    return (
        1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy - qw * qz), 2.0 * (qx * qz + qw * qy),
        2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qx * qx + qz * qz), 2.0 * (qy * qz - qw * qx),
        2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy),
    )
def substep_law_py(qpos, qvel, ctrl, xfrc, sensordata, st, ix):
    """Tilt ramp, rotor thrust and bristle friction before one physics step (see module docstring)."""
    dt = st[S_DT]
    # (1) tilt servo setpoint ramp with velocity feed-forward
    max_step = st[S_TILT_RATE] * dt
    feedforward = st[S_FEEDFORWARD]
    tilt_ctrl = ix[IX_TILT_CTRL]
    for k in range(6):
        error = st[S_TARGET + k] - st[S_SETPOINT + k]
        step = error
        if step > max_step:
            step = max_step
        elif step < -max_step:
            step = -max_step
        st[S_SETPOINT + k] += step
        rate = step / dt
        st[S_RATE + k] = rate
        ctrl[tilt_ctrl + k] = st[S_SETPOINT + k] + feedforward * rate
    # (2) rotor thrust (and rotor-speed dynamics)
    thrust_mode = ix[IX_THRUST_MODE]
    motor_mode = ix[IX_MOTOR_MODE]
    rotor_ctrl = ix[IX_ROTOR_CTRL]
    max_arm = st[S_MAX_ARM]
    kf = st[S_KF]
    for k in range(6):
        if thrust_mode == 0:
            alpha = qpos[ix[IX_TILT_QPOS + k]]
            arm = st[S_VIRTUAL + 2 * k] * math.sin(alpha) + st[S_VIRTUAL + 2 * k + 1] * math.cos(alpha)
            if arm < 0.0:
                arm = 0.0
            elif arm > max_arm:
                arm = max_arm
            top = 0.5 * arm
            bottom = 0.5 * arm
        else:
            top = st[S_ROTOR_COMMAND + 2 * k]
            bottom = st[S_ROTOR_COMMAND + 2 * k + 1]
        for j in range(2):
            rotor = 2 * k + j
            thrust = top if j == 0 else bottom
            if motor_mode == 1:
                omega_command = math.sqrt(thrust / kf) if thrust > 0.0 else 0.0
                omega = st[S_OMEGA + rotor]
                omega += st[S_MOTOR_GAIN + rotor] * (omega_command - omega)
                st[S_OMEGA + rotor] = omega
                thrust = kf * omega * omega
            ctrl[rotor_ctrl + rotor] = thrust
    # (3) bristle friction on the ball
    normal = sensordata[ix[IX_TOUCH]]
    if normal < 0.0:
        normal = 0.0
    st[S_NORMAL] = normal
    if normal > st[S_PEAK]:
        st[S_PEAK] = normal
    ball = ix[IX_BALL_BODY]
    in_contact = st[S_IN_CONTACT] > 0.5
    if normal <= 0.0 and not in_contact:
        if st[S_APPLIED] > 0.5:
            for i in range(6):
                xfrc[ball, i] = 0.0
            st[S_FRICTION] = 0.0
            st[S_FRICTION + 1] = 0.0
            st[S_FRICTION + 2] = 0.0
            st[S_APPLIED] = 0.0
        return
    f = ix[IX_FREE_QPOS]
    qw, qx, qy, qz = qpos[f + 3], qpos[f + 4], qpos[f + 5], qpos[f + 6]
    qw, qx, qy, qz = unit_quaternion(qw, qx, qy, qz)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_of_unit_quaternion(qw, qx, qy, qz)
    bx, by, bz = st[S_BALL_OFFSET], st[S_BALL_OFFSET + 1], st[S_BALL_OFFSET + 2]
    ox = r00 * bx + r01 * by + r02 * bz
    oy = r10 * bx + r11 * by + r12 * bz
    oz = r20 * bx + r21 * by + r22 * bz
    d = ix[IX_FREE_DOF]
    wlx, wly, wlz = qvel[d + 3], qvel[d + 4], qvel[d + 5]
    wx = r00 * wlx + r01 * wly + r02 * wlz
    wy = r10 * wlx + r11 * wly + r12 * wlz
    wz = r20 * wlx + r21 * wly + r22 * wlz
    s = S_SURFACE
    xsx, xsy, xsz = st[s], st[s + 3], st[s + 6]
    ysx, ysy, ysz = st[s + 1], st[s + 4], st[s + 7]
    nx, ny, nz = st[s + 2], st[s + 5], st[s + 8]
    radius = st[S_RADIUS]
    lx, ly, lz = radius * nx, radius * ny, radius * nz
    # contact point and its velocity relative to the (moving) wall
    cx = qpos[f] + ox + lx
    cy = qpos[f + 1] + oy + ly
    cz = qpos[f + 2] + oz + lz
    ax, ay, az = ox + lx, oy + ly, oz + lz
    wall_speed = qvel[ix[IX_WALL_DOF]]
    vx = qvel[d] + wy * az - wz * ay - wall_speed * nx
    vy = qvel[d + 1] + wz * ax - wx * az - wall_speed * ny
    vz = qvel[d + 2] + wx * ay - wy * ax - wall_speed * nz
    deflection = qpos[ix[IX_WALL_QPOS]]
    px = cx - (st[S_WALL_ORIGIN] + deflection * nx)
    py = cy - (st[S_WALL_ORIGIN + 1] + deflection * ny)
    pz = cz - (st[S_WALL_ORIGIN + 2] + deflection * nz)
    position_x = px * xsx + py * xsy + pz * xsz
    position_y = px * ysx + py * ysy + pz * ysz
    velocity_x = vx * xsx + vy * xsy + vz * xsz
    velocity_y = vx * ysx + vy * ysy + vz * ysz
    fx = 0.0
    fy = 0.0
    if normal <= 0.0:
        st[S_IN_CONTACT] = 0.0
        st[S_SLIDING] = 0.0
        st[S_ANCHOR] = position_x
        st[S_ANCHOR + 1] = position_y
    else:
        if not in_contact:
            st[S_IN_CONTACT] = 1.0
            st[S_SLIDING] = 0.0
            st[S_ANCHOR] = position_x
            st[S_ANCHOR + 1] = position_y
        k = st[S_K]
        dx = position_x - st[S_ANCHOR]
        dy = position_y - st[S_ANCHOR + 1]
        magnitude = math.sqrt(dx * dx + dy * dy)
        speed = math.sqrt(velocity_x * velocity_x + velocity_y * velocity_y)
        sliding = st[S_SLIDING] > 0.5
        if sliding and speed < st[S_STICK]:
            sliding = False
        static_limit = st[S_MU_S] * normal
        if not sliding and k * magnitude > static_limit:
            sliding = True
        if sliding:
            max_deflection = st[S_MU_K] * normal / k
            if magnitude > max_deflection:
                scale = max_deflection / magnitude
                dx *= scale
                dy *= scale
                st[S_ANCHOR] = position_x - dx
                st[S_ANCHOR + 1] = position_y - dy
            fx = -k * dx
            fy = -k * dy
        else:
            c = st[S_C]
            fx = -k * dx - c * velocity_x
            fy = -k * dy - c * velocity_y
            force = math.sqrt(fx * fx + fy * fy)
            if force > static_limit:
                scale = static_limit / force
                fx *= scale
                fy *= scale
        st[S_SLIDING] = 1.0 if sliding else 0.0
    gx = fx * xsx + fy * ysx
    gy = fx * xsy + fy * ysy
    gz = fx * xsz + fy * ysz
    xfrc[ball, 0] = gx
    xfrc[ball, 1] = gy
    xfrc[ball, 2] = gz
    xfrc[ball, 3] = ly * gz - lz * gy
    xfrc[ball, 4] = lz * gx - lx * gz
    xfrc[ball, 5] = lx * gy - ly * gx
    st[S_FRICTION] = gx
    st[S_FRICTION + 1] = gy
    st[S_FRICTION + 2] = gz
    st[S_APPLIED] = 1.0


def allocate_into_py(wrench, pseudo_inverse, matrix, max_arm, tilt_reference, virtual, arm_thrust, tilt, speed, kf, out):
    """:func:`allocation.allocate` into preallocated arrays, plus the shortfall.

    ``speed`` receives the 12 rotor-speed commands of an equal split,
    ``sqrt(f_k / (2 k_f))``; ``out`` receives ``[|force shortfall|,
    |torque shortfall|, saturated arms]``.
    """
    two_pi = 2.0 * math.pi
    saturated = 0
    for i in range(12):
        total = 0.0
        for j in range(6):
            total += pseudo_inverse[i, j] * wrench[j]
        virtual[i] = total
    for k in range(6):
        u_s = virtual[2 * k]
        u_c = virtual[2 * k + 1]
        thrust = math.sqrt(u_s * u_s + u_c * u_c)
        reference = tilt_reference[k]
        if thrust > 1e-9:
            angle = math.atan2(u_s, u_c) - reference
            tilt[k] = reference + (math.pi - (math.pi - angle) % two_pi)
        else:
            tilt[k] = reference
        clipped = thrust if thrust < max_arm else max_arm
        if thrust > 0.0:
            scale = clipped / thrust
            virtual[2 * k] = u_s * scale
            virtual[2 * k + 1] = u_c * scale
        arm_thrust[k] = clipped
        rotor_speed = math.sqrt(0.5 * clipped / kf)
        speed[2 * k] = rotor_speed
        speed[2 * k + 1] = rotor_speed
        if clipped >= max_arm * (1.0 - 1e-12):
            saturated += 1
    force = 0.0
    torque = 0.0
    for i in range(6):
        delivered = 0.0
        for j in range(12):
            delivered += matrix[i, j] * virtual[j]
        error = wrench[i] - delivered
        if i < 3:
            force += error * error
        else:
            torque += error * error
    out[0] = math.sqrt(force)
    out[1] = math.sqrt(torque)
    out[2] = saturated


#: layout of :func:`observe_into`'s output
OBSERVE_SIZE = 31


def observe_into_py(qpos, qvel, st, ix, sensordata, force_adr, site_rotation, tare_N, out):
    """Exact body and end-effector state at the current ``qpos``/``qvel``, and the tared FT reading.

    ``out`` (31): ``[ee position (3), ee velocity (3), body position (3), body
    velocity (3), quaternion w x y z (4), angular velocity in F_B (3), tilt
    angles (6), sensor-frame force (3), world-frame force (3)]``. The FT
    reading is MuJoCo's ``force`` sensor (what the tube exerts on the ball, in
    the site frame) minus the ball's weight as the sensor sees it,
    ``R_site^T (0, 0, m g)`` (``tare_N`` = m g; ``site_rotation`` row-major).
    """
    f = ix[IX_FREE_QPOS]
    d = ix[IX_FREE_DOF]
    qw, qx, qy, qz = qpos[f + 3], qpos[f + 4], qpos[f + 5], qpos[f + 6]
    qw, qx, qy, qz = unit_quaternion(qw, qx, qy, qz)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_of_unit_quaternion(qw, qx, qy, qz)
    bx, by, bz = st[S_BALL_OFFSET], st[S_BALL_OFFSET + 1], st[S_BALL_OFFSET + 2]
    ox = r00 * bx + r01 * by + r02 * bz
    oy = r10 * bx + r11 * by + r12 * bz
    oz = r20 * bx + r21 * by + r22 * bz
    wlx, wly, wlz = qvel[d + 3], qvel[d + 4], qvel[d + 5]
    wx = r00 * wlx + r01 * wly + r02 * wlz
    wy = r10 * wlx + r11 * wly + r12 * wlz
    wz = r20 * wlx + r21 * wly + r22 * wlz
    out[0] = qpos[f] + ox
    out[1] = qpos[f + 1] + oy
    out[2] = qpos[f + 2] + oz
    out[3] = qvel[d] + wy * oz - wz * oy
    out[4] = qvel[d + 1] + wz * ox - wx * oz
    out[5] = qvel[d + 2] + wx * oy - wy * ox
    for i in range(3):
        out[6 + i] = qpos[f + i]
        out[9 + i] = qvel[d + i]
        out[16 + i] = qvel[d + 3 + i]
    out[12] = qw
    out[13] = qx
    out[14] = qy
    out[15] = qz
    for k in range(6):
        out[19 + k] = qpos[ix[IX_TILT_QPOS + k]]
    sx = sensordata[force_adr] - tare_N * site_rotation[6]
    sy = sensordata[force_adr + 1] - tare_N * site_rotation[7]
    sz = sensordata[force_adr + 2] - tare_N * site_rotation[8]
    out[25] = sx
    out[26] = sy
    out[27] = sz
    out[28] = site_rotation[0] * sx + site_rotation[1] * sy + site_rotation[2] * sz
    out[29] = site_rotation[3] * sx + site_rotation[4] * sy + site_rotation[5] * sz
    out[30] = site_rotation[6] * sx + site_rotation[7] * sy + site_rotation[8] * sz


def true_wrench_into_py(qpos, actuator_force, geometry, ix, out):
    """Body wrench about O_B (body frame) of the rotors' true thrust and drag at the true tilts.

    Each rotor's thrust acts along its arm's tilted axis ``d_k = cos(alpha) z_B -
    sin(alpha) t_k`` on a line through the hinge ``p_k``; its drag torque is
    ``c_j * thrust`` along ``d_k`` (``c_j = spin * k_m``).
    """
    rotor = ix[IX_ROTOR_CTRL]
    for i in range(6):
        out[i] = 0.0
    for k in range(6):
        alpha = qpos[ix[IX_TILT_QPOS + k]]
        c = math.cos(alpha)
        s = math.sin(alpha)
        tx, ty, tz = geometry[k, 0], geometry[k, 1], geometry[k, 2]
        dx = -s * tx
        dy = -s * ty
        dz = c - s * tz
        top = actuator_force[rotor + 2 * k]
        bottom = actuator_force[rotor + 2 * k + 1]
        total = top + bottom
        fx, fy, fz = total * dx, total * dy, total * dz
        px, py, pz = geometry[k, 3], geometry[k, 4], geometry[k, 5]
        drag = geometry[k, 6] * top + geometry[k, 7] * bottom
        out[0] += fx
        out[1] += fy
        out[2] += fz
        out[3] += py * fz - pz * fy + drag * dx
        out[4] += pz * fx - px * fz + drag * dy
        out[5] += px * fy - py * fx + drag * dz


def vehicle_load_into_py(qpos, xfrc, force_world, torque_body, lever_body, ix):
    """Apply a force (world) at the composite CoM and a torque (body frame) on the vehicle body.

    MuJoCo applies ``xfrc_applied`` at the body's own CoM (the core), so the
    force's moment about it, ``(R lever) x F`` with ``lever`` = composite CoM
    minus core CoM in the body frame, is added; the torque is rotated to the world.
    """
    f = ix[IX_FREE_QPOS]
    body = ix[IX_VEHICLE_BODY]
    qw, qx, qy, qz = qpos[f + 3], qpos[f + 4], qpos[f + 5], qpos[f + 6]
    qw, qx, qy, qz = unit_quaternion(qw, qx, qy, qz)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_of_unit_quaternion(qw, qx, qy, qz)
    lx = r00 * lever_body[0] + r01 * lever_body[1] + r02 * lever_body[2]
    ly = r10 * lever_body[0] + r11 * lever_body[1] + r12 * lever_body[2]
    lz = r20 * lever_body[0] + r21 * lever_body[1] + r22 * lever_body[2]
    gx, gy, gz = force_world[0], force_world[1], force_world[2]
    tx, ty, tz = torque_body[0], torque_body[1], torque_body[2]
    xfrc[body, 0] = gx
    xfrc[body, 1] = gy
    xfrc[body, 2] = gz
    xfrc[body, 3] = r00 * tx + r01 * ty + r02 * tz + ly * gz - lz * gy
    xfrc[body, 4] = r10 * tx + r11 * ty + r12 * tz + lz * gx - lx * gz
    xfrc[body, 5] = r20 * tx + r21 * ty + r22 * tz + lx * gy - ly * gx


def derive_measured_into_py(quaternion, body_position, body_velocity, angular_velocity, sensor_force,
                            end_effector_offset, sensor_in_body, out):
    """End-effector position and velocity and the world-frame force from a (measured) body state.

    ``out`` (9): ``p_B + R r_T``, ``v_B + (R omega) x (R r_T)``, ``R R_BS f_s``
    (``R`` from the quaternion (w, x, y, z), ``R_BS`` row-major 3x3).
    """
    qw, qx, qy, qz = quaternion[0], quaternion[1], quaternion[2], quaternion[3]
    qw, qx, qy, qz = unit_quaternion(qw, qx, qy, qz)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_of_unit_quaternion(qw, qx, qy, qz)
    bx, by, bz = end_effector_offset[0], end_effector_offset[1], end_effector_offset[2]
    ox = r00 * bx + r01 * by + r02 * bz
    oy = r10 * bx + r11 * by + r12 * bz
    oz = r20 * bx + r21 * by + r22 * bz
    wlx, wly, wlz = angular_velocity[0], angular_velocity[1], angular_velocity[2]
    wx = r00 * wlx + r01 * wly + r02 * wlz
    wy = r10 * wlx + r11 * wly + r12 * wlz
    wz = r20 * wlx + r21 * wly + r22 * wlz
    out[0] = body_position[0] + ox
    out[1] = body_position[1] + oy
    out[2] = body_position[2] + oz
    out[3] = body_velocity[0] + wy * oz - wz * oy
    out[4] = body_velocity[1] + wz * ox - wx * oz
    out[5] = body_velocity[2] + wx * oy - wy * ox
    fx, fy, fz = sensor_force[0], sensor_force[1], sensor_force[2]
    bx = sensor_in_body[0] * fx + sensor_in_body[1] * fy + sensor_in_body[2] * fz
    by = sensor_in_body[3] * fx + sensor_in_body[4] * fy + sensor_in_body[5] * fz
    bz = sensor_in_body[6] * fx + sensor_in_body[7] * fy + sensor_in_body[8] * fz
    out[6] = r00 * bx + r01 * by + r02 * bz
    out[7] = r10 * bx + r11 * by + r12 * bz
    out[8] = r20 * bx + r21 * by + r22 * bz


def _build_advance():
    """``advance(fn, model, data, n, ...)``: n x (substep law, C ``mj_step``) in one compiled call.

    Calls MuJoCo's C ``mj_step`` through its address (an LLVM indirect call), so
    a control period costs one Python call instead of ten, and the function
    stays cacheable. MuJoCo warnings (divergence) are counted in
    ``data.warning`` as with the Python binding.
    """
    call_mj_step = compiled.call_mj_step

    law = substep_law

    def advance(function, model, data, n, qpos, qvel, ctrl, xfrc, sensordata, st, ix):
        for _ in range(n):
            law(qpos, qvel, ctrl, xfrc, sensordata, st, ix)
            call_mj_step(function, model, data)

    return compiled.jit(advance)


substep_law = _JIT(substep_law_py)
allocate_into = _JIT(allocate_into_py)
observe_into = _JIT(observe_into_py)
true_wrench_into = _JIT(true_wrench_into_py)
vehicle_load_into = _JIT(vehicle_load_into_py)
derive_measured_into = _JIT(derive_measured_into_py)

MJ_STEP_ADDRESS = compiled.mj_step_address() if COMPILED else None
advance = _build_advance() if MJ_STEP_ADDRESS is not None else None

PYTHON_LAWS = {
    "substep_law": substep_law_py,
    "allocate_into": allocate_into_py,
    "observe_into": observe_into_py,
    "true_wrench_into": true_wrench_into_py,
    "vehicle_load_into": vehicle_load_into_py,
    "derive_measured_into": derive_measured_into_py,
    "advance": None,
}
COMPILED_LAWS = {
    "substep_law": substep_law,
    "allocate_into": allocate_into,
    "observe_into": observe_into,
    "true_wrench_into": true_wrench_into,
    "vehicle_load_into": vehicle_load_into,
    "derive_measured_into": derive_measured_into,
    "advance": advance,
}


def new_state() -> tuple[np.ndarray, np.ndarray]:
    """Zeroed (float state, int indices) vectors."""
    return np.zeros(S_SIZE), np.zeros(IX_SIZE, dtype=np.int64)
