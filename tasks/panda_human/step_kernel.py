"""One control period of the Panda–human tasks in one compiled call (numba).

The readable reference is the env's Python step (:mod:`env`:
``PandaHumanEnv._step_python`` with ``_apply_task_forces``,
:meth:`human.HumanIntention.update`, ``_low_level_torques``, ``_gear_state``,
``_observe`` and ``_ground_truth``). Per physics step it evaluates, from the
current kinematics, the human's intention (minimum-jerk moves, arrival,
dwell, reaction delay, giving up, the visual correction), the tremor sample,
the spring force of Eq. (22) (with the phase-dependent stiffness and the
optional damping), the virtual walls' ``J_p^T F`` and the friction residual,
then calls MuJoCo's C ``mj_step2`` (dynamics, FT sensor, integration) and
``mj_step1`` (kinematics of the new state) and updates the gear's seating
state. After the last physics step it writes the observation (the sensor
block, the tared world-frame FT wrench, the wall state) and the ground truth
into one flat output buffer that the env hands out as views. Python then
runs once per control period (the action check, the dicts, the realism
layer) instead of a dozen Python functions per physics step.

The same floating-point operations in the same order as the Python path, so
the two are bit-identical (``tests/test_panda_speed.py`` holds them equal
over whole episodes of both tasks) except for one ground-truth value:
``gear_radial_offset_m`` comes from the C library's ``hypot`` where Python's
``math.hypot`` has its own algorithm (one ulp apart for ~1 % of arguments);
it feeds only the ground truth and the seating test (``< shaft radius``).

One part stays in NumPy on purpose: the friction residual (only when the
plant's friction differs from its compensation: a realism draw or
``friction_compensation=False``). ``math.exp`` and NumPy's vectorised
``np.exp`` differ by one ulp for about 5 % of arguments on this machine, and
the gear's contacts amplify one ulp into a visibly different trajectory
within seconds; so the env evaluates ``-residual * P.friction_torque(qdot)``
as the Python path does and passes it in (``FRICTION_TORQUE``), one physics
step per call.

How MuJoCo is called: by the addresses of the C functions in the libmujoco
the Python bindings loaded (the same mechanism as
:func:`interaction_bench.compiled.call_mj_step`, which calls any
``void f(const mjModel*, mjData*)``; ``mj_jacSite`` has its own intrinsic
here). MuJoCo still counts warnings (divergences) in ``data.warning``; the
env checks them after the call, as on the Python path. ``d->time`` advances
inside ``mj_step2``; the kernel advances its copy by the same
``time += timestep``.

State: flat float64 / int64 vectors (layouts below), a move table (one row
per :class:`human.Move` and its :class:`human.MoveRecord`) and the episode's
tremor samples. :class:`StepKernel` fills them from the env's Python state
at reset (:meth:`StepKernel.push`) and writes them back (:meth:`StepKernel.pull`)
whenever Python code reads that state (metrics, a direct ``_observe()``,
switching paths), so the Python objects are the one description of the
state and the kernel a faster way of advancing it.

Without numba (or with ``INTERACTION_BENCH_NO_NUMBA=1``, or without a
loadable libmujoco) ``AVAILABLE`` is False and the env runs its Python step
(one log line).
"""

from __future__ import annotations

import ctypes
import glob
import math
import os

import mujoco
import numpy as np

from interaction_bench import compiled
from interaction_bench.compiled import numba
from interaction_bench.tasks.panda_human import parameters as P
from interaction_bench.tasks.panda_human.human import MAX_CORRECTION_M, MoveRecord

_SIZE = {"state": 0}


def _slot(size: int = 1) -> int:
    """Next free offset of the float state vector (layout built in order, below)."""
    start = _SIZE["state"]
    _SIZE["state"] += size
    return start


# ------------------------------------------------------- float state layout
# parameters (constant over an episode)
DT = _slot()  # physics step [s] (m.opt.timestep)
STIFFNESS_BASE = _slot(3)  # K_h of this person and episode [N/m]
STIFFENING_GAIN = _slot()  # stopping_stiffness_factor - 1
DAMPING = _slot(3)  # D_h [N s/m]
WALL_LOWER = _slot()
WALL_UPPER = _slot()
WALL_STIFFNESS = _slot()
WALL_DAMPING = _slot()
DWELL = _slot()
REACTION_DELAY = _slot()
MAX_DURATION = _slot()  # max_episode_duration_s
TARE_WEIGHT = _slot()  # weight of the tool beyond the sensor [N]
TARE_LEVER_WEIGHT = _slot()  # the gear's weight (its torque about the grasp point)
SEAT_TOLERANCE = _slot()
TORQUE_LIMIT = _slot(7)  # the action's limits [N m]
FRICTION_TORQUE = _slot(7)  # the friction residual's torque for the next physics step, set by the env (NumPy)
# the env's per-step state (PandaHumanEnv attributes of the same meaning)
FORCE = _slot(3)  # _force: F_h applied at the handle
GOAL = _slot(3)  # _goal: the intention with tremor
STIFFNESS = _slot(3)  # _stiffness_now
WALL_FORCE = _slot(3)  # _wall_force
WALL_ACTIVE = _slot()
WALL_PENETRATION = _slot()
QFRC_ON = _slot()  # _qfrc_applied_on
SEATED = _slot()
ENGAGED = _slot()
SEATED_TIME = _slot()  # NaN: not yet (None)
ENGAGED_TIME = _slot()
HEIGHT_ABOVE_SEAT = _slot()
RADIAL_OFFSET = _slot()
# the human's intention (HumanIntention's fields of the same names)
MOVE_INDEX = _slot()  # index
CURRENT = _slot()  # -1: no current move (_current is None), else its index
FINISHED = _slot()
NEXT_START = _slot()  # next_start_s
MOVE_START = _slot()  # _start_s
LAST_TIME = _slot()  # _last_time_s
ARRIVED = _slot()  # _arrived_s, NaN: None
FROM = _slot(3)  # _from
CORRECTION = _slot(2)  # _correction
POSITION = _slot(3)
VELOCITY = _slot(3)
STIFFENING = _slot()
STATE_SIZE = _SIZE["state"]

