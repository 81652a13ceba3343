"""Preference-based tuning of a controller's options with a (simulated) decision maker.

One tuning run (papers/002 Sec. 3-4, Algorithm 1): GLISp (:mod:`interaction_bench.preference`)
proposes a candidate vector of controller options; the task is rolled out with
the candidate *and* with the best vector so far, on the same fresh episode seed
(the user tries both again, as a volunteer does), the two rollouts in parallel
on the sweep backends (:mod:`interaction_bench.sweep`); the user says which it
prefers; GLISp updates. Generic: nothing here knows a task or a controller.

A *user* is any object with ``task_options`` (dict of task options, e.g. its
human) and ``prefer(metrics_a, metrics_b, query_index) -> -1 | 0 | 1`` (-1: a
better). A rollout that fails (``status != "ok"``) is worse than one that does
not; two failures tie.

``run_tuning`` writes ``history.jsonl`` (one row per query, flushed), a
``summary.json`` and ``tuning.png`` (the parameters tried, the incumbent and
the user's preference answers against the query number) into ``out_dir``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from interaction_bench.preference import Glisp, GlispSettings
from interaction_bench.sweep import Backend, RunSpec, SerialBackend, execute_run


@dataclass(frozen=True)
class TuningProblem:
    task_id: str
    controller: str
    parameter_names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    fixed_controller_options: Mapping[str, Any] | None = None
    task_options: Mapping[str, Any] | None = None  # e.g. a shortened scenario for tuning episodes

    def controller_options(self, vector: Sequence[float]) -> dict[str, Any]:
        out = dict(self.fixed_controller_options or {})
        out.update({name: float(value) for name, value in zip(self.parameter_names, vector)})
        return out

    def run_spec(self, vector: Sequence[float], user, seed: int) -> RunSpec:
        return RunSpec(
            task_id=self.task_id,
            controller=self.controller,
            options={**dict(self.task_options or {}), **dict(user.task_options)},
            seed=int(seed),
            controller_options=self.controller_options(vector),
        )


def _ordered(backend: Backend, specs: list[RunSpec]) -> list[dict[str, Any]]:
    rows = {row["run_id"]: row for row in backend.imap_unordered(execute_run, specs)}
    return [rows[spec.run_id] for spec in specs]


def compare(user, row_a: Mapping[str, Any], row_b: Mapping[str, Any], query_index: int) -> int:
    """pi(a, b) of (46) from two rollout rows: failed runs lose; otherwise the user decides."""
    ok_a, ok_b = row_a.get("status") == "ok", row_b.get("status") == "ok"
    if not ok_a or not ok_b:
        return 0 if ok_a == ok_b else (-1 if ok_a else 1)
    return int(user.prefer(row_a["metrics"], row_b["metrics"], query_index))


def run_tuning(
    problem: TuningProblem,
    user,
    max_queries: int,
    out_dir: str | Path | None = None,
    backend: Backend | None = None,
    settings: GlispSettings | None = None,
    episode_seed: int = 0,
    fresh_episodes: bool = True,
    progress: bool = False,
) -> dict[str, Any]:
    """One tuning run; returns the summary (also written to ``out_dir/summary.json``)."""
    from interaction_bench.catalog import validate_controller_options

    validate_controller_options(problem.task_id, problem.controller, problem.controller_options(problem.lower))
    validate_controller_options(problem.task_id, problem.controller, problem.controller_options(problem.upper))
    backend = backend or SerialBackend()
    solver = Glisp(problem.lower, problem.upper, max_queries, settings)
    out = Path(out_dir) if out_dir is not None else None
    history_handle = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        history_handle = (out / "history.jsonl").open("w")
    history: list[dict[str, Any]] = []
    start = time.perf_counter()
    try:
        while not solver.finished:
            query = solver.queries_done
            candidate = solver.ask()
            incumbent = solver.best
            seed = episode_seed + query if fresh_episodes else episode_seed
            rows = _ordered(backend, [problem.run_spec(candidate, user, seed), problem.run_spec(incumbent, user, seed)])
            answer = compare(user, rows[0], rows[1], query)
            solver.tell(answer)
            record = {
                "query": query + 1,
                "episode_seed": seed,
                "candidate": dict(zip(problem.parameter_names, map(float, candidate))),
                "incumbent": dict(zip(problem.parameter_names, map(float, incumbent))),
                "preference": answer,
                "candidate_status": rows[0].get("status"),
                "incumbent_status": rows[1].get("status"),
                "candidate_metrics": rows[0].get("metrics"),
                "incumbent_metrics": rows[1].get("metrics"),
                "best": dict(zip(problem.parameter_names, map(float, solver.best))),
                "wall_s": time.perf_counter() - start,
            }
            history.append(record)
            if history_handle is not None:
                history_handle.write(json.dumps(record, default=str) + "\n")
                history_handle.flush()
            if progress:
                print(f"query {query + 1}/{max_queries}: preference {answer:+d}, best "
                      + ", ".join(f"{k}={v:.4g}" for k, v in record["best"].items()), flush=True)
    finally:
        if history_handle is not None:
            history_handle.close()
    wall = time.perf_counter() - start
    summary = {
        "task_id": problem.task_id,
        "controller": problem.controller,
        "parameters": list(problem.parameter_names),
        "lower": list(problem.lower),
        "upper": list(problem.upper),
        "queries": max_queries,
        "best": dict(zip(problem.parameter_names, map(float, solver.best))),
        "best_controller_options": problem.controller_options(solver.best),
        "glisp_seed": (settings or GlispSettings()).seed,
        "wall_s": wall,
        "user": getattr(user, "describe", lambda: {})(),
    }
    if out is not None:
        (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
        plot_tuning(history, problem, out / "tuning.png")
    return summary


def plot_tuning(history: list[dict[str, Any]], problem: TuningProblem, path: str | Path) -> Path:
    """Parameters tried (dots), incumbent (line) and answers per query."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(problem.parameter_names)
    fig, axes = plt.subplots(n + 1, 1, figsize=(7, 2.0 * (n + 1)), sharex=True)
    queries = [h["query"] for h in history]
    for axis, name, low, high in zip(axes, problem.parameter_names, problem.lower, problem.upper):
        axis.plot(queries, [h["candidate"][name] for h in history], "o", ms=4, label="candidate")
        axis.plot(queries, [h["best"][name] for h in history], "-", label="best so far")
        axis.set_ylim(low, high)
        axis.set_ylabel(name)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].step(queries, [h["preference"] for h in history], where="mid")
    axes[-1].set_yticks([-1, 0, 1], ["candidate", "tie", "best"])
    axes[-1].set_ylabel("preferred")
    axes[-1].set_xlabel("query")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


