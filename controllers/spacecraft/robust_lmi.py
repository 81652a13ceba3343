"""Robust state-feedback gain of Sec. III.B, Eqs. (39)-(41) of papers/000.

Design model: chi = [x_dot, y_dot, e] of Eq. (39), discretized with a zero-order
hold at T_s (the LMI (40) is a discrete-time, Schur, decay-rate condition), at
the four vertices (k_i, c_j), k in {300, 2.7e5} N/m, c in {0.35, 1e3} N s/m.
For each vertex the Schur complement of (40) with Y = K Q gives

    [[e^{-2 lambda T_s} Q - s I,  A_d,i Q + B_d,j Y],
     [(A_d,i Q + B_d,j Y)^T,      Q              ]]  >= 0,   Q >= s I,  s >= 0    (Eq. 41)

and K = Y Q^-1.

The objective line of (41) is garbled in the extraction ("min g g.r"), and the
problem it belongs to is degenerate at the paper's vertices (issue 12): the
LMIs (40) hold only with an almost singular common Q (its smallest eigenvalue
is 1e-8 of the largest, in every state scaling tried), the optimal slack s is
0 (to solver tolerance) for every normalization, and the gain the solver
returns is decided by its path: rescaling y_dot by 10-1000 moves K's e entry
between 0.010 and 0.053 (5x) with s = 0 throughout; a decay-rate bisection on
(40) returns "feasible" gains that fail the vertex check for lambda >= 0.1;
the dilated (parameter-dependent Lyapunov) form of de Oliveira et al. also
gives s = 0. So no objective over the feasible set of (41) picks a
well-defined K in double precision.

Offered objectives (``objective=``):

* ``"max_decay_rate"`` (default, issue 12): the gain that maximizes the
  guaranteed decay rate of the slowest vertex, i.e. minimizes
  max_ij rho(A_d,i + B_d,j K) -- the quantity (40) bounds by e^{-lambda T_s}.
  The plant of (39) is block-diagonal (x_dot alone; y_dot and e together), so
  K has the same structure: the x_dot loop is deadbeat (K_11 = -1/T_s, radius 0,
  its optimum) and (K_22, K_23) solve a two-parameter min-max problem
  (Nelder-Mead from a fixed grid of starts; every start that converges reaches
  the same optimum to 1e-8). Result: K = [[-2000, 0, 0], [0, -252.2, 3.748]],
  slowest vertex decay 0.281 1/s (the paper asks for lambda = 0.05), and the
  spectral radius over a 25 x 25 grid of the (k, c) rectangle peaks at the
  vertex (the design is robust on the sampled interior too). A common Q that
  certifies (40) for this K does not exist with margin (nor, numerically, for
  any gain: see above); the vertex decay check is what is verified.
* ``"max_slack_trace"``: the previous default: maximize s subject to
  trace(Q) <= 1 -- degenerate (s = 0); Clarabel's path gives
  K ~ [[-2000, 0, 0], [0, -90.6, 0.0528]], the gain of ../shared/REFERENCE.md
  and of the independent rerun of the Fig. 3/5 grids.
* ``"max_slack_bounded"``: maximize s subject to Q <= I -- degenerate as well;
  K ~ [[-2000, 0, 0], [0, -91.8, 0.033]].

The robust-only closed-loop results depend strongly on this choice (the slow
pole of y at low stiffness is ~ k K_23 / |K_22|). Every design is verified
after solving: the spectral radius of A_d,i + B_d,j K at each vertex is
returned and must be <= e^{-lambda T_s}; a design that fails raises.

Solver: Clarabel (interior point, accurate). SCS's default accuracy returns
"optimal" with gains whose spectral radius exceeds 1 at this tiny margin
(e^{-2 lambda T_s} = 0.99995); see ../shared/REFERENCE.md.

Designs are cached per process (``functools.lru_cache``) and on disk (a JSON
file per design, keyed by a hash of its inputs and of ``DESIGN_CACHE_VERSION``,
in ``$INTERACTION_BENCH_CACHE_DIR`` or ``~/.cache/interaction_bench``), so a
sweep worker loads the gain instead of re-solving (0.3-1.5 s per design). A
cached design is verified on load (its vertex spectral radii are recomputed and
must match and satisfy the decay bound); anything unreadable is re-solved.
``INTERACTION_BENCH_CACHE_DIR=off`` disables the disk cache.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from interaction_bench.controllers.spacecraft.linearized_model import robust_design_model, zero_order_hold

#: Sec. IV robust controller parameters.
PAPER_STIFFNESS_VERTICES_N_PER_M = (300.0, 2.7e5)
PAPER_DAMPING_VERTICES_N_S_PER_M = (0.35, 1.0e3)
PAPER_DECAY_RATE_PER_S = 0.05
PAPER_SAMPLE_TIME_S = 5e-4
LMI_OBJECTIVES = ("max_decay_rate", "max_slack_trace", "max_slack_bounded")
DEFAULT_LMI_OBJECTIVE = "max_decay_rate"


@dataclass(frozen=True)
class RobustDesign:
    """A solved design of Eq. (41) and its verification."""

    gain: np.ndarray  # K (2x3), tau_f = K chi
    lyapunov_matrix: np.ndarray  # Q
    slack: float  # s
    spectral_radii: np.ndarray  # rho(A_d,i + B_d,j K), shape (len(k), len(c))
    decay_bound: float  # e^{-lambda T_s}
    objective: str
    solver_status: str

    @property
    def satisfies_decay_bound(self) -> bool:
        return bool(np.all(self.spectral_radii <= self.decay_bound + 1e-7))


def vertex_models(stiffness_vertices, damping_vertices, sample_time_s):
    """ZOH models (A_d,i, B_d,j) of Eq. (39) at every vertex, indexed [i][j]."""
    return [
        [zero_order_hold(*robust_design_model(k, c), sample_time_s) for c in damping_vertices]
        for k in stiffness_vertices
    ]


def closed_loop_spectral_radii(gain, stiffness_vertices, damping_vertices, sample_time_s) -> np.ndarray:
    """rho(A_d,i + B_d,j K) for every vertex (the check of Eq. 40)."""
    models = vertex_models(stiffness_vertices, damping_vertices, sample_time_s)
    return np.array(
        [[max(abs(np.linalg.eigvals(a + b @ gain))) for a, b in row] for row in models]
    )


def solve_robust_lmi(
    stiffness_vertices=PAPER_STIFFNESS_VERTICES_N_PER_M,
    damping_vertices=PAPER_DAMPING_VERTICES_N_S_PER_M,
    decay_rate_per_s: float = PAPER_DECAY_RATE_PER_S,
    sample_time_s: float = PAPER_SAMPLE_TIME_S,
    objective: str = DEFAULT_LMI_OBJECTIVE,
) -> RobustDesign:
    """Solve the design of Sec. III.B with ``objective`` (uncached; see :func:`robust_design`)."""
    if objective not in LMI_OBJECTIVES:
        raise ValueError(f"unknown LMI objective {objective!r}; choose from {LMI_OBJECTIVES}")
    if objective == "max_decay_rate":
        return max_decay_rate_design(stiffness_vertices, damping_vertices, decay_rate_per_s, sample_time_s)
    import cvxpy as cp

    n, m = 3, 2
    contraction = float(np.exp(-2.0 * decay_rate_per_s * sample_time_s))
    lyap = cp.Variable((n, n), symmetric=True)
    y_var = cp.Variable((m, n))
    slack = cp.Variable(nonneg=True)
    constraints = []
    for row in vertex_models(stiffness_vertices, damping_vertices, sample_time_s):
        for a_d, b_d in row:
            off = a_d @ lyap + b_d @ y_var
            block = cp.bmat([[contraction * lyap - slack * np.eye(n), off], [off.T, lyap]])
            # symmetrize explicitly so cvxpy accepts the PSD constraint
            constraints.append(0.5 * (block + block.T) >> 0)
    constraints.append(lyap >> slack * np.eye(n))
    constraints.append(cp.trace(lyap) <= 1 if objective == "max_slack_trace" else lyap << np.eye(n))
    problem = cp.Problem(cp.Maximize(slack), constraints)
    problem.solve(solver=cp.CLARABEL)
    if lyap.value is None:
        raise RuntimeError(f"robust LMI (41) not solved: status {problem.status}")
    q_value = lyap.value
    gain = np.linalg.solve(q_value.T, y_var.value.T).T  # K = Y Q^-1
    radii = closed_loop_spectral_radii(gain, stiffness_vertices, damping_vertices, sample_time_s)
    design = RobustDesign(
        gain=gain,
        lyapunov_matrix=q_value,
        slack=float(slack.value),
        spectral_radii=radii,
        decay_bound=float(np.exp(-decay_rate_per_s * sample_time_s)),
        objective=objective,
        solver_status=str(problem.status),
    )
    if not design.satisfies_decay_bound:
        raise RuntimeError(
            f"robust LMI gain fails the decay check: spectral radii {radii} > {design.decay_bound}"
        )
    return design


def max_decay_rate_design(
    stiffness_vertices=PAPER_STIFFNESS_VERTICES_N_PER_M,
    damping_vertices=PAPER_DAMPING_VERTICES_N_S_PER_M,
    decay_rate_per_s: float = PAPER_DECAY_RATE_PER_S,
    sample_time_s: float = PAPER_SAMPLE_TIME_S,
) -> RobustDesign:
    """K minimizing the largest vertex spectral radius of (40) (module docstring, ``max_decay_rate``)."""
    import scipy.optimize

    models = [pair for row in vertex_models(stiffness_vertices, damping_vertices, sample_time_s) for pair in row]

    def gain(z):
        return np.array([[-1.0 / sample_time_s, 0.0, 0.0], [0.0, z[0], z[1]]])

    def worst_radius(z):
        k = gain(z)
        return max(max(abs(np.linalg.eigvals(a + b @ k))) for a, b in models)

    best = None
    for k_yd in (-30.0, -300.0, -3000.0):  # fixed starts: deterministic
        for k_e in (0.01, 0.3, 3.0):
            result = scipy.optimize.minimize(
                worst_radius, [k_yd, k_e], method="Nelder-Mead",
                options={"xatol": 1e-10, "fatol": 1e-15, "maxiter": 4000},
            )
            if best is None or result.fun < best.fun:
                best = result
    k = gain(best.x)
    radii = closed_loop_spectral_radii(k, stiffness_vertices, damping_vertices, sample_time_s)
    design = RobustDesign(
        gain=k,
        lyapunov_matrix=np.full((3, 3), np.nan),  # no common Q with margin exists (module docstring)
        slack=float("nan"),
        spectral_radii=radii,
        decay_bound=float(np.exp(-decay_rate_per_s * sample_time_s)),
        objective="max_decay_rate",
        solver_status="nelder-mead: " + ("converged" if best.success else str(best.message)),
    )
    if not design.satisfies_decay_bound:
        raise RuntimeError(f"max-decay gain fails the decay check: spectral radii {radii} > {design.decay_bound}")
    return design


#: bump when a design algorithm changes: old cache files are then ignored
DESIGN_CACHE_VERSION = 1


def cache_directory() -> Path | None:
    """Where designs are cached on disk (None: disabled)."""
    from interaction_bench.compiled import cache_root

    root = cache_root()
    return None if root is None else root / "robust_lmi"


def _cache_file(key_inputs: dict) -> Path | None:
    folder = cache_directory()
    if folder is None:
        return None
    digest = hashlib.sha256(json.dumps(key_inputs, sort_keys=True).encode()).hexdigest()[:24]
    return folder / f"{key_inputs['objective']}_{digest}.json"


def _load_cached(path: Path, inputs: dict) -> RobustDesign | None:
    try:
        record = json.loads(path.read_text())
        if record.get("inputs") != inputs:
            return None
        gain = np.array(record["gain"], dtype=float)
        radii = closed_loop_spectral_radii(gain, inputs["stiffness_vertices"], inputs["damping_vertices"],
                                           inputs["sample_time_s"])
        if not np.allclose(radii, record["spectral_radii"], rtol=0, atol=1e-12):
            return None
        design = RobustDesign(
            gain=gain,
            lyapunov_matrix=np.array(record["lyapunov_matrix"], dtype=float),
            slack=float(record["slack"]),
            spectral_radii=radii,
            decay_bound=float(np.exp(-inputs["decay_rate_per_s"] * inputs["sample_time_s"])),
            objective=inputs["objective"],
            solver_status=str(record["solver_status"]) + " (disk cache)",
        )
        return design if design.satisfies_decay_bound else None
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _store(path: Path, inputs: dict, design: RobustDesign) -> None:
    record = {
        "inputs": inputs,
        "gain": design.gain.tolist(),
        "lyapunov_matrix": np.nan_to_num(design.lyapunov_matrix, nan=float("nan")).tolist(),
        "slack": design.slack,
        "spectral_radii": design.spectral_radii.tolist(),
        "solver_status": design.solver_status,
    }
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=path.parent, delete=False, suffix=".tmp") as handle:
            json.dump(record, handle)
        os.replace(handle.name, path)  # atomic: concurrent workers never see half a file
    except OSError:
        pass  # a read-only cache location only costs the re-solve


@functools.lru_cache(maxsize=16)
def _cached(stiffness_vertices, damping_vertices, decay_rate_per_s, sample_time_s, objective):
    inputs = {
        "version": DESIGN_CACHE_VERSION,
        "stiffness_vertices": list(stiffness_vertices),
        "damping_vertices": list(damping_vertices),
        "decay_rate_per_s": decay_rate_per_s,
        "sample_time_s": sample_time_s,
        "objective": objective,
    }
    path = _cache_file(inputs)
    if path is not None and path.exists():
        design = _load_cached(path, inputs)
        if design is not None:
            return design
    design = solve_robust_lmi(stiffness_vertices, damping_vertices, decay_rate_per_s, sample_time_s, objective)
    if path is not None:
        _store(path, inputs, design)
    return design


def robust_design(
    stiffness_vertices=PAPER_STIFFNESS_VERTICES_N_PER_M,
    damping_vertices=PAPER_DAMPING_VERTICES_N_S_PER_M,
    decay_rate_per_s: float = PAPER_DECAY_RATE_PER_S,
    sample_time_s: float = PAPER_SAMPLE_TIME_S,
    objective: str = DEFAULT_LMI_OBJECTIVE,
) -> RobustDesign:
    """Cached :func:`solve_robust_lmi` (designed once per process and parameter set)."""
    return _cached(
        tuple(float(k) for k in stiffness_vertices),
        tuple(float(c) for c in damping_vertices),
        float(decay_rate_per_s),
        float(sample_time_s),
        str(objective),
    )