# --------------------------------------------------------- int64 layout
IX_GEAR_TASK = 0  # 0: guidance (virtual walls), 1: gear assembly
IX_WALLS_ON = 1
IX_DAMPED = 2
IX_FRICTION = 3  # a friction residual is applied (FRICTION_TORQUE; one physics step per call)
IX_HANDLE_SITE = 4
IX_SENSOR_SITE = 5
IX_HANDLE_BODY = 6
IX_TARE_LEVER_BODY = 7  # -1: none
IX_GEAR_BOTTOM_SITE = 8
IX_SEAT_SITE = 9
IX_GEAR_CENTER_SITE = 10
IX_SHAFT_TOP_SITE = 11
IX_SUBSTEPS = 12
IX_TREMOR_LAST = 13
IX_NV = 14  # sizes of the MjData arrays
IX_NSITE = 15
IX_NBODY = 16
IX_NSENSORDATA = 17
IX_GEAR_BODY = 18
IX_SIZE = 19

# ------------------------------------------- move table (one row per move)
M_END = 0  # 3: Move.end_m
M_DURATION = 3
M_TARGET = 4  # 3
M_AXIS = 7  # 3: 1.0 where the axis is in Move.target_axes
M_TOLERANCE = 10
M_LATERAL = 11  # lateral_time_constant_s, NaN: None
M_UNTIL_SEATED = 12
M_TIMEOUT = 13  # the move's own timeout, else the human's arrival timeout
# its MoveRecord
M_RECORD_START = 14
M_RECORD_INTENTION_END = 15
M_RECORD_ARRIVAL = 16  # NaN: None
M_RECORD_GAVE_UP = 17
M_COLUMNS = 18

# ------------------------------------------------ output buffer (per step)
OBS_SIZE = 37  # the observation, in PandaHumanEnv._obs_slices order
TRUTH = OBS_SIZE  # ground-truth 3-vectors: intention, its velocity, K_h, F_h, handle position, velocity
TRUTH_SCALARS = TRUTH + 18  # |F_h|, move index, moving, then the task's scalars (below)
TASK_SCALARS = TRUTH_SCALARS + 3  # guidance: penetration, handle z, intention z; gear: seated, engaged, height, radial
GEAR_CONTACT_FORCE = TASK_SCALARS + 4  # 3: cfrc_ext of the gear (force part)
OUT_SIZE = GEAR_CONTACT_FORCE + 3

# status returned by advance()
INVALID_ACTION = -1  # nothing was done: the action is non-finite or beyond the torque limits
TERMINATED = 1
END_OF_EPISODE = 2


# ------------------------------------------------------------ MuJoCo in C
def mujoco_function_address(name: str) -> int | None:
    """Address of the C function ``name`` in the libmujoco the Python bindings loaded (None if not found).

    The same search as :func:`interaction_bench.compiled.mj_step_address`, for other functions.
    """
    folder = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        for path in sorted(glob.glob(os.path.join(folder, pattern))):
            try:
                return int(ctypes.cast(getattr(ctypes.CDLL(path), name), ctypes.c_void_p).value)
            except (OSError, AttributeError):
                continue
    return None


def _build_call_mj_jac_site():
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    @intrinsic
    def call_mj_jac_site(typingctx, function, model, data, jacp, site):
        """``mj_jacSite(model, data, jacp, NULL, site)`` through integer addresses, inside compiled code."""
        signature = types.void(function, model, data, jacp, site)

        def codegen(context, builder, sig, args):
            pointer = ir.IntType(8).as_pointer()
            int32 = ir.IntType(32)
            function_type = ir.FunctionType(ir.VoidType(), [pointer, pointer, pointer, pointer, int32])
            callee = builder.inttoptr(args[0], function_type.as_pointer())
            site_id = builder.trunc(args[4], int32) if args[4].type.width > 32 else args[4]
            builder.call(callee, [builder.inttoptr(args[1], pointer), builder.inttoptr(args[2], pointer),
                                  builder.inttoptr(args[3], pointer), ir.Constant(pointer, None), site_id])
            return context.get_dummy_value()

        return signature, codegen

    return call_mj_jac_site


