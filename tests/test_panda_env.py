"""PandaHumanGuidance-v0 / PandaGearAssembly-v0: low-level layer, FT sensor, walls, gear fit, contract, closed loop."""

from __future__ import annotations

import json
import warnings

import gymnasium
import mujoco
import numpy as np
import pytest

import interaction_bench  # noqa: F401
from interaction_bench import make_controller, rollout
from interaction_bench.catalog import validate_task_options
from interaction_bench.rollout import to_jsonable
from interaction_bench.tasks.panda_human import parameters as P

GUIDANCE = "interaction_bench/PandaHumanGuidance-v0"
GEAR = "interaction_bench/PandaGearAssembly-v0"
#: a human who stands still: no move within the test, no tremor
STILL_HUMAN = {"initial_hold_s": 10.0, "tremor_rms_m": 0.0}


def _joint_hold(env, target, kp=(400, 400, 400, 400, 60, 60, 60), kd=(40, 40, 40, 40, 4, 4, 4)):
    """A stiff joint PD (test helper) holding ``target``; returns the last (obs, info)."""
    kp, kd = np.asarray(kp, float), np.asarray(kd, float)
    observation, info = None, None

    def step(obs):
        torque = kp * (target - obs["joint_position_rad"]) - kd * obs["joint_velocity_rad_s"]
        return env.step(np.clip(torque, -np.array(P.JOINT_TORQUE_MAX_N_M), P.JOINT_TORQUE_MAX_N_M))

    return step


# ---------------------------------------------------------- low-level layer
@pytest.mark.parametrize("task", [GUIDANCE, GEAR])
def test_gravity_compensation_alone_keeps_the_arm_still(task):
    env = gymnasium.make(task, **STILL_HUMAN)
    observation, _ = env.reset(seed=0)
    start = observation["joint_position_rad"].copy()
    for _ in range(2000):  # 2 s of zero commanded torque
        observation, *_ = env.step(np.zeros(7))
    drift = float(np.max(np.abs(observation["joint_position_rad"] - start)))
    assert drift < 1e-9  # stated bound; measured ~1e-13 rad over 2 s
    assert np.max(np.abs(observation["interaction_force_N"])) < 1e-9  # tared: the tool's weight reads zero
    assert np.max(np.abs(observation["interaction_torque_N_m"])) < 1e-9
    env.close()


def test_without_gravity_compensation_the_arm_falls():
    env = gymnasium.make(GUIDANCE, gravity_compensation=False, **STILL_HUMAN)
    observation, _ = env.reset(seed=0)
    start = observation["joint_position_rad"].copy()
    for _ in range(200):
        observation, *_ = env.step(np.zeros(7))
    assert np.max(np.abs(observation["joint_position_rad"] - start)) > 1e-2
    assert not env.unwrapped.task_info["gravity_compensated"]
    env.close()


def test_friction_compensation_cancels_the_plant_friction_and_uncompensated_friction_brakes():
    def kinetic_energy_ratio(**options):
        """Kinetic energy after 0.3 s of coasting (zero command) over the initial one."""
        env = gymnasium.make(GUIDANCE, **STILL_HUMAN, **options)
        env.reset(seed=0)
        model, data = env.unwrapped.model, env.unwrapped.data
        data.qvel[:7] = [0.5, -0.3, 0.4, 0.3, -0.6, 0.5, 0.8]
        mujoco.mj_forward(model, data)
        mass = np.zeros((7, 7))

        def energy():
            mujoco.mj_fullM(model, data, mass)
            return 0.5 * data.qvel[:7] @ mass @ data.qvel[:7]

        start = energy()
        for _ in range(300):
            env.step(np.zeros(7))
        # the human (a spring at the start pose) stores some energy: count it
        truth = env.unwrapped._ground_truth()
        spring = 0.5 * np.sum(truth["human_stiffness_N_per_m"] * (truth["human_intention_m"] - truth["handle_position_m"]) ** 2)
        ratio = (energy() + spring) / start
        env.close()
        return ratio

    assert kinetic_energy_ratio() == pytest.approx(1.0, abs=5e-3)  # compensated: no loss (measured -0.3 %: integrator)
    braked = kinetic_energy_ratio(friction_compensation=False)
    assert braked < 0.6  # Gaz et al.'s friction (0.3-1.3 N m per joint) dissipates it (measured 0.52)
    half = kinetic_energy_ratio(friction_compensation=False, joint_friction_offset=-0.5)
    assert braked < half < 0.8
    # the same residual friction (0.5 tau_f) two ways: half the friction uncompensated, 1.5x compensated
    assert kinetic_energy_ratio(joint_friction_offset=0.5) == pytest.approx(half, rel=1e-9)
    # over-compensation (the true friction is half the nominal one) injects energy
    assert kinetic_energy_ratio(joint_friction_offset=-0.5) > 1.2


