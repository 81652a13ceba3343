"""Parameter sweeps: a grid of task options x controllers x seeds.

Design:

* A sweep expands to :class:`RunSpec` items, each with a deterministic
  ``run_id`` (a hash of task, controller, options and seed).
* Each finished run appends one JSON row to ``OUT/results.jsonl`` (flushed
  and fsync'ed as it finishes). Restarting the same sweep skips every
  ``run_id`` already there, so an interrupted sweep resumes without losing
  or duplicating finished runs.
* A run never takes the sweep down: a physics divergence ends that episode
  (the env reports ``info["failure"]``) and an exception inside a run is
  caught and recorded as a row with ``status="error"``.
* Execution goes through a :class:`Backend` (``imap_unordered(fn, items)``);
  :class:`SerialBackend` and :class:`ProcessPoolBackend` are here, and
  another (e.g. Ray) only has to provide the same method.
* Worker processes keep one env per task and one controller per
  (name, options) and re-use them across runs: options go through
  ``env.reset(options=...)``, so nothing is rebuilt per run.
"""

from __future__ import annotations

import concurrent.futures
import csv
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import time
import traceback
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Protocol

import numpy as np

from interaction_bench.rollout import flatten


# ------------------------------------------------------------------ specs
@dataclass(frozen=True)
class RunSpec:
    task_id: str
    controller: str
    options: dict[str, Any]
    seed: int
    controller_options: dict[str, Any] = field(default_factory=dict)
    make_options: dict[str, Any] = field(default_factory=dict)

    @property
    def run_id(self) -> str:
        payload = json.dumps(
            [self.task_id, self.controller, self.options, self.seed, self.controller_options, self.make_options],
            sort_keys=True,
            default=str,
        )
        return hashlib.sha1(payload.encode()).hexdigest()[:16]


def parse_axis(text: str) -> tuple[str, list[Any]]:
    """Parse a grid axis ``name=log:LO:HI:N``, ``name=lin:LO:HI:N`` or ``name=a,b,c``."""
    name, sep, spec = text.partition("=")
    if not sep or not name:
        raise ValueError(f"grid axis must look like name=log:lo:hi:n or name=a,b,c; got {text!r}")
    kind, _, rest = spec.partition(":")
    if kind in ("log", "lin") and rest:
        parts = rest.split(":")
        if len(parts) != 3:
            raise ValueError(f"grid axis {text!r}: expected {kind}:lo:hi:n")
        lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
        if n < 1:
            raise ValueError(f"grid axis {text!r}: n must be >= 1")
        if kind == "log":
            if lo <= 0 or hi <= 0:
                raise ValueError(f"grid axis {text!r}: log spacing needs positive bounds")
            values = np.geomspace(lo, hi, n)
        else:
            values = np.linspace(lo, hi, n)
        return name, [float(f"{v:.6g}") for v in values]
    return name, [_scalar(v) for v in spec.split(",") if v.strip()]


def _scalar(text: str) -> Any:
    text = text.strip()
    try:
        value = float(text)
    except ValueError:
        return text
    return int(value) if value.is_integer() and "." not in text and "e" not in text.lower() else value


@dataclass
class SweepSpec:
    task_id: str
    controllers: list[str]
    grid: dict[str, list[Any]]
    base_options: dict[str, Any] = field(default_factory=dict)
    seeds: list[int] = field(default_factory=lambda: [0])
    controller_options: dict[str, dict[str, Any]] = field(default_factory=dict)
    heatmap_metrics: list[str] = field(default_factory=list)

    def runs(self) -> list[RunSpec]:
        names = list(self.grid)
        points = list(itertools.product(*(self.grid[n] for n in names))) if names else [()]
        out = []
        for controller in self.controllers:
            for point in points:
                for seed in self.seeds:
                    options = {**self.base_options, **dict(zip(names, point))}
                    out.append(
                        RunSpec(
                            task_id=self.task_id,
                            controller=controller,
                            options=options,
                            seed=int(seed),
                            controller_options=dict(self.controller_options.get(controller, {})),
                        )
                    )
        return out

    @classmethod
    def from_json(cls, path: str | Path) -> "SweepSpec":
        data = json.loads(Path(path).read_text())
        grid = {}
        for name, value in data.get("grid", {}).items():
            grid[name] = parse_axis(f"{name}={value}")[1] if isinstance(value, str) else list(value)
        return cls(
            task_id=data["task_id"],
            controllers=list(data["controllers"]),
            grid=grid,
            base_options=dict(data.get("options", {})),
            seeds=list(data.get("seeds", [0])),
            controller_options=dict(data.get("controller_options", {})),
            heatmap_metrics=list(data.get("heatmap_metrics", [])),
        )


# ---------------------------------------------------------------- backends
class Backend(Protocol):
    def imap_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]: ...


class SerialBackend:
    def imap_unordered(self, fn, items):
        for item in items:
            yield fn(item)


class ProcessPoolBackend:
    """A local process pool (spawned workers: no inherited GL or solver state)."""

    def __init__(self, workers: int) -> None:
        self.workers = max(1, int(workers))

    def imap_unordered(self, fn, items):
        context = multiprocessing.get_context("spawn")
        with concurrent.futures.ProcessPoolExecutor(self.workers, mp_context=context) as pool:
            futures = [pool.submit(fn, item) for item in items]
            for future in concurrent.futures.as_completed(futures):
                yield future.result()