def _build_float_pointer():
    from numba import types
    from numba.extending import intrinsic

    @intrinsic
    def float_pointer(typingctx, address):
        """An integer address as a ``float64*`` (for ``numba.carray``), inside compiled code."""
        signature = types.CPointer(types.float64)(address)

        def codegen(context, builder, sig, args):
            return builder.inttoptr(args[0], context.get_value_type(sig.return_type))

        return signature, codegen

    return float_pointer


_FUNCTIONS = ("mj_step1", "mj_step2", "mj_jacSite")
_ADDRESSES = tuple(mujoco_function_address(name) for name in _FUNCTIONS) if numba is not None else ()
AVAILABLE = numba is not None and len(_ADDRESSES) == 3 and all(a is not None for a in _ADDRESSES)
# the addresses vector: MuJoCo's functions, the model and the data, then the arrays the kernel reads and
# writes (MjData's, fixed for the data's lifetime, and the kernel's Jacobian buffer). One int64 vector
# instead of nine array arguments: numba's dispatcher costs about 70 ns per array argument.
A_STEP1, A_STEP2, A_JAC_SITE, A_MODEL, A_DATA = range(5)
A_SENSORDATA, A_SITE_XPOS, A_SITE_XMAT, A_XIPOS, A_CFRC_EXT, A_CTRL, A_QVEL, A_XFRC, A_QFRC, A_JACP = range(5, 15)
A_SIZE = 15


def report_backend() -> None:
    """Log once per process that the Python step runs (numba or libmujoco missing)."""
    if not AVAILABLE:
        compiled.note_fallback("Panda-human tasks", "per-step human, walls and observation in Python, about 2x slower env.step")


# ------------------------------------------------------------ the laws
def _smoothstep(u):
    """human.smoothstep, operation for operation."""
    if u <= 0.0:
        return 0.0
    if u >= 1.0:
        return 1.0
    return u * u * (3.0 - 2.0 * u)


def _intention_update(time_s, hx, hy, hz, seated, has_lateral_error, ex, ey, st, moves):
    """:meth:`human.HumanIntention.update` on the flat state, operation for operation (see there)."""
    current = int(st[CURRENT])
    if current < 0:
        if st[FINISHED] != 0.0 or time_s < st[NEXT_START]:
            st[VELOCITY] = 0.0
            st[VELOCITY + 1] = 0.0
            st[VELOCITY + 2] = 0.0
            st[STIFFENING] = 1.0
            return
        # _begin
        index = int(st[MOVE_INDEX]) + 1
        st[MOVE_INDEX] = index
        if index >= moves.shape[0]:
            st[FINISHED] = 1.0
            st[VELOCITY] = 0.0
            st[VELOCITY + 1] = 0.0
            st[VELOCITY + 2] = 0.0
            return
        current = index
        st[CURRENT] = index
        for a in range(3):
            st[FROM + a] = st[POSITION + a]
        st[MOVE_START] = time_s
        st[LAST_TIME] = time_s
        st[CORRECTION] = 0.0
        st[CORRECTION + 1] = 0.0
        st[ARRIVED] = math.nan
        moves[index, M_RECORD_START] = time_s
        moves[index, M_RECORD_INTENTION_END] = time_s + moves[index, M_DURATION]
        moves[index, M_RECORD_ARRIVAL] = math.nan
        moves[index, M_RECORD_GAVE_UP] = 0.0
    move = moves[current]
    elapsed = time_s - st[MOVE_START]
    duration = move[M_DURATION]
    tau = elapsed / duration
    if tau >= 1.0:
        s, rate = 1.0, 0.0
    else:
        t2 = tau * tau
        s = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2)
        rate = 30.0 * t2 * (1.0 - 2.0 * tau + t2) / duration
    x0, y0, z0 = st[FROM], st[FROM + 1], st[FROM + 2]
    x1, y1, z1 = move[M_END], move[M_END + 1], move[M_END + 2]
    lateral = move[M_LATERAL]
    cx = cy = vcx = vcy = 0.0
    if not math.isnan(lateral) and has_lateral_error:
        step = time_s - st[LAST_TIME]
        vcx, vcy = ex / lateral, ey / lateral
        # min(max(c + v dt, -MAX), MAX) as Python evaluates it
        cx = st[CORRECTION] + vcx * step
        if -MAX_CORRECTION_M > cx:
            cx = -MAX_CORRECTION_M
        if MAX_CORRECTION_M < cx:
            cx = MAX_CORRECTION_M
        cy = st[CORRECTION + 1] + vcy * step
        if -MAX_CORRECTION_M > cy:
            cy = -MAX_CORRECTION_M
        if MAX_CORRECTION_M < cy:
            cy = MAX_CORRECTION_M
        st[CORRECTION] = cx
        st[CORRECTION + 1] = cy
    st[LAST_TIME] = time_s
    st[POSITION] = x0 + (x1 - x0) * s + cx
    st[POSITION + 1] = y0 + (y1 - y0) * s + cy
    st[POSITION + 2] = z0 + (z1 - z0) * s
    st[VELOCITY] = (x1 - x0) * rate + vcx
    st[VELOCITY + 1] = (y1 - y0) * rate + vcy
    st[VELOCITY + 2] = (z1 - z0) * rate
    if tau < 0.5:
        st[STIFFENING] = 1.0 - _smoothstep(tau / 0.2)
    else:
        st[STIFFENING] = _smoothstep((tau - 0.5) / 0.5)
    if math.isnan(st[ARRIVED]):
        if move[M_UNTIL_SEATED] != 0.0:
            arrived = seated
        else:
            tolerance = move[M_TOLERANCE]
            arrived = not (
                (move[M_AXIS] != 0.0 and abs(hx - move[M_TARGET]) > tolerance)
                or (move[M_AXIS + 1] != 0.0 and abs(hy - move[M_TARGET + 1]) > tolerance)
                or (move[M_AXIS + 2] != 0.0 and abs(hz - move[M_TARGET + 2]) > tolerance)
            )
        if arrived:
            st[ARRIVED] = time_s
            move[M_RECORD_ARRIVAL] = time_s
    if tau >= 1.0:
        end = st[MOVE_START] + duration
        if not math.isnan(st[ARRIVED]):
            arrived_s = st[ARRIVED]
            latest = end if end > arrived_s else arrived_s  # max(arrived, start + duration)
            _finish(st, latest + st[DWELL] + st[REACTION_DELAY])
        elif time_s >= end + move[M_TIMEOUT]:
            move[M_RECORD_GAVE_UP] = 1.0
            _finish(st, time_s + st[REACTION_DELAY])


