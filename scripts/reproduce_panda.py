"""Reproduce papers/002 (Roveda et al. 2023) in simulation: GLISp checks, tuning evaluation, Sec. 4 and 5.

    python scripts/reproduce_panda.py --out runs/panda_repro             # everything (~50 min on 2 shared cores)
    python scripts/reproduce_panda.py --out runs/panda_repro --only glis  # one part
    python scripts/reproduce_panda.py --out runs/panda_repro --only tuning --user-slice 0:5   # half the users

The parts share ``OUT/rollouts.jsonl``, so they can be run one after the other (or
interrupted and restarted) without redoing a rollout; the tuning part also keeps one
record per user (``OUT/tuning_runs/USER/record.json``).

Parts (``--only``; all by default), every rollout cached in ``OUT/rollouts.jsonl``
(an interrupted run resumes without redoing finished rollouts):

``glis``       GLISp (interaction_bench.preference) vs the ``glis`` 2.0.2 package (if
               installed: ``pip install glis==2.0.2 pydoe==0.9.5 pyswarm==0.6``) vs
               random search on hidden 3-D quadratics over the Sec. 4.4.4 box.
``tuning``     over ``--users`` simulated users (tasks/panda_human/simulated_users.py):
               GLISp's incumbent after each of ``--queries`` queries vs random search
               with the same number of queries and the same (noisy) user, against the
               user's true optimum found offline: a ``--grid``^3 grid over the box (K, zeta
               linear, q3 log-spaced), then a ``--refine``^3 grid at half the spacing
               around the best grid point, and every point GLISp and random search
               evaluated; regret-vs-query plot. Episodes: a shortened guidance scenario.
``guidance``   Sec. 4: per user, the GLISp-tuned gains vs the untuned default vs
               ``admittance`` (issue 9's baseline, if registered) on the full
               guidance task (2 slow + 2 fast cycles) with the user's human:
               effort, jerk, intention lag, wall violation; and the same with the
               physics step halved (convergence).
``assembly``   Sec. 5: GLISp tunes the assembly per user (``--queries`` queries, the
               user's own cost on the gear task), for the paper's loop and for the
               force-limited LQR (``lqr_force_limit_N``); success rate, insertion time,
               effort, jerk of untuned vs assembly-tuned vs guidance-tuned vs
               ``admittance``, and the same with the physics step halved.
``contact``    why the paper's loop bounces on the seat: time series of one gear
               episode (nominal human) for the paper's loop and the force-limited one,
               and per-human bounce statistics (``OUT/contact.json``, figure).

Writes ``OUT/summary.json``, tables ``OUT/*.md`` and figures ``OUT/*.png``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import interaction_bench  # noqa: F401 (registers the tasks)
from interaction_bench.catalog import controllers_for
from interaction_bench.preference import GlispSettings, minimize_preferences
from interaction_bench.sweep import RunSpec, execute_run, read_results
from interaction_bench.tuning import PersistentProcessBackend, TuningProblem, compare, tuning_box

GUIDANCE = "interaction_bench/PandaHumanGuidance-v0"
ASSEMBLY = "interaction_bench/PandaGearAssembly-v0"
CONTROLLER = "pvfc_lqr"
TUNING_EPISODE = dict(slow_cycles=0, fast_cycles=1, fast_move_duration_s=0.8)  # one fast up-and-down (~3.5 s)
EVALUATION_SEED = 7  # episode seed of every tuning-evaluation rollout (deterministic user experience)
QUOTED_METRICS = ("human_effort_rms_N", "human_effort_max_N", "ee_jerk_rms_m_s3", "intention_lag_s", "wall_violation_m")
ASSEMBLY_METRICS = ("seated", "insertion_time_s", "task_time_s", "human_effort_rms_N", "ee_jerk_rms_m_s3",
                    "controller.torque_clipped_steps", "controller.max_joint_tracking_error_rad")
FORCE_LIMIT = {"lqr_force_limit_N": 30.0}  # the change of method for rigid contact (docs/panda_results.md)
UNTUNED = (1500.0, 1.0, 1.0)


# ----------------------------------------------------------------- rollouts
class RolloutCache:
    """Runs RunSpecs on a persistent pool; rows cached by run_id in OUT/rollouts.jsonl."""

    def __init__(self, path: Path, workers: int) -> None:
        self.path = path
        self.rows = {row["run_id"]: row for row in read_results(path)}
        self.backend = PersistentProcessBackend(workers) if workers > 1 else None
        self.handle = path.open("a")
        self.computed = 0

    def run(self, specs: list[RunSpec]) -> list[dict[str, Any]]:
        todo = {s.run_id: s for s in specs if s.run_id not in self.rows}
        if todo:
            iterator = (self.backend.imap_unordered(execute_run, list(todo.values())) if self.backend
                        else map(execute_run, todo.values()))
            for row in iterator:
                self.rows[row["run_id"]] = row
                self.handle.write(json.dumps(row, default=str) + "\n")
                self.handle.flush()
                self.computed += 1
        return [self.rows[s.run_id] for s in specs]

    def imap_unordered(self, fn, items):  # the tuning Backend protocol, through the cache
        return iter(self.run(list(items)))

    def close(self) -> None:
        self.handle.close()
        if self.backend is not None:
            self.backend.close()


def spec(task_id, controller, task_options, controller_options, seed, make_options=None) -> RunSpec:
    return RunSpec(task_id=task_id, controller=controller, options=dict(task_options), seed=int(seed),
                   controller_options=dict(controller_options), make_options=dict(make_options or {}))


def metric(row, name) -> float:
    value: Any = row.get("metrics") or {}
    for part in name.split("."):  # "controller.torque_clipped_steps"
        value = value.get(part) if isinstance(value, dict) else None
    return float(value) if isinstance(value, (int, float)) else math.nan  # bools (seated) count 0/1


# ------------------------------------------------------------- part: glis
def hidden_quadratic(seed, lower, upper):
    rng = np.random.default_rng(100 + seed)
    optimum = lower + (upper - lower) * rng.uniform(0.1, 0.9, lower.size)
    weights = rng.uniform(0.5, 2.0, lower.size)
    return lambda x: float(np.sum(weights * ((np.asarray(x) - optimum) / (upper - lower)) ** 2))


def part_glis(out: Path, seeds: int = 10, queries: int = 30) -> dict[str, Any]:
    lower, upper = (np.asarray(v) for v in tuning_box(GUIDANCE, CONTROLLER)[1:])
    result: dict[str, Any] = {"seeds": seeds, "queries": queries}
    for noise in (0.0, 0.1):
        ours, theirs, random_search, t_ours, t_theirs = [], [], [], 0.0, 0.0
        for seed in range(seeds):
            cost = hidden_quadratic(seed, lower, upper)
            rng = np.random.default_rng(1000 + seed)

            def preference(a, b):
                answer = -1 if cost(a) < cost(b) else (1 if cost(a) > cost(b) else 0)
                return -answer if rng.uniform() < noise else answer

            start = time.perf_counter()
            ours.append(cost(minimize_preferences(preference, lower, upper, queries, GlispSettings(seed=seed)).best))
            t_ours += time.perf_counter() - start
            samples = lower + (upper - lower) * np.random.default_rng(seed).uniform(size=(queries + 1, lower.size))
            incumbent = samples[0]
            for x in samples[1:]:  # the same (noisy) user compares each sample with the incumbent
                if preference(x, incumbent) == -1:
                    incumbent = x
            random_search.append(cost(incumbent))
            try:
                import contextlib
                import io
                import warnings

                from glis.solvers import GLISp as GlisGLISp

                np.random.seed(seed)  # glis draws its initial samples from numpy's global generator
                with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
                    warnings.simplefilter("ignore")
                    start = time.perf_counter()
                    solver = GlisGLISp(bounds=(lower, upper), n_initial_random=5, delta=3.0, display=0)
                    theirs.append(cost(solver.solve(preference, queries)))
                    t_theirs += time.perf_counter() - start
            except ImportError:
                pass
        key = f"noise_{noise:g}"
        result[key] = {
            "glisp_median_regret": float(np.median(ours)),
            "random_median_regret": float(np.median(random_search)),
            "glisp_s_per_preference": t_ours / (seeds * queries),
        }
        if theirs:
            result[key].update(glis_median_regret=float(np.median(theirs)), glis_s_per_preference=t_theirs / (seeds * queries))
        print(f"glis comparison ({key}): {result[key]}", flush=True)
    (out / "glis_comparison.json").write_text(json.dumps(result, indent=2))
    return result


# ----------------------------------------------------------- part: tuning
class CachedUserAnswers:
    """A user that judges cached rollouts; the oracle of GLISp and of random search alike."""

    def __init__(self, user):
        self.user = user
        self.task_options = user.task_options

    def prefer(self, metrics_a, metrics_b, query_index):
        return self.user.prefer(metrics_a, metrics_b, query_index)

    def describe(self):
        return self.user.describe()


def grid_axes(lower, upper, n):
    """K, zeta linear, q3 log-spaced (its range spans 2.7 decades)."""
    return [np.linspace(lower[0], upper[0], n), np.linspace(lower[1], upper[1], n), np.geomspace(lower[2], upper[2], n)]


def grid_points(axes):
    return [np.array(p) for p in np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(axes), -1).T]


def refinement_axes(axes, best, n):
    """n points per axis at half the grid spacing, centred on the best grid point, clipped to the box."""
    out = []
    for k, (values, centre) in enumerate(zip(axes, best)):
        log = k == 2
        v = np.log(values) if log else values
        c = math.log(centre) if log else centre
        step = (v[1] - v[0]) / 2.0
        ticks = np.clip(c + step * (np.arange(n) - (n - 1) / 2), v[0], v[-1])
        out.append(np.unique(np.exp(ticks) if log else ticks))
    return out


def part_tuning(out: Path, cache: RolloutCache, users, queries: int, grid: int, refine: int,
                user_slice: slice) -> dict[str, Any]:
    from interaction_bench.tuning import run_tuning

    names, lower, upper = tuning_box(GUIDANCE, CONTROLLER)
    lower, upper = np.asarray(lower), np.asarray(upper)
    problem = TuningProblem(GUIDANCE, CONTROLLER, names, tuple(lower), tuple(upper), task_options=TUNING_EPISODE)

    def costs_of(user, vectors):
        rows = cache.run([problem.run_spec(v, user, EVALUATION_SEED) for v in vectors])
        return [user.cost(r["metrics"]) if r.get("status") == "ok" else math.inf for r in rows]

    axes = grid_axes(lower, upper, grid)
    grid_vectors = grid_points(axes)
    for index, user in list(enumerate(users))[user_slice]:
        record_path = out / "tuning_runs" / user.name / "record.json"
        if record_path.exists():
            continue
        start = time.perf_counter()
        # the user's true optimum, offline and noise-free: the coarse grid, then the refinement around its best
        grid_costs = costs_of(user, grid_vectors)
        grid_best = grid_vectors[int(np.argmin(grid_costs))]
        fine_vectors = grid_points(refinement_axes(axes, grid_best, refine))
        fine_costs = costs_of(user, fine_vectors)
        # GLISp with the noisy user (fixed episode seed: the incumbent's rollout is reused from the cache)
        summary = run_tuning(problem, CachedUserAnswers(user), queries, out / "tuning_runs" / user.name, cache,
                             GlispSettings(seed=index), episode_seed=EVALUATION_SEED, fresh_episodes=False)
        history = [json.loads(line) for line in (out / "tuning_runs" / user.name / "history.jsonl").read_text().splitlines()]
        glisp_trace = costs_of(user, [[h["best"][n] for n in names] for h in history])
        glisp_samples = costs_of(user, [[h["candidate"][n] for n in names] for h in history])
        # random search: uniform samples, each compared by the same noisy user with the incumbent
        rng = np.random.default_rng(5000 + index)
        samples = lower + (upper - lower) * rng.uniform(size=(queries + 1, 3))  # uniform on GLISp's box
        incumbent, random_trace = samples[0], []
        for k in range(1, queries + 1):
            rows = cache.run([problem.run_spec(samples[k], user, EVALUATION_SEED), problem.run_spec(incumbent, user, EVALUATION_SEED)])
            if compare(user, rows[0], rows[1], k) == -1:
                incumbent = samples[k]
            random_trace.append(costs_of(user, [incumbent])[0])
        random_samples = costs_of(user, list(samples))
        candidates = [(c, v) for c, v in zip(grid_costs + fine_costs, grid_vectors + fine_vectors)]
        evaluated = [c for c in grid_costs + fine_costs + glisp_samples + random_samples if math.isfinite(c)]
        optimum = min(evaluated)
        offline_best_cost, offline_best = min(candidates, key=lambda cv: cv[0])
        spread = float(np.median([c for c in grid_costs if math.isfinite(c)])) - optimum
        untuned = costs_of(user, [list(UNTUNED)])[0]
        record = {
            "user": user.name, "reactivity": user.reactivity, "optimum_cost": optimum,
            "grid_best": grid_best.tolist(), "grid_best_cost": float(min(grid_costs)),
            "offline_best": offline_best.tolist(), "offline_best_cost": float(offline_best_cost),
            "refinement_gain": float(min(grid_costs) - offline_best_cost),
            "online_beats_offline": float(offline_best_cost - optimum),
            "glisp_best": summary["best"], "glisp_regret": [c - optimum for c in glisp_trace],
            "random_regret": [c - optimum for c in random_trace], "grid_median_minus_optimum": spread,
            "untuned_regret": untuned - optimum, "evaluations": len(evaluated),
            "glisp_s_per_query": summary["wall_s"] / queries, "wall_s": time.perf_counter() - start,
        }
        record_path.write_text(json.dumps(record, indent=2, default=str))
        print(f"tuning {user.name} (reactivity {user.reactivity:.2f}): GLISp regret {record['glisp_regret'][-1]:.4g}, "
              f"random {record['random_regret'][-1]:.4g}, untuned {record['untuned_regret']:.4g}, grid best "
              f"{record['grid_best_cost']:.4g} -> refined {offline_best_cost:.4g} (optimum {optimum:.4g}), "
              f"best {summary['best']} ({record['wall_s']:.0f} s, {cache.computed} rollouts so far)", flush=True)
    records = []
    for user in users:
        path = out / "tuning_runs" / user.name / "record.json"
        if path.exists():
            records.append(json.loads(path.read_text()))
    (out / "tuning_evaluation.json").write_text(json.dumps(records, indent=2, default=str))
    if records:
        plot_regret(records, out / "regret_vs_query.png")
        (out / "tuning_table.md").write_text(tuning_table(records, queries))
        print(tuning_table(records, queries), flush=True)
    return {"records": records, "grid": grid, "refine": refine, "queries": queries}


def tuning_table(records, queries) -> str:
    def normalized(rec, key, q):
        return rec[key][q - 1] / max(rec["grid_median_minus_optimum"], 1e-12)

    checkpoints = [q for q in (5, 10, 15, 20, 30, queries) if q <= queries]
    checkpoints = sorted(set(checkpoints))
    lines = ["| | " + " | ".join(f"after {q} queries" for q in checkpoints) + " |", "|---" * (len(checkpoints) + 1) + "|"]
    for key, label in (("glisp_regret", "GLISp, median normalized regret"), ("random_regret", "random search")):
        cells = []
        for q in checkpoints:
            values = [normalized(r, key, q) for r in records]
            cells.append(f"{np.median(values):.3g} [{np.percentile(values, 25):.2g}-{np.percentile(values, 75):.2g}]")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    untuned = np.median([r["untuned_regret"] / max(r["grid_median_minus_optimum"], 1e-12) for r in records])
    lines.append("| untuned default | " + " | ".join(f"{untuned:.3g}" for _ in checkpoints) + " |")
    final = queries
    glisp_better = sum(r["glisp_regret"][final - 1] < r["random_regret"][final - 1] for r in records)
    ties = sum(r["glisp_regret"][final - 1] == r["random_regret"][final - 1] for r in records)
    beats_untuned = sum(r["glisp_regret"][final - 1] < r["untuned_regret"] for r in records)
    random_beats_untuned = sum(r["random_regret"][final - 1] < r["untuned_regret"] for r in records)
    lines.append("")
    lines.append(f"after {final} queries: GLISp below random search for {glisp_better} of {len(records)} users "
                 f"({ties} ties); below the untuned default for {beats_untuned} (random search: {random_beats_untuned}); "
                 f"median refinement gain over the coarse grid {np.median([r['refinement_gain'] for r in records]):.3g}, "
                 f"online samples better than the offline search for "
                 f"{sum(r['online_beats_offline'] > 0 for r in records)} users "
                 f"(median {np.median([r['online_beats_offline'] for r in records]):.3g})")
    return "\n".join(lines) + "\n"


def plot_regret(records, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for key, label, color in (("glisp_regret", "GLISp", "C0"), ("random_regret", "random search", "C1")):
        traces = np.array([[max(r / max(rec["grid_median_minus_optimum"], 1e-12), 1e-3) for r in rec[key]] for rec in records])
        queries = np.arange(1, traces.shape[1] + 1)
        ax.plot(queries, np.median(traces, axis=0), color=color, label=f"{label} (median)")
        ax.fill_between(queries, np.percentile(traces, 25, axis=0), np.percentile(traces, 75, axis=0), color=color, alpha=0.2)
    untuned = np.median([rec["untuned_regret"] / max(rec["grid_median_minus_optimum"], 1e-12) for rec in records])
    ax.axhline(untuned, color="k", ls="--", label="untuned default (median)")
    ax.set_xlabel("query")
    ax.set_ylabel("regret / (median grid cost - optimum)")
    ax.set_yscale("log")
    ax.set_ylim(1e-3, None)  # a regret of 0 (the optimum itself) is drawn at the floor
    ax.legend()
    ax.set_title(f"{len(records)} simulated users, guidance task; shaded: 25-75 %")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


# ------------------------------------------------- parts: guidance, assembly
def has_admittance(task_id) -> bool:
    return any(c.name == "admittance" for c in controllers_for(task_id))


def part_task(out: Path, cache: RolloutCache, users, variants_by_user, task_id, name, metrics, comparisons, halved=True):
    """One row per (variant, physics step): medians (and means) over the users of each metric.

    ``variants_by_user[user.name]``: {variant: (controller, controller options)}; ``comparisons``:
    (variant, baseline) pairs judged by every user's own hidden cost (noise-free).
    """
    steps = (0.001, 0.0005) if halved else (0.001,)
    specs, keys = [], []
    for user in users:
        for variant, (controller, options) in variants_by_user[user.name].items():
            for step in steps:
                make = {"physics_timestep_s": step} if step != 0.001 else {}  # fixed when the env is made
                specs.append(spec(task_id, controller, user.task_options, options, 0, make))
                keys.append((user, variant, step))
    rows = cache.run(specs)
    rows_by_variant: dict[str, list] = {}
    user_costs: dict[str, dict[str, float]] = {}
    for (user, variant, step), row in zip(keys, rows):
        key = f"{variant}@{step:g}"
        rows_by_variant.setdefault(key, []).append(row)
        if row.get("status") == "ok":  # the user's own hidden cost of this rollout (noise-free)
            user_costs.setdefault(key, {})[user.name] = user.cost(row["metrics"])
    table: dict[str, Any] = {}
    for key, group in rows_by_variant.items():
        entry = {"runs": len(group), "failed": sum(r.get("status") != "ok" for r in group)}
        for m in metrics:
            values = np.array([metric(r, m) for r in group], dtype=float)
            finite = values[np.isfinite(values)]
            entry[m] = {"median": float(np.median(finite)) if finite.size else None,
                        "mean": float(np.mean(finite)) if finite.size else None,
                        "min": float(np.min(finite)) if finite.size else None,
                        "max": float(np.max(finite)) if finite.size else None, "n": int(finite.size)}
        table[key] = entry
    comparison_lines = []
    for step in steps:
        for variant, baseline in comparisons:
            a, b = user_costs.get(f"{variant}@{step:g}", {}), user_costs.get(f"{baseline}@{step:g}", {})
            common = sorted(set(a) & set(b))
            if common:
                entry = {"count": int(sum(a[u] < b[u] for u in common)), "of": len(common),
                         "median_cost_ratio": float(np.median([a[u] / b[u] for u in common]))}
                table[f"users_preferring_{variant}_over_{baseline}@{step:g}"] = entry
                comparison_lines.append(f"{variant} beats {baseline} @ {step:g} s for {entry['count']} of {entry['of']} "
                                        f"users (own hidden cost); median cost ratio {entry['median_cost_ratio']:.3f}")
    (out / f"{name}.json").write_text(json.dumps(table, indent=2))
    lines = ["| controller @ physics step | " + " | ".join(metrics) + " |", "|---" * (len(metrics) + 1) + "|"]
    for key, entry in table.items():
        if key.startswith("users_preferring"):
            continue
        cells = []
        for m in metrics:
            stats = entry[m]
            if stats["median"] is None:
                cells.append("n/a")
            elif m == "seated":
                cells.append(f"{round(stats['mean'] * stats['n'])}/{entry['runs']}")
            else:
                cells.append(f"{stats['median']:.4g} [{stats['min']:.3g}-{stats['max']:.3g}]")
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n\n" + "\n".join(comparison_lines) + "\n"
    (out / f"{name}.md").write_text(text)
    print(f"{name}:\n{text}", flush=True)
    return table


def part_assembly_tuning(out: Path, cache: RolloutCache, users, queries: int) -> dict[str, dict[str, dict]]:
    """GLISp on the gear task per user (Sec. 5: one parameter set for x, y, z), for both loops."""
    from interaction_bench.tuning import run_tuning

    names, lower, upper = tuning_box(ASSEMBLY, CONTROLLER)
    tuned: dict[str, dict[str, dict]] = {"paper": {}, "force_limited": {}}
    for method, fixed in (("paper", {}), ("force_limited", FORCE_LIMIT)):
        problem = TuningProblem(ASSEMBLY, CONTROLLER, names, lower, upper, fixed_controller_options=fixed)
        for index, user in enumerate(users):
            start = time.perf_counter()
            summary = run_tuning(problem, CachedUserAnswers(user), queries, out / "assembly_tuning" / method / user.name,
                                 cache, GlispSettings(seed=100 + index), episode_seed=EVALUATION_SEED, fresh_episodes=False)
            tuned[method][user.name] = dict(summary["best"])
            print(f"assembly tuning ({method}) {user.name}: best {summary['best']} "
                  f"({time.perf_counter() - start:.0f} s, {cache.computed} rollouts so far)", flush=True)
    (out / "assembly_tuning.json").write_text(json.dumps(tuned, indent=2))
    return tuned


# ---------------------------------------------------------- part: contact
def part_contact(out: Path, users) -> dict[str, Any]:
    """The gear episode of the nominal human, paper's loop vs force-limited: time series and bounce statistics."""
    import gymnasium

    from interaction_bench import make_controller, rollout

    def episode(task_options, controller_options, controller=CONTROLLER):
        env = gymnasium.make(ASSEMBLY, **task_options)
        result = rollout(env, make_controller(ASSEMBLY, controller, **controller_options), seed=0, record_states=False)
        env.close()
        return result

    def statistics(result) -> dict[str, Any]:
        tr = result.trajectory
        height = tr.info["ground_truth.gear_height_above_seat_m"]
        seated = np.flatnonzero(height < 1e-3)
        first = int(seated[0]) if seated.size else len(height)
        from interaction_bench.tasks.panda_human.metrics import jerk_rms

        velocity = tr.info["ground_truth.handle_velocity_m_s"]
        measured = tr.observations["interaction_force_N"]
        human = tr.info["ground_truth.human_force_N"]
        after = slice(first + 50, None)  # on the seat, after the first impact
        acceleration = np.diff(velocity[after], axis=0) / np.diff(tr.time_s[after])[:, None]
        chatter = {
            "measured_force_z_rms_after_seating_N": float(np.sqrt(np.mean(measured[after, 2] ** 2))),
            "handle_acceleration_rms_after_seating_m_s2": float(np.sqrt(np.mean(np.sum(acceleration**2, axis=1)))),
        }
        if "compliant_position_m" not in tr.diagnostics:  # the admittance baseline
            return {"seated": bool(result.metrics["seated"]), "jerk_rms_m_s3": result.metrics["ee_jerk_rms_m_s3"],
                    "max_height_after_seating_mm": float(height[first:].max() * 1e3) if seated.size else None,
                    "peak_measured_minus_human_force_N": float(np.max(np.linalg.norm(measured - human, axis=1))), **chatter}
        setpoint = tr.diagnostics["setpoint_m"]
        compliant = tr.diagnostics["compliant_position_m"]
        error = np.abs(tr.observations["joint_position_rad"][1:] - tr.diagnostics["joint_reference_rad"])
        c = result.metrics["controller"]
        return {**chatter,
            "seated": bool(result.metrics["seated"]), "first_seated_s": float(tr.time_s[first]) if seated.size else None,
            "jerk_rms_m_s3": result.metrics["ee_jerk_rms_m_s3"],
            "jerk_rms_before_seating_m_s3": float(jerk_rms(tr.time_s[:first], velocity[:first])) if first > 100 else None,
            "max_height_after_seating_mm": float(height[first:].max() * 1e3) if seated.size else None,
            "peak_measured_minus_human_force_N": float(np.max(np.linalg.norm(measured - human, axis=1))),
            "max_setpoint_minus_compliant_m": float(np.max(np.abs(setpoint - compliant))),
            "max_joint_error_rad": float(error.max()),
            "max_joint_error_before_seating_rad": float(error[: max(first - 1, 1)].max()),
            "torque_clipped_steps": c["torque_clipped_steps"], "pvfc_saturated_steps": c["pvfc_saturated_steps"],
            "pvfc_injected_energy_J": c["pvfc_injected_energy_J"],
            "max_torque_demand_over_limit": float(np.max(tr.diagnostics["torque_demand_over_limit"])),
        }

    nominal = {"paper": episode({}, {}), "force_limited": episode({}, FORCE_LIMIT)}
    plot_contact(nominal, out / "contact_timeseries.png")
    result: dict[str, Any] = {"nominal": {k: statistics(v) for k, v in nominal.items()}, "population": {}}
    methods = [("paper", {}, CONTROLLER), ("force_limited", FORCE_LIMIT, CONTROLLER)]
    if has_admittance(ASSEMBLY):
        methods.append(("admittance", {}, "admittance"))
    for method, options, controller in methods:
        result["population"][method] = [dict(user=u.name, **statistics(episode(u.task_options, options, controller)))
                                        for u in users]
    for method, rows in result["population"].items():
        keys = [k for k in rows[0] if k not in ("user", "seated", "first_seated_s")]
        summary = {k: [min(r[k] for r in rows if r[k] is not None), float(np.median([r[k] for r in rows if r[k] is not None])),
                       max(r[k] for r in rows if r[k] is not None)] for k in keys}
        summary["seated"] = sum(r["seated"] for r in rows)
        result[f"population_{method}_min_median_max"] = summary
        print(f"contact ({method}): {json.dumps(summary)}", flush=True)
    (out / "contact.json").write_text(json.dumps(result, indent=2, default=str))
    return result


