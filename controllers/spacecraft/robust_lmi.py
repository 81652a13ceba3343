"""Robust state-feedback gain of Sec. III.B, Eqs. (39)-(41) of papers/000.

Design model: chi = [x_dot, y_dot, e] of Eq. (39), discretized with a zero-order
hold at T_s (the LMI (40) is a discrete-time, Schur, decay-rate condition), at
the four vertices (k_i, c_j), k in {300, 2.7e5} N/m, c in {0.35, 1e3} N s/m.
For each vertex the Schur complement of (40) with Y = K Q gives

    [[e^{-2 lambda T_s} Q - s I,  A_d,i Q + B_d,j Y],
     [(A_d,i Q + B_d,j Y)^T,      Q              ]]  >= 0,   Q >= s I,  s >= 0    (Eq. 41)

and K = Y Q^-1.

The objective line of (41) is garbled in the extraction ("min g g.r"). Offered
objectives (``objective=``):

* ``"max_slack_trace"`` (default): maximize s subject to trace(Q) <= 1. The slack
  s bounds the LMI margin and the conditioning of Q; (Q, Y, s) scale together,
  so a normalization is needed and trace(Q) <= 1 is the mildest. This is the
  objective behind the gain K ~ [[-2000, 0, 0], [0, -90.6, 0.05]] quoted in
  ../shared/REFERENCE.md.
* ``"max_slack_bounded"``: maximize s subject to Q <= I (a spectral rather than
  trace normalization).

Both give K ~ [[-2000, 0, 0], [0, -91, k_e]] with k_e = 0.053 (trace) and 0.033
(bounded): the e gain, which sets the slow pole of the soft-surface loop,
moves by 40 %. Readings tried and rejected: a plain feasibility problem
(s = 0, Q >= I) is reported infeasible by Clarabel — the LMIs (40) hold only
with an almost singular common Q (its y_dot direction is ~1e-7 of the others,
the optimal s is ~0); minimizing ||Y||_F with trace(Q) = 1 returns a gain
whose spectral radius (0.99999995) fails the decay check.

The robust-only closed-loop results depend strongly on this choice (the slow
pole of y at low stiffness is set by K's y_dot and e entries). Every design is
verified after solving: the spectral radius of A_d,i + B_d,j K at each vertex is
returned and must be <= e^{-lambda T_s}; a design that fails raises.

Solver: Clarabel (interior point, accurate). SCS's default accuracy returns
"optimal" with gains whose spectral radius exceeds 1 at this tiny margin
(e^{-2 lambda T_s} = 0.99995); see ../shared/REFERENCE.md.

Designs are cached per process (``functools.lru_cache``) so episodes never
re-solve the LMI.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from interaction_bench.controllers.spacecraft.linearized_model import robust_design_model, zero_order_hold

#: Sec. IV robust controller parameters.
PAPER_STIFFNESS_VERTICES_N_PER_M = (300.0, 2.7e5)
PAPER_DAMPING_VERTICES_N_S_PER_M = (0.35, 1.0e3)
PAPER_DECAY_RATE_PER_S = 0.05
PAPER_SAMPLE_TIME_S = 5e-4
LMI_OBJECTIVES = ("max_slack_trace", "max_slack_bounded")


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
    objective: str = "max_slack_trace",
) -> RobustDesign:
    """Solve Eq. (41) with cvxpy + Clarabel (uncached; see :func:`robust_gain`)."""
    import cvxpy as cp

    if objective not in LMI_OBJECTIVES:
        raise ValueError(f"unknown LMI objective {objective!r}; choose from {LMI_OBJECTIVES}")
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


@functools.lru_cache(maxsize=16)
def _cached(stiffness_vertices, damping_vertices, decay_rate_per_s, sample_time_s, objective):
    return solve_robust_lmi(stiffness_vertices, damping_vertices, decay_rate_per_s, sample_time_s, objective)


def robust_design(
    stiffness_vertices=PAPER_STIFFNESS_VERTICES_N_PER_M,
    damping_vertices=PAPER_DAMPING_VERTICES_N_S_PER_M,
    decay_rate_per_s: float = PAPER_DECAY_RATE_PER_S,
    sample_time_s: float = PAPER_SAMPLE_TIME_S,
    objective: str = "max_slack_trace",
) -> RobustDesign:
    """Cached :func:`solve_robust_lmi` (designed once per process and parameter set)."""
    return _cached(
        tuple(float(k) for k in stiffness_vertices),
        tuple(float(c) for c in damping_vertices),
        float(decay_rate_per_s),
        float(sample_time_s),
        str(objective),
    )