def _finish(st, next_start_s):
    st[VELOCITY] = 0.0
    st[VELOCITY + 1] = 0.0
    st[VELOCITY + 2] = 0.0
    st[CURRENT] = -1.0
    st[NEXT_START] = next_start_s


def _apply_task_forces(addresses, time_s, st, ix, moves, tremor, jacp, sensordata, site_xpos, qvel, xfrc, qfrc):
    """``PandaHumanEnv._apply_task_forces`` (with the tasks' ``_low_level_torques``), operation for operation."""
    handle = ix[IX_HANDLE_SITE]
    xx, xy, xz = site_xpos[handle, 0], site_xpos[handle, 1], site_xpos[handle, 2]
    gear = ix[IX_GEAR_TASK] != 0
    ex = ey = 0.0
    if gear:  # the lateral misalignment the human sees: seat minus gear centre
        seat, centre = ix[IX_SEAT_SITE], ix[IX_GEAR_CENTER_SITE]
        ex = site_xpos[seat, 0] - site_xpos[centre, 0]
        ey = site_xpos[seat, 1] - site_xpos[centre, 1]
    _intention_update(time_s, xx, xy, xz, st[SEATED] != 0.0, gear, ex, ey, st, moves)
    index = int(time_s / st[DT] + 0.5)
    if ix[IX_TREMOR_LAST] < index:
        index = ix[IX_TREMOR_LAST]
    gx = st[POSITION] + tremor[index, 0]
    gy = st[POSITION + 1] + tremor[index, 1]
    gz = st[POSITION + 2] + tremor[index, 2]
    st[GOAL], st[GOAL + 1], st[GOAL + 2] = gx, gy, gz
    kx, ky, kz = st[STIFFNESS_BASE], st[STIFFNESS_BASE + 1], st[STIFFNESS_BASE + 2]
    if st[STIFFENING_GAIN] != 0.0:
        scale = 1.0 + st[STIFFENING_GAIN] * st[STIFFENING]
        kx, ky, kz = kx * scale, ky * scale, kz * scale
    st[STIFFNESS], st[STIFFNESS + 1], st[STIFFNESS + 2] = kx, ky, kz
    fx, fy, fz = kx * (gx - xx), ky * (gy - xy), kz * (gz - xz)
    # the handle's velocity: the framelinvel sensor = mj_objectVelocity of the site (world frame)
    vz = sensordata[23]
    if ix[IX_DAMPED] != 0:
        fx += st[DAMPING] * (st[VELOCITY] - sensordata[21])
        fy += st[DAMPING + 1] * (st[VELOCITY + 1] - sensordata[22])
        fz += st[DAMPING + 2] * (st[VELOCITY + 2] - vz)
    st[FORCE], st[FORCE + 1], st[FORCE + 2] = fx, fy, fz
    body = ix[IX_HANDLE_BODY]
    xfrc[body, 0], xfrc[body, 1], xfrc[body, 2] = fx, fy, fz
    # the low-level layer: friction residual, then (guidance) the walls
    friction = ix[IX_FRICTION] != 0
    wall = 0.0
    if not gear:
        penetration = 0.0
        sign = 0.0
        if ix[IX_WALLS_ON] != 0:
            if xz > st[WALL_UPPER]:
                penetration, sign = xz - st[WALL_UPPER], -1.0
            elif xz < st[WALL_LOWER]:
                penetration, sign = st[WALL_LOWER] - xz, 1.0
        st[WALL_PENETRATION] = penetration
        if penetration == 0.0:
            if st[WALL_ACTIVE] != 0.0:
                st[WALL_FORCE + 2] = 0.0
                st[WALL_ACTIVE] = 0.0
        else:
            wall = sign * (st[WALL_STIFFNESS] * penetration) - st[WALL_DAMPING] * vz
            if sign > 0:  # the spring pushes back into the band; damping never pulls
                if 0.0 > wall:
                    wall = 0.0
            elif 0.0 < wall:
                wall = 0.0
            st[WALL_FORCE + 2] = wall
            st[WALL_ACTIVE] = 1.0 if wall != 0.0 else 0.0
            call_mj_jac_site(addresses[A_JAC_SITE], addresses[A_MODEL], addresses[A_DATA], addresses[A_JACP], handle)
    walls = not gear and st[WALL_PENETRATION] != 0.0
    if friction or walls:
        for j in range(7):
            torque = 0.0
            if friction:
                torque = st[FRICTION_TORQUE + j]
            if walls:
                torque = torque + wall * jacp[2, j] if friction else wall * jacp[2, j]
            qfrc[j] = torque
        st[QFRC_ON] = 1.0
    elif st[QFRC_ON] != 0.0:
        for j in range(7):
            qfrc[j] = 0.0
        st[QFRC_ON] = 0.0


