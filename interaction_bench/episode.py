"""One episode to a folder: ``metrics.json``, ``trajectory.npz``, PNG plots and (optionally) ``rollout.mp4``.

Used by ``interaction-bench run``, ``demo`` and ``gallery``. Everything a user
can get wrong is checked *before* the episode runs (task, controller and
their options, render size against the model's off-screen buffer, one test
frame, the output folder), and nothing of the user's is overwritten:

* a folder holding an earlier run (``metrics.json``, ``trajectory.npz``,
  ``rollout.mp4`` or a sweep's ``results.jsonl``) is refused unless
  ``overwrite=True``;
* files are written into a staging folder inside ``out_dir`` and moved into
  place only when the episode and every file are done; with ``overwrite``
  the earlier run's files (those its ``metrics.json`` lists, and the known
  names) are removed then, so an old video never sits beside new metrics.
"""

from __future__ import annotations

import json
import math
import os
import platform
import shutil
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

#: files whose presence marks a folder as holding an earlier run
RUN_MARKERS = ("metrics.json", "trajectory.npz", "rollout.mp4", "results.jsonl", "sweep.json")
MAX_RENDER_SIZE = 4096


class EpisodeError(RuntimeError):
    """The episode itself raised (controller, env); nothing was written."""


def check_out_dir(out_dir: Path, overwrite: bool) -> None:
    """Refuse an ``--out`` that holds an earlier run or a sweep, then create it (writable)."""
    from interaction_bench.sweep import prepare_out_dir

    if out_dir.is_dir():
        present = [name for name in RUN_MARKERS if (out_dir / name).exists()]
        if present and not overwrite:
            raise ValueError(
                f"--out {out_dir} holds an earlier run ({', '.join(present)}); "
                "use --overwrite to replace it, or choose another --out"
            )
        if (out_dir / "results.jsonl").exists():
            raise ValueError(f"--out {out_dir} holds a sweep (results.jsonl); choose another --out")
    prepare_out_dir(out_dir)  # a file, not writable, not creatable: one-line errors


def check_render_settings(fps: int, speed: float, width: int, height: int) -> None:
    if not (isinstance(fps, int) and 1 <= fps <= 240):
        raise ValueError(f"--fps must be an integer in [1, 240], got {fps}")
    if not (math.isfinite(speed) and 0.01 <= speed <= 1000):
        raise ValueError(f"--speed must be in [0.01, 1000] (x real time), got {speed}")
    for name, value in (("--width", width), ("--height", height)):
        if not (isinstance(value, int) and 16 <= value <= MAX_RENDER_SIZE):
            raise ValueError(f"{name} must be an integer in [16, {MAX_RENDER_SIZE}] pixels, got {value}")


def _stale_files(out_dir: Path) -> list[Path]:
    stale = {out_dir / name for name in RUN_MARKERS[:3]}
    metrics = out_dir / "metrics.json"
    if metrics.exists():
        try:
            listed = json.loads(metrics.read_text()).get("files", [])
        except (json.JSONDecodeError, AttributeError):
            listed = []
        for item in listed:
            path = out_dir / Path(item).name
            stale.add(path)
    return [p for p in stale if p.exists()]