class PersistentProcessBackend:
    """A process pool kept alive across calls (the sweep's pool is rebuilt per sweep).

    Tuning asks for two rollouts per query; re-spawning workers (imports, model
    parsing) per query would cost more than the rollouts. Workers keep their
    env/controller caches (:mod:`interaction_bench.sweep`). Use as a context manager.
    """

    def __init__(self, workers: int = 2) -> None:
        import concurrent.futures
        import multiprocessing

        self.workers = max(1, int(workers))
        self._pool = concurrent.futures.ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"))

    def imap_unordered(self, fn, items):
        import concurrent.futures

        futures = [self._pool.submit(fn, item) for item in items]
        for future in concurrent.futures.as_completed(futures):
            yield future.result()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> "PersistentProcessBackend":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def make_tuning_backend(workers: int):
    return SerialBackend() if workers <= 1 else PersistentProcessBackend(workers)


def tuning_box(task_id: str, controller: str) -> tuple[tuple[str, ...], tuple[float, ...], tuple[float, ...]]:
    """The tuned options and their box, from the controller class's ``tuning_parameters``."""
    from interaction_bench.catalog import controller_class

    parameters = getattr(controller_class(task_id, controller), "tuning_parameters", None)
    if not parameters:
        raise ValueError(f"controller {controller!r} declares no tuning_parameters")
    names = tuple(parameters)
    return names, tuple(float(parameters[n][0]) for n in names), tuple(float(parameters[n][1]) for n in names)


def simulated_users_module(task_id: str):
    """The task package's ``simulated_users`` module (by convention, next to its env).

    Its ``sample_users(seed, n, inconsistency_probability=..., task=task_id)`` returns users
    whose ``task_options`` are valid for ``task_id``.
    """
    import importlib

    from interaction_bench.catalog import task_spec

    package = task_spec(task_id).entry_point.partition(":")[0].rpartition(".")[0]
    try:
        return importlib.import_module(f"{package}.simulated_users")
    except ImportError:
        raise ValueError(f"task {task_id} has no simulated users ({package}.simulated_users)") from None


def cli_tune(args) -> int:
    """``interaction-bench tune``: one tuning run with one simulated user (see cli.py)."""
    from interaction_bench.catalog import validate_task_options
    from interaction_bench.options import parse_assignments

    if args.queries < 4 or args.queries > 500:
        raise ValueError(f"--queries must be in [4, 500], got {args.queries}")
    if args.workers < 1 or args.workers > 64:
        raise ValueError(f"--workers must be in [1, 64], got {args.workers}")
    if not 0.0 <= args.inconsistency <= 0.5:
        raise ValueError(f"--inconsistency must be in [0, 0.5], got {args.inconsistency}")
    if args.user < 0:
        raise ValueError(f"--user must be >= 0, got {args.user}")
    names, lower, upper = tuning_box(args.task_id, args.controller)
    task_options = dict(parse_assignments(args.set))
    users = simulated_users_module(args.task_id).sample_users(args.user_seed, args.user + 1,
                                                               inconsistency_probability=args.inconsistency,
                                                               task=args.task_id)
    user = users[args.user]
    validate_task_options(args.task_id, {**task_options, **user.task_options})
    problem = TuningProblem(args.task_id, args.controller, names, lower, upper,
                            task_options=task_options)
    settings = GlispSettings(seed=args.seed)
    backend = make_tuning_backend(args.workers)
    try:
        summary = run_tuning(problem, user, args.queries, args.out, backend, settings,
                             episode_seed=args.episode_seed, progress=not args.quiet)
    finally:
        close = getattr(backend, "close", None)
        if close is not None:
            close()
    print(f"tune: {args.queries} queries in {summary['wall_s']:.1f} s with {args.workers} worker(s); best "
          + ", ".join(f"{k}={v:.4g}" for k, v in summary["best"].items())
          + f"; history, summary.json and tuning.png in {args.out}")
    return 0