def _gear_state(time_s, st, ix, site_xpos):
    """``PandaGearAssemblyEnv._gear_state`` after a physics step, operation for operation."""
    bottom, seat, centre = ix[IX_GEAR_BOTTOM_SITE], ix[IX_SEAT_SITE], ix[IX_GEAR_CENTER_SITE]
    height = site_xpos[bottom, 2] - site_xpos[seat, 2]
    radial = math.hypot(site_xpos[centre, 0] - site_xpos[seat, 0], site_xpos[centre, 1] - site_xpos[seat, 1])
    st[HEIGHT_ABOVE_SEAT] = height
    st[RADIAL_OFFSET] = radial
    tip = site_xpos[ix[IX_SHAFT_TOP_SITE], 2]
    inside = radial < P.SHAFT_RADIUS_M
    if st[ENGAGED] == 0.0 and inside and site_xpos[bottom, 2] < tip:
        st[ENGAGED] = 1.0
        st[ENGAGED_TIME] = time_s
    seated = inside and height <= st[SEAT_TOLERANCE]
    st[SEATED] = 1.0 if seated else 0.0
    if seated and math.isnan(st[SEATED_TIME]):
        st[SEATED_TIME] = time_s


def _observe(st, ix, sensordata, site_xpos, site_xmat, xipos, cfrc_ext, out):
    """``PandaHumanEnv._observe`` (with ``_world_wrench``) and the ground truth, into ``out`` (OUT_* layout)."""
    for i in range(33):
        out[i] = sensordata[i]
    r = site_xmat[ix[IX_SENSOR_SITE]]
    fx, fy, fz = sensordata[27], sensordata[28], sensordata[29]
    tx, ty, tz = sensordata[30], sensordata[31], sensordata[32]
    force_x = -(r[0] * fx + r[1] * fy + r[2] * fz)
    force_y = -(r[3] * fx + r[4] * fy + r[5] * fz)
    force_z = -(r[6] * fx + r[7] * fy + r[8] * fz)
    torque_x = -(r[0] * tx + r[1] * ty + r[2] * tz)
    torque_y = -(r[3] * tx + r[4] * ty + r[5] * tz)
    torque_z = -(r[6] * tx + r[7] * ty + r[8] * tz)
    handle, sensor = ix[IX_HANDLE_SITE], ix[IX_SENSOR_SITE]
    px, py, pz = site_xpos[handle, 0], site_xpos[handle, 1], site_xpos[handle, 2]
    lx, ly, lz = site_xpos[sensor, 0] - px, site_xpos[sensor, 1] - py, site_xpos[sensor, 2] - pz
    torque_x += ly * force_z - lz * force_y
    torque_y += lz * force_x - lx * force_z
    torque_z += lx * force_y - ly * force_x
    force_z += st[TARE_WEIGHT]
    lever = ix[IX_TARE_LEVER_BODY]
    if lever >= 0:
        w = st[TARE_LEVER_WEIGHT]
        torque_x += (xipos[lever, 1] - py) * w
        torque_y -= (xipos[lever, 0] - px) * w
    out[27], out[28], out[29] = force_x, force_y, force_z
    out[30], out[31], out[32] = torque_x, torque_y, torque_z
    out[33] = st[WALL_ACTIVE]
    for a in range(3):
        out[34 + a] = st[WALL_FORCE + a]
        out[TRUTH + a] = st[GOAL + a]
        out[TRUTH + 3 + a] = st[VELOCITY + a]
        out[TRUTH + 6 + a] = st[STIFFNESS + a]
        out[TRUTH + 9 + a] = st[FORCE + a]
        out[TRUTH + 12 + a] = sensordata[14 + a]
        out[TRUTH + 15 + a] = sensordata[21 + a]
    fx, fy, fz = st[FORCE], st[FORCE + 1], st[FORCE + 2]
    out[TRUTH_SCALARS] = math.sqrt(fx * fx + fy * fy + fz * fz)
    out[TRUTH_SCALARS + 1] = st[MOVE_INDEX]
    out[TRUTH_SCALARS + 2] = 1.0 if st[CURRENT] >= 0.0 and math.isnan(st[ARRIVED]) else 0.0
    if ix[IX_GEAR_TASK] != 0:
        out[TASK_SCALARS] = st[SEATED]
        out[TASK_SCALARS + 1] = st[ENGAGED]
        out[TASK_SCALARS + 2] = st[HEIGHT_ABOVE_SEAT]
        out[TASK_SCALARS + 3] = st[RADIAL_OFFSET]
        for a in range(3):  # PandaGearAssemblyEnv._gear_contact_force
            out[GEAR_CONTACT_FORCE + a] = cfrc_ext[ix[IX_GEAR_BODY], 3 + a]
    else:
        out[TASK_SCALARS] = st[WALL_PENETRATION]
        out[TASK_SCALARS + 1] = pz
        out[TASK_SCALARS + 2] = st[GOAL + 2]
        for k in range(TASK_SCALARS + 3, OUT_SIZE):
            out[k] = 0.0


