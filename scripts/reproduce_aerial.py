"""Reproduce papers/001 Sec. IV (push-and-slide) in simulation: NMPC vs impedance + PI.

One command (from the repository root, in the project's venv)::

    python scripts/reproduce_aerial.py --out docs/figures/aerial          # about 10-15 min on 2 cores
    python scripts/reproduce_aerial.py --out runs/aerial_quick --quick     # smaller sweep, 3 seeds

It writes into ``--out``:

* ``fig3_<preset>.png`` / ``fig4_<preset>.png``: the paper's Fig. 3 (3 N, one
  translation) and Fig. 4 (5 N, two translations) in the surface frame F_S:
  normal force, position along the wall, friction force, lambda and sigma,
  with the NMPC's mode intervals shaded; NMPC solid, impedance_pi dotted,
  references dashed; presets ``lab`` and ``ideal`` (ideal plant and sensors
  with a contact reference 2 cm behind the wall, since a reference on the
  surface never triggers the paper's contact logic);
* ``seeds_lab_3N/`` and ``torque_term_lab/``: sweeps (``interaction-bench sweep``)
  of both controllers over 10 seeds under ``lab`` at 3 N, and of the NMPC with
  and without the contact-torque term of (2d)/(17b) under ``lab`` (whose FT
  sensor has a per-episode bias);
* ``sweep/``: the benchmark sweep friction x normal force x slide speed x seeds
  for both controllers (heatmaps and ``results.csv``); scale it with
  ``--sweep-seeds`` and by editing ``SWEEP_GRID`` below;
* ``convergence.json``: the quoted 3 N lab episodes again with the physics
  step halved (2 ms -> 1 ms);
* ``nmpc_lab_3N.mp4``: the NMPC's push-and-slide under ``lab`` with the true
  normal force and the mode (0 free flight, 1 static, 2 dynamic force control)
  as strips under the picture;
* ``seeds_lab_5N/`` and ``sfc_*``: static force control at 5 N (the Fig. 4
  finding): both controllers on Fig. 4 under ``lab`` over the seeds; Fig. 4 (lab,
  ideal) and the sweep's 5 N, mu_k 0.8 cell (seeds 0-1) with the default, with
  the SFC velocity weight of Table II's position pattern (the implementation
  before, ``static_force_velocity_weights=0.1,0``) and with DFC forced (the
  friction-envelope thresholds out of reach); ``sfc_fig4_lab.png`` compares
  the first two, ``sfc_mechanism.png`` shows the stuck-tip friction against
  the yaw torque (ideal plant, mu_k 0.8);
* ``summary.json``: every number quoted in docs/aerial_results.md (a run of
  some ``--parts`` updates its entries and keeps the others).

Sweeps resume: rerunning skips finished runs (so a changed controller needs a
fresh ``--out`` or the old sweep folders removed).

Parts (``--parts``, comma separated, default all): figures, seeds, torque,
sweep, convergence, video, sfc.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

TASK = "interaction_bench/AerialPushSlide-v0"
CONTROLLERS = ("nmpc", "impedance_pi")
PRESETS = {
    "lab": {"realism": "lab"},
    "ideal": {"realism": "ideal", "contact_reference_penetration_m": 0.02},
}
SCENARIOS = {"fig3": "fig3_3N", "fig4": "fig4_5N"}
#: benchmark sweep axes (friction x normal force x slide speed; static friction fixed at 1.0)
SWEEP_GRID = {
    "sliding_friction_coefficient": "0.4,0.55,0.8",
    "normal_force_N": "3,5",
    "slide_peak_speed_m_s": "0.3,0.6",
}
SWEEP_FIXED = {"realism": "lab", "static_friction_coefficient": "1.0"}
METRICS = ("normal_force_rmse_N", "detachments", "peak_impact_force_N", "lateral_position_rmse_m",
           "final_position_error_m", "attitude_error_rms_rad")
PARTS = ("figures", "seeds", "torque", "sweep", "convergence", "video", "sfc")
#: the static-force-control study: cases (task options) and NMPC variants (controller options)
SFC_CASES = {
    "fig4_lab": {"realism": "lab", "scenario": "fig4_5N"},
    "fig4_ideal": {**PRESETS["ideal"], "scenario": "fig4_5N"},
    "5N_mu0.8_lab": {**SWEEP_FIXED, "sliding_friction_coefficient": "0.8", "normal_force_N": "5",
                     "slide_peak_speed_m_s": "0.6"},
}
SFC_VARIANTS = {
    "default": {},
    "position_pattern": {"static_force_velocity_weights": "0.1,0"},  # the SFC velocity weight before the fix
    "dfc_forced": {"friction_force_thresholds_N": "50,60"},  # sigma stays 1: DFC throughout
}
#: the stuck-tip case of tests/test_aerial_nmpc_static_force.py (ideal plant, mu_s 1.0, mu_k 0.8, 5 N)
MECHANISM_CASE = {"realism": "ideal", "contact_reference_penetration_m": 0.02, "normal_force_N": 5.0,
                  "static_friction_coefficient": 1.0, "sliding_friction_coefficient": 0.8}
MODE_COLORS = {0: "#ffffff", 1: "#cfe2f3", 2: "#d9ead3"}


def episode(controller: str, options: dict, seed: int = 0, controller_options: dict | None = None, states=False):
    import gymnasium

    import interaction_bench  # noqa: F401
    from interaction_bench.catalog import make_controller
    from interaction_bench.rollout import rollout

    # max_episode_steps=-1: the scenario's own length (Fig. 4's two slides outlast the registered default)
    env = gymnasium.make(TASK, **options, max_episode_steps=-1, **({"render_mode": "rgb_array"} if states else {}))
    result = rollout(env, make_controller(TASK, controller, **(controller_options or {})), seed=seed,
                     record_states=states)
    return env, result


def surface_coordinates(trajectory):
    info = trajectory.task_info
    rotation = np.asarray(info["surface_rotation"])
    origin = np.asarray(info["surface_origin_m"])
    position = (trajectory.observations["end_effector_position_m"] - origin) @ rotation
    reference = (trajectory.observations["reference_position_m"] - origin) @ rotation
    friction = trajectory.info["ground_truth.friction_force_N"] @ rotation
    return position, reference, friction


def mode_intervals(time_s, mode):
    out, start = [], 0
    for k in range(1, len(mode) + 1):
        if k == len(mode) or mode[k] != mode[start]:
            out.append((time_s[start], time_s[min(k, len(time_s) - 1)], int(mode[start])))
            start = k
    return out


def comparison_figure(results: dict, title: str, path: Path, shading_label: str = "NMPC") -> None:
    """Fig. 3/4 panels in F_S; the first entry of ``results`` is drawn solid and gives the mode shading."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(5, 1, figsize=(9, 11), sharex=True)
    names = list(results)
    nmpc = results[names[0]].trajectory
    t_steps = nmpc.time_s[:-1]
    for ax in axes:
        for start, end, mode in mode_intervals(t_steps, nmpc.diagnostics["mode"]):
            ax.axvspan(start, end, color=MODE_COLORS[mode], zorder=0, lw=0)
        ax.grid(alpha=0.3)
    for name, style in zip(names, ("-", ":", "--")):
        trajectory = results[name].trajectory
        t = trajectory.time_s
        position, reference, friction = surface_coordinates(trajectory)
        axes[0].plot(t, trajectory.info["ground_truth.normal_force_N"], style, lw=1.2, label=name)
        axes[1].plot(t, position[:, 0], style, lw=1.2, label=name)
        axes[2].plot(t, position[:, 2], style, lw=1.2, label=name)
        axes[3].plot(t, np.linalg.norm(friction[:, :2], axis=1), style, lw=1.2, label=name)
    axes[0].plot(nmpc.time_s, np.linalg.norm(nmpc.observations["reference_force_N"], axis=1), "k--", lw=0.9,
                 label="reference (task)")
    _, reference, _ = surface_coordinates(nmpc)
    axes[1].plot(nmpc.time_s, reference[:, 0], "k--", lw=0.9, label="reference")
    axes[2].plot(nmpc.time_s, reference[:, 2], "k--", lw=0.9, label="reference")
    axes[4].plot(t_steps, nmpc.diagnostics["lambda"], "-", color="#1f77b4", label=f"lambda ({names[0]})")
    axes[4].plot(t_steps, nmpc.diagnostics["sigma"], "-", color="#d62728", label=f"sigma ({names[0]})")
    axes[4].plot(t_steps, nmpc.diagnostics["friction_envelope_N"] / 4.0, "-", color="#7f7f7f", lw=0.8,
                 label="friction envelope f_f / 4 N")
    labels = ["normal force [N]", "x_S (along wall) [m]", "z_S (into wall) [m]", "friction |f_xy| [N]",
              "selection factors"]
    for ax, label in zip(axes, labels):
        ax.set_ylabel(label, fontsize=9)
        ax.legend(fontsize=7, loc="upper right", frameon=False)
    axes[3].axhline(2.0, color="k", lw=0.6, ls="-.")
    axes[3].axhline(4.0, color="k", lw=0.6, ls="-.")
    axes[-1].set_xlabel(f"time [s]  (shading: {shading_label} mode — white free flight, blue static, green dynamic "
                        "force control)", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def metrics_row(result) -> dict:
    m = result.metrics
    row = {k: m.get(k) for k in METRICS}
    row["time_in_mode_s"] = m.get("time_in_mode_s")
    if isinstance(m.get("controller"), dict):
        row["solve_ms_median"] = m["controller"].get("solve_ms_median")
        row["qp_failures"] = m["controller"].get("qp_failures")
    return row


def run_sweep(out: Path, name: str, controllers: str, grid: dict, fixed: dict, seeds: str, workers: int,
              controller_set: dict | None = None) -> list[dict]:
    command = [sys.executable, "-m", "interaction_bench", "sweep", TASK, "--controllers", controllers,
               "--seeds", seeds, "--workers", str(workers), "--out", str(out / name), "--no-progress"]
    for key, value in grid.items():
        command += ["--grid", f"{key}={value}"]
    for key, value in fixed.items():
        command += ["--set", f"{key}={value}"]
    for key, value in (controller_set or {}).items():
        command += ["--controller-set", f"{key}={value}"]
    for metric in ("normal_force_rmse_N", "detachments", "peak_impact_force_N", "lateral_position_rmse_m"):
        command += ["--metric", metric]
    start = time.perf_counter()
    subprocess.run(command, check=True)
    print(f"sweep {name}: {time.perf_counter() - start:.0f} s")
    from interaction_bench.sweep import read_results

    return read_results(out / name / "results.jsonl")


def seed_table(rows: list[dict]) -> dict:
    out = {}
    for controller in sorted({r["controller"] for r in rows}):
        mine = [r for r in rows if r["controller"] == controller and r.get("status") == "ok"]
        table = {"runs": len(mine), "failed": len([r for r in rows if r["controller"] == controller]) - len(mine)}
        for metric in METRICS:
            values = np.array([r["metrics"].get(metric) for r in mine if r["metrics"].get(metric) is not None], float)
            if values.size:
                table[metric] = {"mean": float(values.mean()), "std": float(values.std()), "max": float(values.max()),
                                 "min": float(values.min())}
        table["total_detachments"] = int(sum(r["metrics"].get("detachments") or 0 for r in mine))
        out[controller] = table
    return out


def sweep_table(rows: list[dict]) -> list[dict]:
    cells: dict[tuple, list[dict]] = {}
    for row in rows:
        if row.get("status") != "ok":
            continue
        o = row["options"]
        key = (row["controller"], o["sliding_friction_coefficient"], o["normal_force_N"], o["slide_peak_speed_m_s"])
        cells.setdefault(key, []).append(row["metrics"])
    table = []
    for (controller, mu, force, speed), metrics in sorted(cells.items()):
        entry = {"controller": controller, "sliding_friction": mu, "normal_force_N": force, "slide_speed_m_s": speed,
                 "seeds": len(metrics)}
        for metric in ("normal_force_rmse_N", "detachments", "peak_impact_force_N", "lateral_position_rmse_m"):
            values = [m.get(metric) for m in metrics if m.get(metric) is not None]
            entry[metric] = float(np.mean(values)) if values else None
        table.append(entry)
    return table


def stuck_tip_series(result) -> dict:
    """Series of the static-force-control mechanism in F_S (x_S along the wall, horizontal)."""
    trajectory = result.trajectory
    info = trajectory.task_info
    rotation = np.asarray(info["surface_rotation"])
    origin = np.asarray(info["surface_origin_m"])
    q = trajectory.info["ground_truth.attitude_quaternion"]
    w, x, y, z = q.T
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))  # about z_W (= y_S, the wall's vertical)
    wrench = trajectory.info["ground_truth.actuator_wrench"]
    body_to_world = np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)
    force_world = np.einsum("kij,kj->ki", body_to_world, wrench[:, :3])
    return {
        "lateral_force_N": (force_world @ rotation)[:, 0],
        "time_s": trajectory.time_s,
        "friction_on_vehicle_N": -(trajectory.info["ground_truth.friction_force_N"] @ rotation)[:, 0],
        "actuator_yaw_torque_N_m": wrench[:, 5],  # body z ~ world z (small tilt)
        "yaw_rad": yaw,
        "tip_along_wall_m": ((trajectory.info["ground_truth.end_effector_position_m"] - origin) @ rotation)[:, 0],
        "reference_along_wall_m": ((trajectory.observations["reference_position_m"] - origin) @ rotation)[:, 0],
        "sliding": trajectory.info["ground_truth.sliding"],
        "in_contact": trajectory.info["ground_truth.in_contact"],
        "phase": trajectory.info["phase_index"],
        "sigma": np.append(trajectory.diagnostics["sigma"], np.nan),
        "disturbance_torque_z_N_m": np.append(trajectory.diagnostics["disturbance_torque_N_m"][:, 2], np.nan),
        "disturbance_force_xS_N": np.append(trajectory.diagnostics["disturbance_force_N"] @ rotation[:, 0], np.nan),
        # (15)'s correction in F_S, task convention (force on the wall), x_S component
        "force_correction_xS_N": np.append(trajectory.diagnostics["force_reference_correction_surface_N"][:, 0], np.nan),
    }