# -------------------------------------------------------- the FT sensor
@pytest.mark.parametrize("task", [GUIDANCE, GEAR])
def test_sensor_reads_the_human_spring_force_in_sign_and_world_frame(task):
    env = gymnasium.make(task, **STILL_HUMAN)
    base = env.unwrapped
    observation, _ = env.reset(seed=0)
    # hold the arm away from where the human's hand rests: the spring pulls back along all axes
    target = observation["joint_position_rad"] + np.array([0.06, 0.05, -0.04, -0.06, 0.05, 0.04, 0.3])
    step = _joint_hold(env, target)
    for _ in range(1500):
        observation, _, _, _, info = step(observation)
    truth = info["ground_truth"]
    expected = np.array(P.HUMAN_STIFFNESS_N_PER_M) * (truth["human_intention_m"] - truth["handle_position_m"])
    assert np.allclose(truth["human_force_N"], expected, atol=1e-12)  # Eq. (22), per world axis
    assert np.min(np.abs(expected)) > 2.0  # a real force on every axis (frame errors cannot hide)
    assert np.allclose(observation["interaction_force_N"], expected, atol=2e-4)  # static: the sensor is exact
    # a pure force at the grasp point: no torque about it (the gear's weight is tared too)
    assert np.allclose(observation["interaction_torque_N_m"], 0.0, atol=2e-4)
    # the handle is rotated (joint 7 turned 0.3 rad): the raw site-frame reading differs from the world force
    raw = base.data.sensordata[base._force_adr : base._force_adr + 3]
    assert np.max(np.abs(-raw - expected)) > 1.0
    env.close()


# ------------------------------------------------------------- the walls
class _JointDamping:
    """A controller that ignores the walls: gravity-compensated arm with light joint damping."""

    name = "joint_damping"

    def reset(self, task_info):
        pass

    def act(self, observation, info):
        return -3.0 * observation["joint_velocity_rad_s"]


def _push_towards_upper_wall(virtual_walls: bool):
    # a human aiming 10 cm past the upper wall drags the compliant arm up
    env = gymnasium.make(
        GUIDANCE, slow_cycles=1, fast_cycles=0, target_overshoot_m=0.1, tremor_rms_m=0.0,
        virtual_walls=virtual_walls, dwell_s=1.0, max_episode_duration_s=5.0,
    )
    result = rollout(env, _JointDamping(), seed=0)
    env.close()
    return float(np.max(result.trajectory.info["ground_truth.handle_z_m"])), result


def test_virtual_wall_stops_the_handle_even_when_the_controller_ignores_it():
    top_with_wall, result = _push_towards_upper_wall(True)
    top_without, _ = _push_towards_upper_wall(False)
    assert top_without > P.WALL_UPPER_M + 0.06  # the human really pushes far past the wall
    # k = 2e4 N/m against ~32 N of human pull: a few mm, as the metric reports
    assert top_with_wall < P.WALL_UPPER_M + 0.006
    assert result.metrics["wall_violation_m"] == pytest.approx(top_with_wall - P.WALL_UPPER_M, abs=1e-9)
    walls = result.trajectory.observations["virtual_wall_active"][:, 0]
    assert walls.max() == 1.0 and walls[0] == 0.0
    # the wall acts through the motors: the FT sensor does not see the wall force
    active = walls > 0
    wall_force = result.trajectory.observations["virtual_wall_force_N"][active, 2]
    assert wall_force.min() < -10.0