def _advance(action, time_s, out, addresses, st, ix, moves, tremor):
    """One control period: the action into ``ctrl``, the substeps, the observation; returns a status.

    ``INVALID_ACTION`` (nothing done) when an action value is not finite or
    beyond its torque limit (the env then checks, clips and calls again);
    else ``TERMINATED`` | ``END_OF_EPISODE`` bits as ``_terminated()`` /
    ``_end_of_episode()`` would report them.
    """
    for j in range(7):
        if not (-st[TORQUE_LIMIT + j] <= action[j] <= st[TORQUE_LIMIT + j]):  # also False for NaN
            return INVALID_ACTION
    nv, nsite, nbody = ix[IX_NV], ix[IX_NSITE], ix[IX_NBODY]
    sensordata = numba.carray(float_pointer(addresses[A_SENSORDATA]), ix[IX_NSENSORDATA])
    site_xpos = numba.carray(float_pointer(addresses[A_SITE_XPOS]), (nsite, 3))
    site_xmat = numba.carray(float_pointer(addresses[A_SITE_XMAT]), (nsite, 9))
    xipos = numba.carray(float_pointer(addresses[A_XIPOS]), (nbody, 3))
    cfrc_ext = numba.carray(float_pointer(addresses[A_CFRC_EXT]), (nbody, 6))
    ctrl = numba.carray(float_pointer(addresses[A_CTRL]), 7)
    qvel = numba.carray(float_pointer(addresses[A_QVEL]), nv)
    xfrc = numba.carray(float_pointer(addresses[A_XFRC]), (nbody, 6))
    qfrc = numba.carray(float_pointer(addresses[A_QFRC]), nv)
    jacp = numba.carray(float_pointer(addresses[A_JACP]), (3, nv))
    for j in range(7):
        ctrl[j] = action[j]
    gear = ix[IX_GEAR_TASK] != 0
    dt = st[DT]
    for _ in range(ix[IX_SUBSTEPS]):
        _apply_task_forces(addresses, time_s, st, ix, moves, tremor, jacp, sensordata, site_xpos, qvel, xfrc, qfrc)
        call_mj_step(addresses[A_STEP2], addresses[A_MODEL], addresses[A_DATA])
        time_s = time_s + dt  # what mj_step2 does to d->time
        call_mj_step(addresses[A_STEP1], addresses[A_MODEL], addresses[A_DATA])
        if gear:
            _gear_state(time_s, st, ix, site_xpos)
    _observe(st, ix, sensordata, site_xpos, site_xmat, xipos, cfrc_ext, out)
    status = 0
    done = st[FINISHED] != 0.0
    if gear and done and not math.isnan(st[SEATED_TIME]):
        status |= TERMINATED
    if done or time_s >= st[MAX_DURATION] - 0.5 * dt:
        status |= END_OF_EPISODE
    return status


if AVAILABLE:
    call_mj_step = compiled.call_mj_step
    call_mj_jac_site = _build_call_mj_jac_site()
    float_pointer = _build_float_pointer()
    _JIT = compiled.jit(nogil=True)
    _smoothstep = _JIT(_smoothstep)
    _finish = _JIT(_finish)
    _intention_update = _JIT(_intention_update)
    _apply_task_forces = _JIT(_apply_task_forces)
    _gear_state = _JIT(_gear_state)
    _observe = _JIT(_observe)
    advance = _JIT(_advance)