def stuck_tip_regression(series: dict, phases=(6,)) -> dict:
    """Least squares of the stuck tip's friction on the lateral actuator force and the yaw torque.

    The pivot constraint of a rigid body whose tip sticks at lever L (CoM offset neglected) gives
    f = -(J_z F_y + m L tau_z) / (J_z + m L^2); the contact-force error (14) assumes f = -F_y - Delta_f.
    """
    stuck = (series["sliding"] < 0.5) & (series["in_contact"] > 0.5) & np.isin(series["phase"], phases)
    if stuck.sum() < 10:
        return {"samples": int(stuck.sum())}
    f = series["friction_on_vehicle_N"][stuck]
    a = np.c_[series["lateral_force_N"][stuck], series["actuator_yaw_torque_N_m"][stuck], np.ones(stuck.sum())]
    coef, *_ = np.linalg.lstsq(a, f, rcond=None)
    residual = f - a @ coef
    return {"samples": int(stuck.sum()), "per_N_lateral_force": float(coef[0]), "per_N_m_yaw_torque": float(coef[1]),
            "r2": float(1.0 - residual.var() / f.var())}


def mechanism_figure(series: dict, title: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(5, 1, figsize=(9, 11), sharex=True)
    for label, s, style in zip(series, series.values(), ("-", ":")):
        t = s["time_s"]
        axes[0].plot(t, s["friction_on_vehicle_N"], style, lw=1.2, label=label)
        axes[1].plot(t, s["actuator_yaw_torque_N_m"], style, lw=1.2, label=f"{label}: actuator")
        axes[1].plot(t, s["disturbance_torque_z_N_m"], style, lw=0.8, label=f"{label}: EKF Delta tau_z")
        axes[2].plot(t, s["yaw_rad"], style, lw=1.2, label=label)
        axes[3].plot(t, 1e3 * (s["tip_along_wall_m"] - s["reference_along_wall_m"]), style, lw=1.2, label=label)
        slip = (s["sliding"] > 0.5) & (s["phase"] == 6)
        axes[3].plot(t[slip], 1e3 * (s["tip_along_wall_m"] - s["reference_along_wall_m"])[slip], "r.", ms=2)
        axes[4].plot(t, s["force_correction_xS_N"], style, lw=1.2, label=f"{label}: correction (15), x_S")
        axes[4].plot(t, s["disturbance_force_xS_N"], style, lw=0.8, label=f"{label}: EKF Delta f, x_S")
        axes[4].plot(t, s["sigma"], style, lw=0.8, color="k", label=f"{label}: sigma")
    labels = ["friction on the vehicle, x_S [N]", "yaw torque [N m]", "yaw [rad]", "tip - reference along wall [mm]",
              "[N] / sigma"]
    for ax, label in zip(axes, labels):
        ax.set_ylabel(label, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", frameon=False)
    axes[-1].set_xlabel("time [s]  (red dots: the tip slips during the hold after the slide)", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_video(env, result, path: Path) -> None:
    from interaction_bench.rendering import OverlayStrip, frame_indices, write_video as write

    trajectory = result.trajectory
    base = env.unwrapped
    strips = [
        OverlayStrip(trajectory.time_s, trajectory.info["ground_truth.normal_force_N"], base.render_width, 110,
                     "normal force [N]", 3.0, "commanded 3 N"),
        OverlayStrip(trajectory.time_s[:-1], trajectory.diagnostics["mode"], base.render_width, 110,
                     "mode 0/1/2"),
    ]
    frames = []
    for index in frame_indices(trajectory.time_s, 30, 1.0):
        picture = base.render_state(trajectory.states[index], {})
        t = float(trajectory.time_s[index])
        picture = np.concatenate([picture] + [strip.frame(t) for strip in strips], axis=0)
        frames.append(np.ascontiguousarray(picture[: picture.shape[0] // 2 * 2, : picture.shape[1] // 2 * 2]))
    write(path, frames, fps=30)


def sfc_study(out: Path, workers: int, seeds: int) -> dict:
    """Static force control at 5 N: variants x cases, the halved physics step, Fig. 4 under lab over
    ``seeds`` seeds for both controllers, the Fig. 4 and mechanism figures."""
    study: dict = {"cases": {}, "halved_step": {}}
    rows = run_sweep(out, "seeds_lab_5N", ",".join(CONTROLLERS), {}, {"realism": "lab", "scenario": "fig4_5N"},
                     ",".join(str(s) for s in range(seeds)), workers)
    study["seeds_lab_5N"] = seed_table(rows)
    rows_before = run_sweep(out, "seeds_lab_5N_position_pattern", "nmpc", {}, {"realism": "lab", "scenario": "fig4_5N"},
                            ",".join(str(s) for s in range(seeds)), workers, SFC_VARIANTS["position_pattern"])
    study["seeds_lab_5N"]["nmpc_position_pattern"] = seed_table(rows_before)["nmpc"]
    study["seeds_lab_5N_per_seed"] = sorted(
        ({"seed": r["seed"], "controller": r["controller"]} | {k: r["metrics"].get(k) for k in METRICS}
         for r in rows if r.get("status") == "ok"), key=lambda r: (r["seed"], r["controller"]))
    for case, task_options in SFC_CASES.items():
        seeds = "0" if task_options.get("realism") == "ideal" else "0,1"
        for variant, controller_options in SFC_VARIANTS.items():
            rows = run_sweep(out, f"sfc/{case}_{variant}", "nmpc", {}, task_options, seeds, workers, controller_options)
            study["cases"][f"{case}_{variant}"] = {**seed_table(rows)["nmpc"], "per_seed": [
                {k: r["metrics"].get(k) for k in (*METRICS, "time_in_mode_s")} | {"seed": r["seed"]} for r in rows]}
        if task_options.get("realism") != "ideal":
            rows = run_sweep(out, f"sfc/{case}_default_1ms", "nmpc", {}, {**task_options, "physics_timestep_s": "0.001"},
                             seeds, workers)
            study["halved_step"][case] = seed_table(rows)["nmpc"]
    # Fig. 4 under lab, seed 0: the default against the SFC velocity weight of the position pattern
    results = {}
    for variant in ("default", "position_pattern"):
        env, results[f"nmpc {variant}"] = episode("nmpc", {"realism": "lab", "scenario": "fig4_5N"},
                                                  controller_options=SFC_VARIANTS[variant])
        env.close()
    comparison_figure(results, "Fig. 4 (fig4_5N), lab, seed 0: NMPC (solid) vs NMPC with the SFC velocity weight of the "
                      "position pattern (dotted)", out / "sfc_fig4_lab.png", shading_label="default NMPC")
    # the mechanism: friction of the stuck tip against the yaw torque (ideal plant, mu_k 0.8, 5 N)
    series, study["stuck_tip_regression"] = {}, {}
    for variant in ("position_pattern", "default"):
        env, result = episode("nmpc", MECHANISM_CASE, controller_options=SFC_VARIANTS[variant])
        env.close()
        series[variant] = stuck_tip_series(result)
        study["stuck_tip_regression"][variant] = stuck_tip_regression(series[variant])
        study["cases"][f"mechanism_ideal_{variant}"] = metrics_row(result)
    mechanism_figure(series, "Static force control at 5 N (ideal plant, mu_s 1.0, mu_k 0.8): the tip sticks after the "
                     "slide (9.3 s)", out / "sfc_mechanism.png")
    return study


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="docs/figures/aerial")
    parser.add_argument("--quick", action="store_true", help="3 seeds, one sweep seed, no video")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seeds", type=int, default=10, help="seeds of the lab comparison at 3 N")
    parser.add_argument("--sweep-seeds", type=int, default=2)
    parser.add_argument("--parts", default=",".join(PARTS), help=f"comma-separated subset of {', '.join(PARTS)}")
    parser.add_argument("--skip-sweep", action="store_true")
    parser.add_argument("--skip-video", action="store_true")
    args = parser.parse_args(argv)
    parts = {p.strip() for p in args.parts.split(",") if p.strip()}
    unknown = sorted(parts - set(PARTS))
    if unknown or not parts or args.workers < 1 or args.seeds < 1 or args.sweep_seeds < 1:
        problem = (f"unknown part(s) {', '.join(unknown)} (choose from {', '.join(PARTS)})" if unknown or not parts
                   else "--workers, --seeds and --sweep-seeds must be >= 1")
        print(f"error: {problem}", file=sys.stderr)
        return 2
    if args.skip_sweep:
        parts.discard("sweep")
    if args.skip_video or args.quick:
        parts.discard("video")
    os.environ.setdefault("MUJOCO_GL", "egl")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seeds = 3 if args.quick else args.seeds
    summary_path = out / "summary.json"
    summary: dict = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    summary.setdefault("episodes", {})
    start_all = time.perf_counter()

    # 1. Figs. 3 and 4 under lab and ideal (seed 0)
    if "figures" in parts:
        for preset, preset_options in PRESETS.items():
            for figure, scenario in SCENARIOS.items():
                results = {}
                for controller in CONTROLLERS:
                    env, result = episode(controller, {**preset_options, "scenario": scenario})
                    env.close()
                    results[controller] = result
                    summary["episodes"][f"{figure}_{preset}_{controller}"] = metrics_row(result)
                comparison_figure(results, f"{figure.upper()} ({scenario}), preset '{preset}', seed 0: NMPC (solid) vs "
                                  "impedance_pi (dotted)", out / f"{figure}_{preset}.png")
                print(f"{figure} {preset}: " + ", ".join(
                    f"{c} rmse {summary['episodes'][f'{figure}_{preset}_{c}']['normal_force_rmse_N']:.3f} N"
                    for c in CONTROLLERS))

    # 2. lab preset over N seeds at 3 N: both controllers
    if "seeds" in parts:
        rows = run_sweep(out, "seeds_lab_3N", ",".join(CONTROLLERS), {}, {"realism": "lab"},
                         ",".join(str(s) for s in range(seeds)), args.workers)
        summary["seeds_lab_3N"] = seed_table(rows)

    # 3. contact-torque term with the lab preset's sensor bias
    if "torque" in parts:
        torque = {}
        for switch in ("false", "true"):
            rows = run_sweep(out, f"torque_term_lab_{switch}", "nmpc", {}, {"realism": "lab"},
                             ",".join(str(s) for s in range(min(seeds, 5))), args.workers,
                             {"contact_torque_term": switch})
            torque[switch] = seed_table(rows)["nmpc"]
        summary["contact_torque_term_lab"] = torque

    # 4. benchmark sweep: friction x force x slide speed x seeds, both controllers
    if "sweep" in parts:
        sweep_seeds = 1 if args.quick else args.sweep_seeds
        grid = dict(SWEEP_GRID)
        if args.quick:
            grid["sliding_friction_coefficient"] = "0.4,0.8"
        rows = run_sweep(out, "sweep", ",".join(CONTROLLERS), grid, SWEEP_FIXED,
                         ",".join(str(s) for s in range(sweep_seeds)), args.workers)
        summary["sweep"] = sweep_table(rows)

    # 5. convergence: the quoted 3 N lab episodes with the physics step halved
    if "convergence" in parts:
        convergence = {}
        for controller in CONTROLLERS:
            for step in (0.002, 0.001):
                env, result = episode(controller, {"realism": "lab", "physics_timestep_s": step})
                env.close()
                convergence[f"{controller}_{step}"] = metrics_row(result)
        summary["convergence"] = convergence
        (out / "convergence.json").write_text(json.dumps(convergence, indent=2, default=str))

    # 6. video: the NMPC under lab, force and mode strips
    if "video" in parts:
        env, result = episode("nmpc", {"realism": "lab"}, states=True)
        write_video(env, result, out / "nmpc_lab_3N.mp4")
        env.close()

    # 7. static force control at 5 N (the Fig. 4 finding)
    if "sfc" in parts:
        summary["sfc"] = sfc_study(out, args.workers, seeds)

    summary.setdefault("wall_time_s", {})
    if not isinstance(summary["wall_time_s"], dict):
        summary["wall_time_s"] = {"all parts (earlier run)": summary["wall_time_s"]}
    summary["wall_time_s"][",".join(p for p in PARTS if p in parts)] = time.perf_counter() - start_all
    summary_path.write_text(json.dumps(summary, indent=2, default=str))
    print(f"wrote {summary_path} in {time.perf_counter() - start_all:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