# ------------------------------------------------------------- gear fit
def _lower_gear(offset_m: float) -> tuple[float, float]:
    """Push the gear straight down onto the shaft at a lateral offset; return (height above seat, seated).

    The episode starts with the gear 2 cm above the shaft tip, shifted by
    ``offset_m`` along x; the human holds still there (their spring keeps the
    offset and pulls back up, ~320 N/m), and a test controller pushes down with
    at most 60 N along a slow setpoint ramp while a stiff PD holds x, y and the orientation.
    """
    seated_handle = np.array(P.SHAFT_POSITION_M + (P.TABLE_HEIGHT_M + P.SHAFT_SHOULDER_HEIGHT_M + P.GEAR_HOLDER_LENGTH_M + P.GEAR_THICKNESS_M,))
    start = seated_handle + np.array([offset_m, 0.0, P.SHAFT_LENGTH_M + 0.02])
    env = gymnasium.make(GEAR, start_position_m=tuple(start), **STILL_HUMAN)
    observation, _ = env.reset(seed=0)
    info = env.unwrapped.task_info
    assert np.allclose(info["motion"]["seated_handle_position_m"], seated_handle)
    model = mujoco.MjModel.from_xml_string(info["nominal_robot_mjcf"])
    data = mujoco.MjData(model)
    site = model.site("handle").id
    jacp, jacr = np.zeros((3, 7)), np.zeros((3, 7))
    rotation_goal = np.array(info["end_effector_rotation"])
    goal = np.array([start[0], start[1], seated_handle[2] - 0.03])  # 3 cm below the seat: the 60 N cap pushes
    limits = np.array(P.JOINT_TORQUE_MAX_N_M)
    for k in range(2500):
        data.qpos[:] = observation["joint_position_rad"]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jacp, jacr, site)
        rotation = data.site_xmat[site].reshape(3, 3)
        skew = rotation_goal @ rotation.T
        rotation_error = 0.5 * np.array([skew[2, 1] - skew[1, 2], skew[0, 2] - skew[2, 0], skew[1, 0] - skew[0, 1]])
        force = 3000.0 * (goal - observation["end_effector_position_m"]) - 150.0 * observation["end_effector_velocity_m_s"]
        # a slow descent (5 cm/s setpoint ramp) so the lateral hold stays tight; at most 60 N down
        z_reference = max(start[2] - 0.05 * k * 1e-3, goal[2])
        force[2] = np.clip(force[2] + 3000.0 * (z_reference - goal[2]), -60.0, 60.0)
        moment = 400.0 * rotation_error - 12.0 * observation["end_effector_angular_velocity_rad_s"]
        torque = jacp.T @ force + jacr.T @ moment - 2.0 * observation["joint_velocity_rad_s"]
        observation, _, _, _, step_info = env.step(np.clip(torque, -limits, limits))
    env.close()
    return step_info["ground_truth"]["gear_height_above_seat_m"], step_info["ground_truth"]["seated"]


def test_gear_goes_down_the_shaft_only_when_aligned_within_the_clearance_and_chamfer():
    # capture radius = clearance (0.5 mm) + chamfer (2 mm): the chamfer guides the bore in
    for offset in (0.0, 0.002):
        height, seated = _lower_gear(offset)
        assert seated == 1.0 and height < 1e-3, offset
    # 3 mm off the axis: the bore's edge lands on the shaft's flat tip and stays there
    height, seated = _lower_gear(0.003)
    assert seated == 0.0
    assert height == pytest.approx(P.SHAFT_LENGTH_M, abs=0.001)