else:
    advance = None


# ------------------------------------------------------- the env's side
class StepKernel:
    """The flat state of one env and the views of its MjData that :func:`advance` works on.

    :meth:`push` copies the env's Python state in (at reset, or when
    switching to the compiled path), :meth:`pull` writes it back.
    """

    def __init__(self, env) -> None:
        m, d = env.model, env.data
        self.env = env
        self.data = d
        self.state = np.zeros(STATE_SIZE)
        self.index = np.zeros(IX_SIZE, dtype=np.int64)
        self.jacp = np.zeros((3, m.nv))
        # the arrays the kernel works on, by address: they must stay alive as long as this object
        self._arrays = (d.sensordata, d.site_xpos, d.site_xmat, d.xipos, d.cfrc_ext, d.ctrl, d.qvel, d.xfrc_applied,
                        d.qfrc_applied, self.jacp)
        for array in self._arrays:
            assert array.flags.c_contiguous and array.dtype == np.float64
        self.addresses = np.array([*_ADDRESSES, int(m._address), int(d._address), *(a.ctypes.data for a in self._arrays)],
                                  dtype=np.int64)
        assert self.addresses.size == A_SIZE
        self.index[IX_NV], self.index[IX_NSITE], self.index[IX_NBODY] = m.nv, m.nsite, m.nbody
        self.index[IX_NSENSORDATA] = m.nsensordata
        self.state[TORQUE_LIMIT : TORQUE_LIMIT + 7] = P.JOINT_TORQUE_MAX_N_M
        assert m.nu == 7, "the kernel writes 7 controls"
        self.moves = np.zeros((0, M_COLUMNS))
        self.tremor = np.zeros((1, 3))
        self.arguments = (self.addresses, self.state, self.index, self.moves, self.tremor)
        self.synced_step = env.step_count  # when the Python objects last held the kernel's state (steps count)

    def advance(self, action: np.ndarray, out: np.ndarray) -> int:
        """One control period (:func:`advance`; the env calls it directly with :attr:`arguments`, as here)."""
        return advance(action, self.data.time, out, *self.arguments)

    # ------------------------------------------------------ state copies
    def push(self) -> None:
        """Copy the env's Python state (parameters, per-step state, the intention) into the flat vectors."""
        env = self.env
        st, ix = self.state, self.index
        gear = hasattr(env, "_gear_body")
        ix[IX_GEAR_TASK] = int(gear)
        ix[IX_WALLS_ON] = int(bool(getattr(env, "_walls_on", False)))
        ix[IX_DAMPED] = int(env._human_damped)
        ix[IX_FRICTION] = int(env._friction_residual is not None)
        ix[IX_HANDLE_SITE] = env._handle_site
        ix[IX_SENSOR_SITE] = env._sensor_site
        ix[IX_HANDLE_BODY] = env._handle_body
        ix[IX_TARE_LEVER_BODY] = -1 if env._tare_lever_body is None else env._tare_lever_body
        if gear:
            ix[IX_GEAR_BOTTOM_SITE] = env._gear_bottom_site
            ix[IX_SEAT_SITE] = env._seat_site
            ix[IX_GEAR_CENTER_SITE] = env._gear_center_site
            ix[IX_SHAFT_TOP_SITE] = env._shaft_top_site
            ix[IX_GEAR_BODY] = env._gear_body
        ix[IX_TREMOR_LAST] = env._tremor_last
        st[DT] = env._dt
        st[STIFFNESS_BASE : STIFFNESS_BASE + 3] = env._stiffness_base_list
        st[STIFFENING_GAIN] = env._stiffening_gain
        st[DAMPING : DAMPING + 3] = env._human_damping_list
        if not gear:
            st[WALL_LOWER], st[WALL_UPPER] = env._wall_lower, env._wall_upper
            st[WALL_STIFFNESS], st[WALL_DAMPING] = env._wall_k, env._wall_d
        st[MAX_DURATION] = env._max_duration
        st[TARE_WEIGHT] = env._tare_weight_N
        st[TARE_LEVER_WEIGHT] = env._tare_lever_weight_N
        st[SEAT_TOLERANCE] = getattr(env, "_seat_tolerance", 0.0)
        # with a friction residual the env evaluates it with NumPy before each physics step (one per call)
        ix[IX_SUBSTEPS] = 1 if env._friction_residual is not None else env._substeps
        self.tremor = np.ascontiguousarray(env._tremor, dtype=float)
        # per-step state
        st[FORCE : FORCE + 3] = env._force
        st[GOAL : GOAL + 3] = env._goal
        st[STIFFNESS : STIFFNESS + 3] = env._stiffness_now
        st[WALL_FORCE : WALL_FORCE + 3] = env._wall_force
        st[WALL_ACTIVE] = env._wall_active
        st[WALL_PENETRATION] = env._wall_penetration
        st[QFRC_ON] = float(env._qfrc_applied_on)
        if gear:
            st[SEATED], st[ENGAGED] = float(env._seated), float(env._engaged)
            st[SEATED_TIME] = math.nan if env._seated_time is None else env._seated_time
            st[ENGAGED_TIME] = math.nan if env._engaged_time is None else env._engaged_time
            st[HEIGHT_ABOVE_SEAT], st[RADIAL_OFFSET] = env._height_above_seat, env._radial_offset
        # the intention and its move table
        human = env._intention
        moves = np.zeros((len(human.moves), M_COLUMNS))
        for row, move in zip(moves, human.moves):
            row[M_END : M_END + 3] = move.end_m
            row[M_DURATION] = move.duration_s
            row[M_TARGET : M_TARGET + 3] = move.target_m
            for axis in move.target_axes:
                row[M_AXIS + axis] = 1.0
            row[M_TOLERANCE] = move.arrival_tolerance_m
            row[M_LATERAL] = math.nan if move.lateral_time_constant_s is None else move.lateral_time_constant_s
            row[M_UNTIL_SEATED] = float(move.until_seated)
            row[M_TIMEOUT] = human.arrival_timeout_s if move.timeout_s is None else move.timeout_s
        for row, record in zip(moves, human.records):
            row[M_RECORD_START] = record.start_time_s
            row[M_RECORD_INTENTION_END] = record.intention_end_time_s
            row[M_RECORD_ARRIVAL] = math.nan if record.arrival_time_s is None else record.arrival_time_s
            row[M_RECORD_GAVE_UP] = float(record.gave_up)
        self.moves = moves
        self.arguments = (self.addresses, self.state, self.index, self.moves, self.tremor)
        st[DWELL] = human.dwell_s
        st[REACTION_DELAY] = human.reaction_delay_s
        st[MOVE_INDEX] = human.index
        st[CURRENT] = -1.0 if human._current is None else float(human.index)
        st[FINISHED] = float(human.finished)
        st[NEXT_START] = human.next_start_s
        st[MOVE_START] = human._start_s
        st[LAST_TIME] = getattr(human, "_last_time_s", 0.0)
        st[ARRIVED] = math.nan if human._arrived_s is None else human._arrived_s
        st[FROM : FROM + 3] = human._from
        st[CORRECTION : CORRECTION + 2] = getattr(human, "_correction", (0.0, 0.0))
        st[POSITION : POSITION + 3] = human.position
        st[VELOCITY : VELOCITY + 3] = human.velocity
        st[STIFFENING] = human.stiffening
        self.synced_step = env.step_count

    def pull(self) -> None:
        """Write the flat state back into the env's Python objects (no-op when they are current).

        Every compiled step makes them stale: env.step_count counts the steps.
        """
        env = self.env
        if self.synced_step == env.step_count:
            return
        st = self.state.tolist()
        env._force = tuple(st[FORCE : FORCE + 3])
        env._goal = tuple(st[GOAL : GOAL + 3])
        env._stiffness_now = tuple(st[STIFFNESS : STIFFNESS + 3])
        env._wall_force = st[WALL_FORCE : WALL_FORCE + 3]
        env._wall_active = st[WALL_ACTIVE]
        env._wall_penetration = st[WALL_PENETRATION]
        env._qfrc_applied_on = st[QFRC_ON] != 0.0
        if self.index[IX_GEAR_TASK]:
            env._seated, env._engaged = st[SEATED] != 0.0, st[ENGAGED] != 0.0
            env._seated_time = None if math.isnan(st[SEATED_TIME]) else st[SEATED_TIME]
            env._engaged_time = None if math.isnan(st[ENGAGED_TIME]) else st[ENGAGED_TIME]
            env._height_above_seat, env._radial_offset = st[HEIGHT_ABOVE_SEAT], st[RADIAL_OFFSET]
        human = env._intention
        human.index = int(st[MOVE_INDEX])
        human._current = None if st[CURRENT] < 0.0 else human.moves[int(st[CURRENT])]
        human.finished = st[FINISHED] != 0.0
        human.next_start_s = st[NEXT_START]
        human._start_s = st[MOVE_START]
        human._last_time_s = st[LAST_TIME]
        human._arrived_s = None if math.isnan(st[ARRIVED]) else st[ARRIVED]
        human._from = st[FROM : FROM + 3]
        human._correction = st[CORRECTION : CORRECTION + 2]
        human.position = st[POSITION : POSITION + 3]
        human.velocity = st[VELOCITY : VELOCITY + 3]
        human.stiffening = st[STIFFENING]
        started = min(human.index + 1, len(human.moves))
        human.records = [
            MoveRecord(
                move.label,
                row[M_RECORD_START],
                row[M_RECORD_INTENTION_END],
                None if math.isnan(row[M_RECORD_ARRIVAL]) else row[M_RECORD_ARRIVAL],
                row[M_RECORD_GAVE_UP] != 0.0,
            )
            for move, row in zip(human.moves[:started], self.moves.tolist())
        ]
        self.synced_step = env.step_count