def plot_contact(results, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(6, 2, figsize=(12, 14), sharex="col")
    for column, (method, result) in enumerate(results.items()):
        tr = result.trajectory
        t = tr.time_s
        tc = t[1:]
        height = tr.info["ground_truth.gear_height_above_seat_m"]
        seated = np.flatnonzero(height < 1e-3)
        window = (t[seated[0]] - 0.6, t[-1]) if seated.size else (t[0], t[-1])
        ax = axes[0, column]
        ax.plot(t, height * 1e3)
        ax.set_ylabel("gear above seat [mm]")
        ax.set_title({"paper": "paper's loop (whole measured force into the LQR)",
                      "force_limited": "lqr_force_limit_N = 30 N"}[method])
        ax = axes[1, column]
        ax.plot(t, tr.observations["interaction_force_N"][:, 2], label="measured F_z (human + gear contacts)")
        ax.plot(t, tr.info["ground_truth.human_force_N"][:, 2], label="human F_z (true)")
        ax.set_ylabel("force [N]")
        ax.set_ylim(-60, 60)
        ax.legend(fontsize=7, loc="lower left")
        ax = axes[2, column]
        ax.plot(tc, tr.diagnostics["setpoint_m"][:, 2], label="LQR setpoint x^d_z")
        ax.plot(tc, tr.diagnostics["compliant_position_m"][:, 2], label="compliant frame z")
        ax.plot(t, tr.observations["end_effector_position_m"][:, 2], label="handle z (measured)", ls="--")
        ax.set_ylabel("z [m]")
        ax.legend(fontsize=7, loc="lower left")
        ax = axes[3, column]
        error = np.abs(tr.observations["joint_position_rad"][1:] - tr.diagnostics["joint_reference_rad"])
        ax.plot(tc, error.max(axis=1))
        ax.set_ylabel("max |q - q^d| [rad]")
        ax = axes[4, column]
        ax.plot(tc, tr.diagnostics["pvfc_energy_J"], label="augmented energy E")
        ax.plot(tc, tr.diagnostics["pvfc_flywheel_energy_J"], label="flywheel energy")
        ax.plot(tc, tr.diagnostics["pvfc_injected_energy_J"], label="PI net injection")
        ax.axhline(10.0, color="k", ls=":", lw=0.8, label="E_bar = budget = 10 J")
        ax.set_ylabel("energy [J]")
        ax.legend(fontsize=7, loc="lower left")
        ax = axes[5, column]
        ax.semilogy(tc, np.maximum(tr.diagnostics["torque_demand_over_limit"], 1e-3))
        ax.axhline(1.0, color="r", ls=":", lw=0.8)
        ax.set_ylabel("max |mu_j| / limit_j")
        ax.set_xlabel("time [s]")
        for row in axes[:, column]:
            row.set_xlim(*window)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True)
    parser.add_argument("--only", action="append", choices=["glis", "tuning", "guidance", "assembly", "contact"])
    parser.add_argument("--users", type=int, default=10)
    parser.add_argument("--queries", type=int, default=30)
    parser.add_argument("--grid", type=int, default=7)
    parser.add_argument("--refine", type=int, default=5)
    parser.add_argument("--user-slice", default=":", help="START:STOP of the users the tuning part computes now")
    parser.add_argument("--inconsistency", type=float, default=0.1)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    parts = args.only or ["glis", "tuning", "guidance", "assembly", "contact"]
    start_text, _, stop_text = args.user_slice.partition(":")
    user_slice = slice(int(start_text) if start_text else None, int(stop_text) if stop_text else None)
    from interaction_bench.tasks.panda_human.simulated_users import sample_users

    # the same users (names, weights, answer streams, people) with the traits of each task
    users = sample_users(0, args.users, inconsistency_probability=args.inconsistency, task=GUIDANCE)
    gear_users = sample_users(0, args.users, inconsistency_probability=args.inconsistency, task=ASSEMBLY)
    summary: dict[str, Any] = {"argv": sys.argv[1:], "users": [u.describe() for u in gear_users]}
    start = time.perf_counter()
    cache = RolloutCache(out / "rollouts.jsonl", args.workers)
    try:
        if "glis" in parts:
            summary["glis"] = part_glis(out)
        tuned = {}
        if "tuning" in parts or "guidance" in parts or "assembly" in parts:
            evaluation = part_tuning(out, cache, users, args.queries, args.grid, args.refine,
                                     user_slice if "tuning" in parts else slice(0, 0))
            tuned = {r["user"]: dict(r["glisp_best"]) for r in evaluation["records"]}
            summary["tuning"] = evaluation
        if "guidance" in parts:
            if len(tuned) < len(users):
                raise SystemExit("guidance: run the tuning part for every user first")
            variants = {u.name: {"untuned": (CONTROLLER, {}), "tuned": (CONTROLLER, tuned[u.name]),
                                 **({"admittance": ("admittance", {})} if has_admittance(GUIDANCE) else {})} for u in users}
            summary["guidance"] = part_task(out, cache, users, variants, GUIDANCE, "guidance_table",
                                            QUOTED_METRICS + ("moves_reached",),
                                            [("tuned", "untuned"), ("tuned", "admittance"), ("untuned", "admittance")])
        if "assembly" in parts:
            if len(tuned) < len(users):
                raise SystemExit("assembly: run the tuning part for every user first")
            assembly_tuned = part_assembly_tuning(out, cache, gear_users, args.queries)
            variants = {}
            for u in gear_users:
                variants[u.name] = {
                    "untuned": (CONTROLLER, {}),
                    "assembly_tuned": (CONTROLLER, assembly_tuned["paper"][u.name]),
                    "guidance_tuned": (CONTROLLER, tuned[u.name]),
                    "limited_untuned": (CONTROLLER, dict(FORCE_LIMIT)),
                    "limited_assembly_tuned": (CONTROLLER, {**FORCE_LIMIT, **assembly_tuned["force_limited"][u.name]}),
                    **({"admittance": ("admittance", {})} if has_admittance(ASSEMBLY) else {}),
                }
            summary["assembly"] = part_task(
                out, cache, gear_users, variants, ASSEMBLY, "assembly_table", ASSEMBLY_METRICS,
                [("assembly_tuned", "untuned"), ("guidance_tuned", "untuned"), ("limited_assembly_tuned", "limited_untuned"),
                 ("limited_untuned", "untuned"), ("limited_assembly_tuned", "admittance"), ("assembly_tuned", "admittance")])
        if "contact" in parts:
            summary["contact"] = part_contact(out, gear_users)
    finally:
        cache.close()
    summary["wall_s"] = time.perf_counter() - start
    summary["rollouts_computed"] = cache.computed
    name = "summary.json" if not args.only else f"summary_{'_'.join(args.only)}.json"
    (out / name).write_text(json.dumps(summary, indent=2, default=str))
    print(f"done in {summary['wall_s']:.0f} s ({cache.computed} rollouts computed); results in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