def test_gear_contact_force_truth_is_the_force_the_last_physics_step_solved():
    """``contact_force_N`` = sum over fixture contacts of ``mj_contactForce`` right after that step's ``mj_step2``.

    Recomputed on a copy of the state before each step, with the forces the
    step applied. (Reading the contacts after ``mj_step1`` instead pairs the new
    contacts with the old solve: off by up to ~1e6 N when the contact set changes.)
    """
    import copy

    env = gymnasium.make(GEAR, approach_duration_s=1.0, descent_duration_s=1.0, dwell_s=0.1)
    base = env.unwrapped  # the compiled path where available (test_panda_speed: the Python path gives the same)
    controller = make_controller(GEAR, "admittance")
    observation, info = env.reset(seed=0)
    controller.reset(base.task_info)
    m, d = base.model, base.data
    fixtures = base._fixture_geoms
    checked = changes = 0
    previous_ncon = 0
    wrench = np.zeros(6)
    while True:
        action = controller.act(observation, {k: v for k, v in info.items() if k != "ground_truth"})
        before = copy.copy(d) if d.ncon else None  # the step solves the contacts found at its start
        observation, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
        if before is None:
            assert not np.any(info["ground_truth"]["contact_force_N"]), "no contact in the step, no contact force"
            continue
        before.ctrl[:], before.xfrc_applied[:], before.qfrc_applied[:] = d.ctrl, d.xfrc_applied, d.qfrc_applied
        mujoco.mj_step2(m, before)
        expected = np.zeros(3)
        for i in range(before.ncon):
            contact = before.contact[i]
            g1, g2 = int(contact.geom[0]), int(contact.geom[1])
            if g1 in fixtures or g2 in fixtures:
                mujoco.mj_contactForce(m, before, i, wrench)
                on_geom2 = contact.frame.reshape(3, 3).T @ wrench[:3]  # the force on geom2, world frame
                expected += -on_geom2 if g2 in fixtures else on_geom2
        np.testing.assert_allclose(info["ground_truth"]["contact_force_N"], expected, rtol=1e-9, atol=1e-9)
        checked += 1
        changes += d.ncon != previous_ncon
        previous_ncon = d.ncon
    assert info["ground_truth"]["seated"] == 1.0 and checked > 300 and changes > 20, (checked, changes)
    env.close()


# ------------------------------------------------------- contract
def test_bad_actions_and_options_raise_value_errors():
    env = gymnasium.make(GUIDANCE)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(6))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([0, 0, np.nan, 0, 0, 0, 0]))
    with pytest.raises(ValueError, match="inf"):
        env.step(np.array([0, 0, 0, 0, 0, np.inf, 0]))
    _, _, _, _, info = env.step(np.array([200.0, 0, 0, 0, 0, 0, -30.0]))  # out of range: clipped and counted
    assert info["action_clipped"] and info["action_clipped_count"] == 1
    with pytest.raises(ValueError, match="physics_timestep_s"):
        env.reset(options={"physics_timestep_s": 0.0005})  # construction-only
    env.close()
    for bad in (
        {"human_stiffness_scale": (1.0, 1.0)},
        {"human_stiffness_scale": (1.0, 1.0, 9.0)},
        {"wall_lower_m": 0.6, "wall_upper_m": 0.5},
        {"physics_timestep_s": 0.0003},
        {"tremor_rms_m": float("nan")},
        {"realism": "perfect"},
        {"human_stiffness_offset": 0.9},
        {"no_such_option": 1},
    ):
        with pytest.raises(ValueError):
            validate_task_options(GUIDANCE, bad)
    with pytest.raises(ValueError):
        validate_task_options(GEAR, {"radial_clearance_m": 0.01})
    with pytest.raises(ValueError):
        make_controller(GUIDANCE, "admittance", admittance_mass_kg=-1.0)


def test_divergence_ends_the_episode_with_a_reason():
    env = gymnasium.make(GUIDANCE)
    env.reset(seed=0)
    env.unwrapped.data.qvel[2] = 1e30
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        observation, _, terminated, truncated, info = env.step(np.zeros(7))
    assert truncated and not terminated
    assert "divergence" in info["failure"] and "mjWARN_BADQ" in info["failure"]
    assert all(np.all(np.isfinite(v)) for v in observation.values())
    env.close()