def make_backend(name: str, workers: int) -> Backend:
    if name == "serial" or (name == "process" and workers <= 1):
        return SerialBackend()
    if name == "process":
        return ProcessPoolBackend(workers)
    raise ValueError(f"unknown sweep backend {name!r} (known: serial, process)")


# ------------------------------------------------------------- execution
_WORKER_CACHE: dict[Any, Any] = {}


def _cached_env(task_id: str, make_options: Mapping[str, Any]):
    import gymnasium

    import interaction_bench  # noqa: F401  (registers the tasks in spawned workers)

    key = ("env", task_id, json.dumps(make_options, sort_keys=True, default=str))
    if key not in _WORKER_CACHE:
        _WORKER_CACHE[key] = gymnasium.make(task_id, **make_options)
    return _WORKER_CACHE[key]


def _cached_controller(task_id: str, name: str, options: Mapping[str, Any]):
    from interaction_bench.catalog import make_controller

    key = ("controller", task_id, name, json.dumps(options, sort_keys=True, default=str))
    if key not in _WORKER_CACHE:
        _WORKER_CACHE[key] = make_controller(task_id, name, **options)
    return _WORKER_CACHE[key]


def execute_run(spec: RunSpec) -> dict[str, Any]:
    """Run one episode; never raises (errors become a row with status 'error')."""
    from interaction_bench.rollout import rollout, to_jsonable

    row: dict[str, Any] = {
        "run_id": spec.run_id,
        "task_id": spec.task_id,
        "controller": spec.controller,
        "seed": spec.seed,
        "options": spec.options,
        "controller_options": spec.controller_options,
    }
    start = time.perf_counter()
    try:
        env = _cached_env(spec.task_id, spec.make_options)
        controller = _cached_controller(spec.task_id, spec.controller, spec.controller_options)
        result = rollout(env, controller, seed=spec.seed, options=spec.options, record_states=False)
        row["metrics"] = to_jsonable(result.metrics)
        row["status"] = "failed" if result.metrics.get("failure") else "ok"
        row["failure"] = result.metrics.get("failure")
    except Exception as error:  # noqa: BLE001 - one run must never end the sweep
        row["status"] = "error"
        row["failure"] = f"{type(error).__name__}: {error}"
        row["traceback"] = traceback.format_exc()
    row["wall_s"] = time.perf_counter() - start
    return row


# ----------------------------------------------------------- results table
def read_results(path: str | Path) -> list[dict[str, Any]]:
    """Rows of a results.jsonl; a torn last line (interrupted write) is ignored."""
    path = Path(path)
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if not line:
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


def _append_row(handle, row: Mapping[str, Any]) -> None:
    handle.write(json.dumps(row, default=str) + "\n")
    handle.flush()
    os.fsync(handle.fileno())


def write_csv(rows: list[dict[str, Any]], path: str | Path) -> Path:
    flat_rows = []
    for row in rows:
        flat = {k: row.get(k) for k in ("run_id", "controller", "seed", "status", "failure", "wall_s")}
        flatten("option", row.get("options", {}), flat)
        flatten("metric", row.get("metrics", {}), flat)
        flat_rows.append(flat)
    columns: list[str] = []
    for flat in flat_rows:
        columns += [c for c in flat if c not in columns]
    path = Path(path)
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        writer.writerows(flat_rows)
    return path


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    backend: Backend | None = None,
    progress: bool = True,
    figures: bool = True,
) -> list[dict[str, Any]]:
    """Run (or resume) a sweep; return all rows (old and new)."""
    from tqdm.auto import tqdm

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "sweep.json").write_text(json.dumps(asdict(spec), indent=2, default=str))
    results_path = out_dir / "results.jsonl"
    runs = spec.runs()
    wanted = {r.run_id for r in runs}
    done = {row["run_id"]: row for row in read_results(results_path) if row.get("run_id") in wanted}
    pending = [r for r in runs if r.run_id not in done]
    backend = backend or SerialBackend()
    rows = list(done.values())
    with results_path.open("a") as handle, tqdm(
        total=len(runs), initial=len(done), disable=not progress, desc="sweep", unit="run"
    ) as bar:
        for row in backend.imap_unordered(execute_run, pending):
            _append_row(handle, row)
            rows.append(row)
            bar.update(1)
    write_csv(rows, out_dir / "results.csv")
    if figures:
        from interaction_bench.sweep_figures import summary_figures

        summary_figures(spec, rows, out_dir)
    return rows


def grid_is_log(values: list[Any]) -> bool:
    numbers = [v for v in values if isinstance(v, (int, float))]
    if len(numbers) < 3 or min(numbers) <= 0:
        return False
    ratios = np.diff(np.log(numbers))
    return bool(np.allclose(ratios, ratios[0], rtol=1e-3)) and not np.allclose(np.diff(numbers), np.diff(numbers)[0])


def metric_value(row: Mapping[str, Any], metric: str) -> float:
    value: Any = row.get("metrics", {})
    for part in metric.split("."):
        if not isinstance(value, Mapping) or part not in value:
            return math.nan
        value = value[part]
    return float(value) if isinstance(value, (int, float)) and value is not None else math.nan
