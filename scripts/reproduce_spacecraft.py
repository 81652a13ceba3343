#!/usr/bin/env python3
"""Regenerate the spacecraft-sampling reproduction of papers/000 Sec. IV (Figs. 3-8).

Everything runs through the ``interaction-bench`` CLI (sweeps and single runs);
this script only orchestrates and draws the comparison figures.

    python scripts/reproduce_spacecraft.py --out runs/reproduce --figures docs/figures

Writes, under --out: the sweep folders (results.jsonl/csv, heatmaps) and run
folders (metrics.json, trajectory.npz); under --figures: fig3/fig5 heatmaps,
fig4/fig6 time series (robust vs PCAC), fig7/fig8 double sampling, and
``spacecraft_summary.json`` with every number quoted in docs/results.md.
``--grid N`` sets the sweep resolution (default 8, i.e. 8 x 8 as in the issue);
an interrupted run resumes (finished sweep runs are skipped).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

TASK = "interaction_bench/SpacecraftSampling-v0"
CLI = [sys.executable, "-m", "interaction_bench"]

SWEEPS = {
    "fig3_kelvin_voigt": {
        "set": ["contact_model=kelvin_voigt"],
        "grid": ["stiffness=log:300:2.7e5:{n}", "damping=log:0.35:1e3:{n}"],
    },
    "fig5_hunt_crossley": {
        "set": ["contact_model=hunt_crossley"],
        "grid": ["stiffness=log:300:2.7e5:{n}", "restitution=lin:0.1:1:{n}"],
    },
    # the robust controller alone with the max-slack gain of (41) (a degenerate objective:
    # the previous default, the gain of the independent rerun of the grids)
    "fig3_robust_lmi_max_slack_trace": {
        "set": ["contact_model=kelvin_voigt"],
        "grid": ["stiffness=log:300:2.7e5:{n}", "damping=log:0.35:1e3:{n}"],
        "controllers": ["robust"],
        "controller_set": ["lmi_objective=max_slack_trace"],
    },
    "fig5_robust_lmi_max_slack_trace": {
        "set": ["contact_model=hunt_crossley"],
        "grid": ["stiffness=log:300:2.7e5:{n}", "restitution=lin:0.1:1:{n}"],
        "controllers": ["robust"],
        "controller_set": ["lmi_objective=max_slack_trace"],
    },
}

#: physics-step convergence study (issue 12): the corners of both grids, the cells the
#: second look flagged (HC k = 300 with c_r 0.49 / 0.61, KV 2.7e5 / 0.35), both controllers,
#: at 0.1 ms, 50 us, 25 us and 12.5 us
PHYSICS_STEPS = "physics_timestep=1e-4,5e-5,2.5e-5,1.25e-5"
CONVERGENCE = {
    "convergence_kelvin_voigt": {
        "set": ["contact_model=kelvin_voigt"],
        "grid": ["stiffness=300,2.7e5", "damping=0.35,1000", PHYSICS_STEPS],
    },
    "convergence_hunt_crossley": {
        "set": ["contact_model=hunt_crossley"],
        "grid": ["stiffness=300,2.7e5", "restitution=0.1,1", PHYSICS_STEPS],
    },
    "convergence_hunt_crossley_k300": {
        "set": ["contact_model=hunt_crossley", "stiffness=300"],
        "grid": ["restitution=0.4857142857142857,0.6142857142857143", PHYSICS_STEPS],
    },
}
SWEEPS.update(CONVERGENCE)

RUNS = {
    "fig4_kv_k2e5_c5": ["contact_model=kelvin_voigt", "stiffness=2e5", "damping=5"],
    "fig6_hc_k2e5_cr0.9": ["contact_model=hunt_crossley", "stiffness=2e5", "restitution=0.9"],
    "fig7_double_linear": ["scenario=double_linear"],
    "fig8_double_nonlinear": ["scenario=double_nonlinear"],
}
CONTROLLERS = ("robust", "pcac")


def call(args: list[str]) -> None:
    print("$ interaction-bench " + " ".join(args[len(CLI):]), flush=True)
    subprocess.run(args, check=True)


def run_sweeps(out: Path, n: int, workers: int, only: list[str] | None = None) -> dict[str, float]:
    timings = {}
    for name, spec in SWEEPS.items():
        if only and name not in only:
            continue
        controllers = spec.get("controllers", CONTROLLERS)
        args = CLI + ["sweep", TASK, "--controllers", ",".join(controllers), "--workers", str(workers),
                      "--out", str(out / name), "--metric", "median_contact_force_N",
                      "--metric", "time_to_within_10pct_s", "--no-progress"]
        for item in spec["set"]:
            args += ["--set", item]
        for axis in spec["grid"]:
            args += ["--grid", axis.format(n=n)]
        for item in spec.get("controller_set", []):
            args += ["--controller-set", item]
        results = out / name / "results.jsonl"
        fresh = not results.exists() or not results.read_text().strip()
        start = time.perf_counter()
        call(args)
        if fresh:  # a resumed sweep's wall time says nothing; keep the complete run's
            (out / name / "sweep_wall_s.txt").write_text(f"{time.perf_counter() - start:.1f}\n")
        timing_file = out / name / "sweep_wall_s.txt"
        if timing_file.exists():
            timings[name] = float(timing_file.read_text())
    return timings


def run_singles(out: Path) -> None:
    for name, options in RUNS.items():
        for controller in CONTROLLERS:
            folder = out / name / controller
            if (folder / "trajectory.npz").exists():
                continue
            args = CLI + ["run", TASK, "--controller", controller, "--out", str(folder)]
            for item in options:
                args += ["--set", item]
            call(args)


AXIS_LABELS = {
    "stiffness": "surface stiffness k_s [N/m] (Hunt-Crossley: N/m^1.5)",
    "damping": "surface damping c_s [N s/m]",
    "restitution": "coefficient of restitution c_r [-]",
}
METRIC_LABELS = {
    "median_contact_force_N": "median contact force over the 2 s contact phase [N]",
    "time_to_within_10pct_s": "time from first touch to stay within 25 N +-10 % [s]",
}


def heatmap_figure(rows: list[dict], x_name: str, y_name: str, metric: str, title: str, path: Path) -> None:
    """Controllers side by side; units on both axes, the colour bar named in words, blank cells explained."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    controllers = [c for c in CONTROLLERS if any(r["controller"] == c for r in rows)]
    xs = sorted({float(r["options"][x_name]) for r in rows})
    ys = sorted({float(r["options"][y_name]) for r in rows})
    tables = {}
    for controller in controllers:
        table = np.full((len(ys), len(xs)), np.nan)
        for row in rows:
            if row["controller"] != controller or row.get("status") != "ok":
                continue
            value = row["metrics"].get(metric)
            i, j = ys.index(float(row["options"][y_name])), xs.index(float(row["options"][x_name]))
            table[i, j] = np.nan if value is None else float(value)
        tables[controller] = table
    finite = np.concatenate([t[np.isfinite(t)] for t in tables.values()])
    vmin, vmax = (0.0, 30.0) if metric == "median_contact_force_N" else (0.0, max(2.0, float(finite.max(initial=0))))
    fig, axes = plt.subplots(1, len(controllers), figsize=(6.2 * len(controllers), 5.0), squeeze=False)
    for ax, controller in zip(axes[0], controllers):
        table = tables[controller]
        image = ax.imshow(table, origin="lower", cmap="viridis", vmin=vmin, vmax=vmax, aspect="auto")
        ax.set_xticks(range(len(xs)), [f"{v:.3g}" for v in xs], rotation=45)
        ax.set_yticks(range(len(ys)), [f"{v:.3g}" for v in ys])
        ax.set_xlabel(AXIS_LABELS.get(x_name, x_name))
        ax.set_ylabel(AXIS_LABELS.get(y_name, y_name))
        ax.set_title({"robust": "robust controller", "pcac": "robust + PCAC"}[controller])
        for i in range(len(ys)):
            for j in range(len(xs)):
                value = table[i, j]
                text = "-" if not np.isfinite(value) else f"{value:.1f}" if metric.endswith("_N") else f"{value:.2f}"
                ax.text(j, i, text, ha="center", va="center", fontsize=6.5,
                        color="white" if np.isfinite(value) and value < 0.6 * vmax else "black")
        bar = fig.colorbar(image, ax=ax, shrink=0.85)
        bar.set_label(METRIC_LABELS.get(metric, metric))
    if metric == "time_to_within_10pct_s":
        fig.text(0.5, 0.005, "blank cells marked '-': the force never settled within 25 N +-10 % "
                 "before the 2 s contact phase ended", ha="center", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _find(diagnostics: dict, *needles: str):
    for key in diagnostics:
        if all(n in key for n in needles):
            return key
    return None


def time_series_figure(out: Path, name: str, path: Path, double: bool) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from interaction_bench.rollout import Trajectory

    trajectories = {c: Trajectory.load(out / name / c / "trajectory.npz") for c in CONTROLLERS}
    pcac = trajectories["pcac"]
    forgetting = _find(pcac.diagnostics, "forgetting")
    trace = _find(pcac.diagnostics, "trace")
    coefficients = _find(pcac.diagnostics, "coefficient")
    rows = 4 + (2 if double else 0)
    fig, axes = plt.subplots(rows, 2 if not double else 1, figsize=(12 if not double else 9, 2.2 * rows),
                             sharex=True, squeeze=False)
    columns = [("robust", trajectories["robust"]), ("pcac", pcac)] if not double else [("pcac", pcac)]
    for col, (label, traj) in enumerate(columns):
        t = traj.time_s
        contact = traj.info["phase"] == 1
        window = t[contact]
        lo, hi = (window[0] - 0.1, window[-1] + 0.2) if not double and window.size else (t[0], t[-1])
        ax = axes[0, col]
        ax.plot(t, traj.info["ground_truth.contact_force_N"], lw=1)
        ax.axhline(25.0, color="k", ls="--", lw=0.8)
        ax.set_ylabel("F_c [N]")
        ax.set_title({"robust": "a) robust controller", "pcac": "b) robust + PCAC"}[label])
        ax = axes[1, col]
        ax.plot(t, traj.observations["x_dot"][:, 0], lw=1, label="x_dot")
        ax.plot(t, traj.observations["y_dot"][:, 0], lw=1, label="y_dot")
        ax.set_ylabel("sampler velocity [m/s]")
        ax.legend(fontsize=7)
        ax = axes[2, col]
        ax.plot(t[:-1], traj.actions[:, 0], lw=1, label="tau1")
        ax.plot(t[:-1], traj.actions[:, 1], lw=1, label="tau2")
        ax.set_ylabel("torque [N m]")
        ax.legend(fontsize=7)
        ax = axes[3, col]
        if label == "pcac" and coefficients:
            values = traj.diagnostics[coefficients]
            ax.plot(t[:-1], values.reshape(len(values), -1), lw=0.7)
            ax.set_ylabel("PCAC coefficients")
        else:
            ax.set_visible(label == "pcac")
        if double:
            ax = axes[4, col]
            if forgetting:
                ax.plot(t[:-1], traj.diagnostics[forgetting], lw=1)
            ax.set_ylabel("lambda_k")
            ax = axes[5, col]
            if trace:
                ax.semilogy(t[:-1], traj.diagnostics[trace], lw=1)
            ax.set_ylabel("tr(P_k)")
        for ax in axes[:, col]:
            ax.set_xlim(lo, hi)
            ax.grid(alpha=0.3)
            ax.set_xlabel("time [s]")
            ax.tick_params(labelbottom=True)
    fig.suptitle(name)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def convergence_table(out: Path) -> list[dict]:
    """Per case and controller: the metrics at each physics step (the results page's table)."""
    from interaction_bench.sweep import read_results

    cases: dict = {}
    for name in CONVERGENCE:
        if not (out / name / "results.jsonl").exists():
            continue
        for row in read_results(out / name / "results.jsonl"):
            if row.get("status") != "ok":
                continue
            options = dict(row["options"])
            step = float(options.pop("physics_timestep"))
            key = (row["controller"], json.dumps(options, sort_keys=True))
            metrics = row["metrics"]
            cases.setdefault(key, {})[step] = {
                "median_contact_force_N": metrics.get("median_contact_force_N"),
                "time_to_within_10pct_s": metrics.get("time_to_within_10pct_s"),
                "peak_contact_force_N": metrics.get("peak_contact_force_N"),
            }
    return [{"controller": c, "options": json.loads(o), "by_physics_step_s": v} for (c, o), v in sorted(cases.items())]


def summarize(out: Path, figures: Path, timings: dict[str, float]) -> dict:
    from interaction_bench.sweep import read_results

    summary: dict = {"sweep_wall_s": timings, "sweeps": {}, "runs": {}}
    for name in SWEEPS:
        if not (out / name / "results.jsonl").exists():  # --skip-sweeps into a folder without them
            print(f"no sweep {name} in {out}: left out of the summary")
            continue
        rows = read_results(out / name / "results.jsonl")
        table: dict = {}
        for row in rows:
            if row.get("status") != "ok":
                table.setdefault(row["controller"], []).append({"options": row["options"], "status": row["status"]})
                continue
            metrics = row["metrics"]
            table.setdefault(row["controller"], []).append({
                "options": {k: v for k, v in row["options"].items() if k != "contact_model"},
                "median_contact_force_N": metrics.get("median_contact_force_N"),
                "time_to_within_10pct_s": metrics.get("time_to_within_10pct_s"),
                "peak_contact_force_N": metrics.get("peak_contact_force_N"),
                "contact_losses": metrics.get("contact_losses"),
                "qp_failures": (metrics.get("controller") or {}).get("qp_failures"),
                "min_forgetting_factor": (metrics.get("controller") or {}).get("min_forgetting_factor"),
                "max_covariance_trace": (metrics.get("controller") or {}).get("max_covariance_trace"),
            })
        summary["sweeps"][name] = table
        spec = SWEEPS[name]
        axes = [axis.split("=")[0] for axis in spec["grid"]]
        if not name.startswith("convergence"):
            for metric in METRIC_LABELS:
                heatmap_figure(rows, axes[0], axes[1], metric, f"{name}: {METRIC_LABELS[metric]}",
                               figures / f"{name}_heatmap_{metric}.png")
    for name in RUNS:
        summary["runs"][name] = {}
        for controller in CONTROLLERS:
            record = json.loads((out / name / controller / "metrics.json").read_text())
            summary["runs"][name][controller] = record["metrics"]
        time_series_figure(out, name, figures / f"{name}.png", double=name.startswith(("fig7", "fig8")))
    summary["convergence"] = convergence_table(out)
    (figures / "spacecraft_summary.json").write_text(json.dumps(summary, indent=1, default=str))
    return summary


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="runs/reproduce")
    parser.add_argument("--figures", default="docs/figures")
    parser.add_argument("--grid", type=int, default=8)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--skip-sweeps", action="store_true")
    parser.add_argument("--only-sweeps", action="append", help="run only these sweeps (no single runs, no summary)")
    args = parser.parse_args()
    out, figures = Path(args.out), Path(args.figures)
    out.mkdir(parents=True, exist_ok=True)
    figures.mkdir(parents=True, exist_ok=True)
    if args.only_sweeps:
        print(run_sweeps(out, args.grid, args.workers, args.only_sweeps))
        return 0
    if args.skip_sweeps:  # keep the wall times of the sweeps that produced the results
        timings = {name: float((out / name / "sweep_wall_s.txt").read_text())
                   for name in SWEEPS if (out / name / "sweep_wall_s.txt").exists()}
    else:
        timings = run_sweeps(out, args.grid, args.workers)
    run_singles(out)
    summarize(out, figures, timings)
    print(f"figures and spacecraft_summary.json in {figures}; sweep wall times {timings}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