@pytest.mark.parametrize("realism", ["ideal", "lab"])
def test_same_seed_gives_the_same_trajectory_another_seed_another_human(realism):
    def run(seed):
        env = gymnasium.make(GEAR, realism=realism, max_episode_duration_s=1.0, initial_hold_s=0.1)
        result = rollout(env, make_controller(GEAR, "admittance"), seed=seed, max_steps=800)
        env.close()
        return result.trajectory

    first, second, other = run(3), run(3), run(4)
    assert np.array_equal(first.states, second.states)
    for key, value in first.observations.items():
        assert np.array_equal(value, second.observations[key]), key
    # another seed: another tremor (and aiming error)
    assert not np.array_equal(first.info["ground_truth.human_intention_m"], other.info["ground_truth.human_intention_m"])


def test_realism_draws_the_human_stiffness_and_the_gear_mass_per_episode():
    env = gymnasium.make(GEAR, human_stiffness_spread=0.3, gear_mass_offset=0.5, **STILL_HUMAN)
    _, info = env.reset(seed=1)
    plant = info["ground_truth"]["plant"]
    stiffness = np.asarray(plant["human_stiffness"])
    nominal = np.array(P.HUMAN_STIFFNESS_N_PER_M)
    assert np.all(np.abs(stiffness / nominal - 1.0) <= 0.3) and not np.allclose(stiffness, nominal)
    assert np.allclose(info["ground_truth"]["human_stiffness_N_per_m"], stiffness)
    assert plant["gear_mass"] == pytest.approx(1.5 * P.GEAR_MASS_KG)
    # the compensation uses the nominal gear: the arm now sags under the extra 0.1 kg
    observation, _ = env.reset(seed=1)
    start = observation["end_effector_position_m"][2]
    for _ in range(300):
        observation, *_ = env.step(np.zeros(7))
    assert observation["end_effector_position_m"][2] < start - 1e-3
    assert env.unwrapped.task_info["payload"]["gear_mass_nominal_kg"] == P.GEAR_MASS_KG
    env.close()


