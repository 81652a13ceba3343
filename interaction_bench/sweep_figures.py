"""Summary figures of a sweep: heatmaps over 2-D grids, lines over 1-D grids."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from interaction_bench.sweep import SweepSpec, grid_is_log, metric_value

DEFAULT_METRICS = ("median_contact_force_N",)


def _axis_labels(values: list[Any]) -> list[str]:
    return [f"{v:.3g}" if isinstance(v, float) else str(v) for v in values]


def grid_table(spec: SweepSpec, rows: list[dict[str, Any]], controller: str, metric: str) -> np.ndarray:
    """Metric over the first two grid axes (mean over seeds and further axes)."""
    names = list(spec.grid)
    shape = [len(spec.grid[n]) for n in names[:2]]
    sums = np.zeros(shape)
    counts = np.zeros(shape)
    for row in rows:
        if row.get("controller") != controller or row.get("status") == "error":
            continue
        index = []
        for name in names[:2]:
            try:
                index.append(spec.grid[name].index(row["options"][name]))
            except (KeyError, ValueError):
                index = None
                break
        if index is None:
            continue
        value = metric_value(row, metric)
        if math.isfinite(value):
            sums[tuple(index)] += value
            counts[tuple(index)] += 1
    with np.errstate(invalid="ignore"):
        return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)


def summary_figures(spec: SweepSpec, rows: list[dict[str, Any]], out_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metrics = spec.heatmap_metrics or list(DEFAULT_METRICS)
    names = list(spec.grid)
    written = []
    if not names:
        return written
    for metric in metrics:
        tables = {c: grid_table(spec, rows, c, metric) for c in spec.controllers}
        finite = np.concatenate([t[np.isfinite(t)].ravel() for t in tables.values()] or [np.zeros(0)])
        if finite.size == 0:
            continue
        vmin, vmax = float(finite.min()), float(finite.max())
        if len(names) >= 2:
            fig, axes = plt.subplots(1, len(tables), figsize=(5.2 * len(tables), 4.4), squeeze=False)
            for ax, (controller, table) in zip(axes[0], tables.items()):
                image = ax.imshow(table.T, origin="lower", aspect="auto", vmin=vmin, vmax=vmax, cmap="viridis")
                ax.set_xticks(range(table.shape[0]), _axis_labels(spec.grid[names[0]]), rotation=60, fontsize=7)
                ax.set_yticks(range(table.shape[1]), _axis_labels(spec.grid[names[1]]), fontsize=7)
                ax.set_xlabel(names[0])
                ax.set_ylabel(names[1])
                ax.set_title(controller)
                for i in range(table.shape[0]):
                    for j in range(table.shape[1]):
                        if np.isfinite(table[i, j]):
                            ax.text(i, j, f"{table[i, j]:.1f}", ha="center", va="center", fontsize=6, color="w")
                fig.colorbar(image, ax=ax, label=metric)
        else:
            fig, ax = plt.subplots(figsize=(6, 4))
            for controller, table in tables.items():
                ax.plot(spec.grid[names[0]], table, marker="o", label=controller)
            if grid_is_log(spec.grid[names[0]]):
                ax.set_xscale("log")
            ax.set_xlabel(names[0])
            ax.set_ylabel(metric)
            ax.legend()
            ax.grid(alpha=0.3)
        fig.suptitle(f"{spec.task_id}: {metric}")
        fig.tight_layout()
        path = out_dir / f"heatmap_{metric.replace('.', '_')}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