def run_episode(
    task_id: str,
    controller_name: str,
    options: Mapping[str, Any],
    controller_options: Mapping[str, Any],
    seed: int,
    out_dir: str | Path,
    *,
    video: bool = False,
    fps: int = 30,
    speed: float = 1.0,
    width: int = 640,
    height: int = 480,
    duration_s: float | None = None,
    overwrite: bool = False,
    progress: bool = False,
    plots: bool = True,
) -> dict[str, Any]:
    """Run one episode and write its files; return the record written to ``metrics.json``."""
    from tqdm.auto import tqdm

    from interaction_bench import catalog
    from interaction_bench.plotting import plot_trajectory
    from interaction_bench.rollout import rollout, to_jsonable
    from interaction_bench.sweep import canonical_controller_options, canonical_task_options, make_env

    out_dir = Path(out_dir)
    catalog.task_spec(task_id)
    catalog.controller_spec(task_id, controller_name)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"--seed must be an integer >= 0, got {seed}")
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"--duration must be a positive number of seconds, got {duration_s}")
    requested, _ = canonical_task_options(task_id, options)
    controller_requested, _ = canonical_controller_options(task_id, controller_name, controller_options)
    if video:
        check_render_settings(fps, speed, width, height)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"--out {out_dir} is a file, not a folder; choose another --out")

    make_kwargs: dict[str, Any] = dict(requested)
    if video:
        make_kwargs.update(render_mode="rgb_array", render_width=width, render_height=height)
    env = make_env(task_id, **make_kwargs)
    staging = out_dir / f".staging-{os.getpid()}"
    try:
        base = env.unwrapped
        if video:
            limit = (int(base.model.vis.global_.offwidth), int(base.model.vis.global_.offheight))
            if width > limit[0] or height > limit[1]:
                raise ValueError(
                    f"--width {width} --height {height} exceeds this task's off-screen buffer "
                    f"({limit[0]} x {limit[1]} px); use at most --width {limit[0]} --height {limit[1]}"
                )
        controller = catalog.make_controller(task_id, controller_name, **controller_requested)
        check_out_dir(out_dir, overwrite)  # everything else is fine: now the folder
        if video:  # one test frame before the episode: a GL problem fails now, not after it
            env.reset(seed=seed)
            base.render_state(base.get_physics_state())
        max_steps = None if duration_s is None else max(1, math.ceil(duration_s / base.control_period_s - 1e-9))
        with tqdm(total=None if max_steps is None else max_steps, disable=None if progress else True,
                  desc="episode", unit="step", leave=False) as bar:
            def _progress(steps: int, sim_time: float) -> None:
                bar.update(steps - bar.n)
                bar.set_postfix_str(f"t={sim_time:.2f} s", refresh=False)

            start = time.perf_counter()
            try:
                result = rollout(env, controller, seed=seed, max_steps=max_steps, progress=_progress)
            except Exception as error:  # noqa: BLE001 - the episode failed; nothing is written
                raise EpisodeError(f"{type(error).__name__}: {error}") from error
            wall = time.perf_counter() - start
        metrics = to_jsonable(result.metrics)
        staging.mkdir(exist_ok=True)
        written: list[Path] = []
        result.trajectory.save(staging / "trajectory.npz")
        written.append(staging / "trajectory.npz")
        if plots:
            written += plot_trajectory(
                result.trajectory, list(base.plot_panels), staging, title_prefix=f"{controller_name}: "
            )
        if video:
            from interaction_bench.rendering import render_trajectory, write_video

            frames = render_trajectory(env, result.trajectory, fps=fps, speed=speed, progress=progress)
            written.append(write_video(staging / "rollout.mp4", frames, fps=fps))
        from interaction_bench import __version__

        record = {
            "task_id": task_id,
            "controller": controller_name,
            "controller_options": controller_requested,
            "options": to_jsonable(base.episode_config.as_dict()),
            "requested_options": requested,
            "seed": seed,
            "duration_s": duration_s,
            "wall_time_s": wall,
            "simulated_time_s": float(result.trajectory.time_s[-1]),
            "python": platform.python_version(),
            "package_version": __version__,
            "metrics": metrics,
        }
        names = ["metrics.json"] + [p.name for p in written]
        record["files"] = [str(out_dir / name) for name in names]
        (staging / "metrics.json").write_text(json.dumps(record, indent=2, default=str))
        # the episode and every file are done: replace the earlier run, then move in
        if overwrite:
            for path in _stale_files(out_dir):
                path.unlink()
        for name in names:
            os.replace(staging / name, out_dir / name)
        return record
    finally:
        env.close()
        shutil.rmtree(staging, ignore_errors=True)