def test_task_info_publishes_the_contract_of_core_api_section_3():
    env = gymnasium.make(GUIDANCE)
    observation, _ = env.reset(seed=0)
    info = env.unwrapped.task_info
    for key in ("nominal_robot_mjcf", "joint_names", "end_effector_site", "handle_site", "torque_limits_N_m",
                "control_period_s", "gravity_compensated", "human_stiffness_nominal_N_per_m", "virtual_walls", "frames"):
        assert key in info, key
    assert info["control_period_s"] == 0.001 and info["gravity_compensated"] is True
    assert info["human_stiffness_nominal_N_per_m"] == [1002.0, 250.0, 320.0]
    assert info["virtual_walls"]["lower_m"] == 0.3 and info["virtual_walls"]["upper_m"] == 0.7
    assert info["torque_limits_N_m"] == [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
    model = mujoco.MjModel.from_xml_string(info["nominal_robot_mjcf"])
    data = mujoco.MjData(model)
    data.qpos[:] = observation["joint_position_rad"]
    mujoco.mj_kinematics(model, data)
    assert np.allclose(data.site_xpos[model.site(info["end_effector_site"]).id], observation["end_effector_position_m"], atol=1e-12)
    assert set(observation) >= {"joint_position_rad", "joint_velocity_rad_s", "end_effector_position_m",
                                "end_effector_quaternion", "end_effector_velocity_m_s",
                                "end_effector_angular_velocity_rad_s", "interaction_force_N",
                                "interaction_torque_N_m", "virtual_wall_active"}
    env.close()
    # no leak of the truth: a drawn human stiffness and gear mass stay out of task_info
    env = gymnasium.make(GEAR, human_stiffness_offset=0.3, gear_mass_offset=0.5)
    _, reset_info = env.reset(seed=0)
    info = env.unwrapped.task_info
    assert info["human_stiffness_nominal_N_per_m"] == [1002.0, 250.0, 320.0]
    assert info["payload"]["gear_mass_nominal_kg"] == P.GEAR_MASS_KG
    text = json.dumps(to_jsonable({k: v for k, v in info.items() if k != "nominal_robot_mjcf"}))
    assert str(round(1002.0 * 1.3, 1)) not in text and "ground_truth" not in text
    assert f'mass="{P.GEAR_MASS_KG:.10g}"' in info["nominal_robot_mjcf"]
    assert np.allclose(reset_info["ground_truth"]["plant"]["human_stiffness"], 1.3 * np.array([1002.0, 250.0, 320.0]))
    env.close()


# ------------------------------------------------------------- closed loop
def test_admittance_follows_the_human_between_the_walls():
    env = gymnasium.make(GUIDANCE, slow_cycles=1, fast_cycles=1)
    result = rollout(env, make_controller(GUIDANCE, "admittance"), seed=0)
    m = result.metrics
    assert m["failure"] is None and m["moves_reached"] == m["moves_total"] == 4
    assert all(0.5 < t < 3.5 for t in m["time_to_target_s"])
    assert 5.0 < m["human_effort_rms_N"] < 25.0 and m["human_effort_max_N"] < 50.0
    assert 0.0 < m["intention_lag_s"] < 0.4
    assert m["human_energy_J"] > 0.0  # the human drives the robot
    assert 0.0 < m["wall_violation_m"] < 0.01
    z = result.trajectory.info["ground_truth.handle_z_m"]
    assert z.max() > 0.69 and z.min() < 0.31  # really between the walls
    json.dumps(to_jsonable(m))
    env.close()


def test_admittance_seats_the_gear():
    env = gymnasium.make(GEAR)
    result = rollout(env, make_controller(GEAR, "admittance"), seed=0)
    m = result.metrics
    assert m["failure"] is None and m["seated"] is True
    assert 0.0 < m["insertion_time_s"] < 3.0 and m["task_time_s"] < 8.0
    assert result.trajectory.terminated  # success ends the episode
    env.close()


# --------------------------------------------------------------- rendering
@pytest.mark.parametrize(
    "task, step, geoms",
    [
        (GUIDANCE, 1800, ("link2_shell0", "link4_shell1", "joint2_housing", "handle_bar", "human_hand",
                          "human_forearm", "force_arrow", "wall_upper", "wall_lower")),
        (GEAR, 4300, ("link4_shell1", "handle_bar", "gear_tooth3", "shaft_body", "table_top", "force_arrow")),
    ],
)
def test_replayed_frames_show_the_panda_handle_human_force_walls_gear_and_shaft(task, step, geoms):
    env = gymnasium.make(task, render_mode="rgb_array", render_width=320, render_height=240)
    base = env.unwrapped
    result = rollout(env, make_controller(task, "admittance"), seed=0, max_steps=step + 1)
    extra = {key: column[step] for key, column in result.trajectory.info.items()}
    frame = base.render_state(result.trajectory.states[step], extra)
    assert frame.shape == (240, 320, 3) and frame.std() > 10
    renderer = base._renderer
    renderer.enable_segmentation_rendering()
    base.render_state(result.trajectory.states[step], extra)
    visible = set(np.unique(renderer.render()[..., 0]))
    renderer.disable_segmentation_rendering()
    for geom in geoms:
        assert base.model.geom(geom).id in visible, geom
    env.close()


def test_bench_reports_env_and_mujoco_step_rates():
    from interaction_bench.tasks.panda_human.bench import run_benchmarks

    figures = run_benchmarks(quick=True)
    for key in ("panda.env_steps_per_s", "panda.mj_steps_per_s", "panda.env_step_cost_mj_steps",
                "panda.gear_env_steps_per_s", "panda.gear_mj_steps_per_s"):
        assert figures[key] > 1.0, key
    assert figures["panda.mj_steps_per_s"] > figures["panda.env_steps_per_s"]
    assert figures["panda.gear_in_contact"] == 1.0
