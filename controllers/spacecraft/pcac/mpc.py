"""The MPC of PCAC, Eqs. (58)-(61) of papers/000: prediction, condensed QP, solvers.

Prediction (58): with the BOCF model (53) x_{i+1|k} = Ahat x_{i|k} + Bhat u_{i|k},
y_{i|k} = Chat x_{i|k},

    Y_{1|k,l} = Gamma x_{1|k} + T U_{1|k,l},
    Gamma = [Chat; Chat Ahat; ...; Chat Ahat^{l-1}],
    T = block lower-triangular Toeplitz of H_i = Chat Ahat^{i-1} Bhat with a zero
        first block row and a zero last block column (u_{1|k} first shows in
        y_{2|k}; u_{l|k} only enters the move-size cost).

Timing (``timing=``): the paper's T (zero first block row) means u_{1|k} acts one
step after x_{1|k} = Ahat xhat_k + Bhat u_k, where u_k is the augmentation
already applied at step k: the PCAC convention, in which the MPC solved at step k
supplies the augmentation of step k + 1 (``"next_step"``, default). Algorithm 2
instead applies u_{1|k} at step k; ``"current_step"`` implements that reading:
x_{1|k} = Ahat xhat_k + Bhat u_{1|k}, so y_{1|k} = Chat Ahat xhat_k + H_1 u_{1|k}
and T gains the diagonal blocks H_1 (Gamma then starts at Chat Ahat).

Cost (61) with C_t = tracked rows of y, Q = I_l kron diag(q), R = r I, reference
zero (or a constant ``reference``) and Delta U of Eq. (60)
(u_{1|k} - u_k, u_{2|k} - u_{1|k}, ...), condensed to

    min_U 1/2 U^T H U + f^T U,  u_min <= U <= u_max,
    H = 2 (T_w^T T_w + r D^T D),  f = 2 (T_w^T (W^{1/2} (C_t Gamma x_1 - ref)) - r D^T d),

where T_w = W^{1/2} C_t T, D is the block difference matrix and d = [u_k; 0].
The paper leaves the Delta U limits unspecified; none are imposed (only
|u_aug| <= 100). Everything that does not depend on the identified model
(index maps, D^T D, bounds) is built once in :class:`CondensedMpc`; each step
computes the Markov parameters with repeated squaring, gathers T_w with a
precomputed index, and forms H with one matrix product.

Solvers (``solver=``), all solving the same QP:

* ``"dense"`` (default): Cholesky of H (LAPACK potrf) and the unconstrained
  minimizer; if that violates a bound, DAQP (dual active set, exact) solves the
  box QP, warm-started with the previous active set. Exact either way.
* ``"daqp"``: DAQP on every step (warm-started active set).
* ``"osqp"``: OSQP on the condensed QP (P dense upper triangle, A = I), values
  updated and warm-started each step; H changes every step, so OSQP
  refactorizes its KKT matrix each time.
* ``"osqp_sparse"``: OSQP on the uncondensed sparse QP (inputs and BOCF states
  as variables, dynamics as equality constraints): P is constant, the
  constraint values (Ahat, Bhat) change, so it refactorizes too.

OSQP runs with eps_abs = eps_rel = 1e-9 (condensed) and 1e-8 (sparse; at 1e-9
it does not converge within 20000 iterations on small test QPs): its
termination test is relative to ||q||, and at impact |f| reaches ~1e6 with
cond(H) ~ 1e7, so at 1e-6 it reports "solved" with inputs off by up to 33 (of
the +-100 range) on QPs recorded in a closed-loop episode; at these settings
the condensed form is within 0.08 and the sparse form within 5e-5 (see
``controllers/spacecraft/bench.py``). "Solved inaccurate" counts as a failure.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse

SOLVERS = ("dense", "daqp", "osqp", "osqp_sparse")
TIMINGS = ("next_step", "current_step")

#: QP status codes reported in diagnostics (0 = solved).
QP_SOLVED = 0
QP_FAILED = 1

#: OSQP tolerances per form (see the module docstring for why they are this tight).
OSQP_DEFAULT_SETTINGS = {
    "osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 20000},
    "osqp_sparse": {"eps_abs": 1e-8, "eps_rel": 1e-8, "max_iter": 20000},
}


@dataclass(frozen=True)
class MpcSettings:
    """Sec. IV MPC parameters (paper defaults)."""

    horizon: int = 50  # l
    tracked_outputs: tuple[int, ...] = (2, 3, 4)  # C_t = [0_{3x2} I_3]
    tracking_weights: tuple[float, ...] = (1000.0, 100.0, 1.0)  # Q = I_l kron diag(.)
    move_weight: float = 1.0  # R = r I_{lm}
    input_min: float = -100.0  # u_min
    input_max: float = 100.0  # u_max
    timing: str = "next_step"
    solver: str = "dense"
    osqp_settings: dict | None = None  # None: OSQP_DEFAULT_SETTINGS[solver]

    def __post_init__(self):
        if self.timing not in TIMINGS:
            raise ValueError(f"unknown MPC timing {self.timing!r}; choose from {TIMINGS}")
        if self.solver not in SOLVERS:
            raise ValueError(f"unknown QP solver {self.solver!r}; choose from {SOLVERS}")
        if len(self.tracked_outputs) != len(self.tracking_weights):
            raise ValueError("tracked_outputs and tracking_weights must have the same length")


# --------------------------------------------------------------------------- reference math
def prediction_matrices(a_hat, b_hat, c_hat, horizon, timing="next_step"):
    """(Gamma, T) of Eq. (58), built block by block (reference implementation).

    ``next_step``: Y = Gamma x_{1|k} + T U; ``current_step``: Y = Gamma xhat_k + T U.
    """
    p, m = c_hat.shape[0], b_hat.shape[1]
    shift = 1 if timing == "current_step" else 0
    gamma = np.vstack([c_hat @ np.linalg.matrix_power(a_hat, i + shift) for i in range(horizon)])
    toeplitz = np.zeros((horizon * p, horizon * m))
    for row in range(horizon):
        for col in range(horizon):
            index = row - col + shift  # Markov index of block (row, col)
            if index >= 1:
                markov = c_hat @ np.linalg.matrix_power(a_hat, index - 1) @ b_hat
                toeplitz[row * p : (row + 1) * p, col * m : (col + 1) * m] = markov
    return gamma, toeplitz


def difference_matrix(horizon: int, input_dim: int) -> np.ndarray:
    """D with Delta U = D U - [u_k; 0] (Eq. 60)."""
    eye = np.eye(horizon * input_dim)
    return eye - np.eye(horizon * input_dim, k=-input_dim)


def matrix_powers(matrix: np.ndarray, count: int) -> np.ndarray:
    """[A^0, A^1, ..., A^{count-1}] (count, n, n) by repeated doubling (log2(count) products)."""
    n = matrix.shape[0]
    powers = np.empty((count, n, n))
    powers[0] = np.eye(n)
    filled, step = 1, matrix  # step = A^filled
    while filled < count:
        take = min(filled, count - filled)
        np.matmul(powers[:take], step, out=powers[filled : filled + take])
        filled += take
        if filled < count:
            step = powers[filled - 1] @ matrix
    return powers


@dataclass
class QpResult:
    solution: np.ndarray
    status: int
    iterations: int
    solve_time_s: float
    active_bounds: int


# --------------------------------------------------------------------------- condensed MPC
class CondensedMpc:
    """The QP (61) for a fixed structure (n = state dim, p, m, l); numeric data per step."""

    def __init__(self, state_dim: int, output_dim: int, input_dim: int, settings: MpcSettings = MpcSettings()):
        self.settings = settings
        self.n, self.p, self.m = state_dim, output_dim, input_dim
        horizon = settings.horizon
        self.horizon = horizon
        self.shift = 1 if settings.timing == "current_step" else 0
        self.tracked = np.asarray(settings.tracked_outputs)
        self.pt = len(self.tracked)
        self.sqrt_weights = np.sqrt(np.asarray(settings.tracking_weights, dtype=float))
        nu = horizon * input_dim
        self.num_variables = nu
        difference = difference_matrix(horizon, input_dim)
        self.move_hessian = 2.0 * settings.move_weight * difference.T @ difference  # 2 r D^T D
        self.lower = np.full(nu, settings.input_min)
        self.upper = np.full(nu, settings.input_max)
        # flat gather index: T_w[(row, k), (col, a)] = Gpad[row - col + shift, k, a]
        rows, ks, cols, inputs = np.meshgrid(
            np.arange(horizon), np.arange(self.pt), np.arange(horizon), np.arange(input_dim), indexing="ij"
        )
        markov_index = rows - cols + self.shift
        markov_index = np.where(markov_index >= 1, markov_index, 0)  # Gpad[0] = 0
        block = self.pt * input_dim
        self._toeplitz_index = (markov_index * block + ks * input_dim + inputs).reshape(horizon * self.pt, nu)
        self._markov_padded = np.zeros((horizon + 1, self.pt, input_dim))
        self._solver = _make_solver(settings, self)
        self.last_hessian = None

    # ------------------------------------------------------------------ data
    def qp_data(self, a_hat, b_hat, initial_state, previous_input, reference=None):
        """(H, f) of the condensed QP.

        ``initial_state`` is x_{1|k} (next_step) or xhat_k (current_step);
        ``previous_input`` is u_k of Eq. (60) (the augmentation applied at step k,
        resp. at step k - 1 for ``current_step``).
        """
        horizon, p, shift = self.horizon, self.p, self.shift
        powers = matrix_powers(a_hat, horizon + 1)  # A^0 .. A^l
        tracked_rows = powers[:, self.tracked, :]  # C_t Chat A^i (Chat = [I 0], tracked <= p)
        weighted = tracked_rows * self.sqrt_weights[None, :, None]
        self._markov_padded[1:] = weighted[:horizon] @ b_hat  # W^1/2 C_t H_i, i = 1..l
        toeplitz_w = self._markov_padded.reshape(-1)[self._toeplitz_index]
        free = weighted[shift : shift + horizon] @ initial_state  # W^1/2 C_t Gamma x (l, pt)
        if reference is not None:
            free = free - self.sqrt_weights * np.asarray(reference)
        hessian = 2.0 * (toeplitz_w.T @ toeplitz_w) + self.move_hessian
        gradient = 2.0 * (toeplitz_w.T @ free.reshape(-1))
        gradient[: self.m] -= 2.0 * self.settings.move_weight * previous_input  # -2 r D^T d
        return hessian, gradient

    def solve(self, a_hat, b_hat, initial_state, previous_input, reference=None) -> QpResult:
        """Solve (61); a failure returns status QP_FAILED and a zero solution."""
        start = time.perf_counter()
        try:
            if self.settings.solver == "osqp_sparse":
                result = self._solver.solve_model(a_hat, b_hat, initial_state, previous_input, reference)
            else:
                hessian, gradient = self.qp_data(a_hat, b_hat, initial_state, previous_input, reference)
                self.last_hessian = hessian
                result = self._solver.solve(hessian, gradient)
        except (np.linalg.LinAlgError, ValueError, RuntimeError, ArithmeticError):
            result = QpResult(np.zeros(self.num_variables), QP_FAILED, 0, 0.0, 0)
        if result.status == QP_SOLVED and not np.all(np.isfinite(result.solution)):
            result = QpResult(np.zeros(self.num_variables), QP_FAILED, result.iterations, 0.0, 0)
        result.solve_time_s = time.perf_counter() - start
        return result


# --------------------------------------------------------------------------- solvers
def _make_solver(settings: MpcSettings, mpc: CondensedMpc):
    if settings.solver == "dense":
        return DenseBoxSolver(mpc.lower, mpc.upper)
    if settings.solver == "daqp":
        return DaqpSolver(mpc.lower, mpc.upper)
    osqp_settings = settings.osqp_settings or OSQP_DEFAULT_SETTINGS[settings.solver]
    if settings.solver == "osqp":
        return OsqpCondensedSolver(mpc.lower, mpc.upper, osqp_settings)
    return OsqpSparseSolver(mpc, osqp_settings)


def _count_active(solution, lower, upper, tol=1e-5):
    return int(np.count_nonzero((solution <= lower + tol) | (solution >= upper - tol)))


class DaqpSolver:
    """DAQP (dual active set) on the box QP, warm-started with the previous active set."""

    def __init__(self, lower, upper):
        import daqp

        self._daqp = daqp
        self.lower, self.upper = lower, upper
        self._no_constraints = np.zeros((0, lower.size))
        self._sense = np.zeros(lower.size, dtype=np.int32)

    def solve(self, hessian, gradient) -> QpResult:
        x, _, exitflag, info = self._daqp.solve(
            hessian, gradient, self._no_constraints, self.upper, self.lower, self._sense
        )
        if exitflag < 1:
            self._sense[:] = 0
            return QpResult(np.zeros(self.lower.size), QP_FAILED, int(info["iterations"]), 0.0, 0)
        x = np.asarray(x)
        active = (x <= self.lower + 1e-9) | (x >= self.upper - 1e-9)
        self._sense[:] = np.where(active, 1, 0)
        return QpResult(x, QP_SOLVED, int(info["iterations"]), 0.0, int(active.sum()))


class DenseBoxSolver:
    """Cholesky + unconstrained minimizer; DAQP only when a bound would be violated (exact)."""

    def __init__(self, lower, upper):
        self.lower, self.upper = lower, upper
        self._potrf = scipy.linalg.lapack.get_lapack_funcs("potrf", (lower,))
        self._potrs = scipy.linalg.lapack.get_lapack_funcs("potrs", (lower,))
        self._fallback = DaqpSolver(lower, upper)
        self.fallback_calls = 0

    def solve(self, hessian, gradient) -> QpResult:
        factor, info = self._potrf(hessian, lower=False, clean=False, overwrite_a=False)
        if info == 0:
            x, info = self._potrs(factor, -gradient, lower=False)
            if info == 0 and np.all(x >= self.lower) and np.all(x <= self.upper):
                self._fallback._sense[:] = 0
                return QpResult(x, QP_SOLVED, 0, 0.0, 0)
        self.fallback_calls += 1
        return self._fallback.solve(hessian, gradient)


class OsqpCondensedSolver:
    """OSQP on the condensed QP: P = H (dense upper triangle), A = I, l/u = bounds."""

    def __init__(self, lower, upper, settings):
        import osqp

        self._osqp = osqp
        self.lower, self.upper = lower, upper
        self.settings = dict(settings)
        self._problem = None
        n = lower.size
        self._triu = np.triu_indices(n)
        # CSC order of a dense upper triangle: column by column, rows 0..col
        cols = np.concatenate([np.full(c + 1, c) for c in range(n)])
        rows = np.concatenate([np.arange(c + 1) for c in range(n)])
        self._csc_rows, self._csc_cols = rows, cols

    def _setup(self, hessian, gradient):
        n = self.lower.size
        values = hessian[self._csc_rows, self._csc_cols]
        indptr = np.concatenate([[0], np.cumsum(np.arange(1, n + 1))])
        p_matrix = scipy.sparse.csc_matrix((values, self._csc_rows, indptr), shape=(n, n))
        self._problem = self._osqp.OSQP()
        self._problem.setup(
            p_matrix, gradient, scipy.sparse.identity(n, format="csc"), self.lower, self.upper,
            verbose=False, warm_starting=True, polishing=False, **self.settings,
        )

    def solve(self, hessian, gradient) -> QpResult:
        if self._problem is None:
            self._setup(hessian, gradient)
        else:
            self._problem.update(q=gradient, Px=hessian[self._csc_rows, self._csc_cols])
        result = self._problem.solve(raise_error=False)
        ok = result.info.status_val == self._osqp.SolverStatus.OSQP_SOLVED  # "inaccurate" counts as failed
        if not ok:
            return QpResult(np.zeros(self.lower.size), QP_FAILED, int(result.info.iter), 0.0, 0)
        x = np.asarray(result.x)
        return QpResult(x, QP_SOLVED, int(result.info.iter), 0.0, _count_active(x, self.lower, self.upper))


class OsqpSparseSolver:
    """OSQP on the uncondensed QP: variables z = [U (l m); X (l n)], x_{i|k} stacked.

    Equalities (next_step): x_1 = x_{1|k}; x_{i+1} - Ahat x_i - Bhat u_i = 0.
    (current_step): x_1 - Bhat u_1 = Ahat xhat_k; x_{i+1} - Ahat x_i - Bhat u_{i+1} = 0.
    Cost: sum_i ||W^1/2 C_t Chat x_i - ref||^2 + r ||D U - d||^2; P is constant.
    """

    def __init__(self, mpc: CondensedMpc, settings):
        import osqp

        self._osqp = osqp
        self.mpc = mpc
        self.settings = dict(settings)
        horizon, n, m = mpc.horizon, mpc.n, mpc.m
        nu, nx = horizon * m, horizon * n
        self.nu, self.nx = nu, nx
        # cost
        state_weight = np.zeros((n, n))
        sel = mpc.tracked
        state_weight[sel, sel] = mpc.sqrt_weights**2
        p_matrix = scipy.sparse.block_diag(
            [scipy.sparse.csc_matrix(mpc.move_hessian), scipy.sparse.kron(scipy.sparse.eye(horizon), 2.0 * state_weight)],
            format="csc",
        )
        self._p_matrix = scipy.sparse.triu(p_matrix, format="csc")
        self._state_weight = state_weight
        # constraint pattern with tags: (kind, i, j) kinds: 0 const, 1 -A[i,j], 2 -B[i,j]
        shift = mpc.shift
        rows, cols, tags = [], [], []

        def add(r, c, tag):
            rows.append(r), cols.append(c), tags.append(tag)

        for step in range(horizon):  # dynamics row block `step` defines x_{step+1}
            base_row = step * n
            for i in range(n):
                add(base_row + i, nu + step * n + i, (0, 1.0))
            if step >= 1:
                for i in range(n):
                    for j in range(n):
                        add(base_row + i, nu + (step - 1) * n + j, (1, i, j))
            input_step = step - 1 + shift  # u index entering x_{step+1}
            if 0 <= input_step < horizon and (step >= 1 or shift == 1):
                for i in range(n):
                    for j in range(m):
                        add(base_row + i, input_step * m + j, (2, i, j))
        for j in range(nu):  # input bounds
            add(nx + j, j, (0, 1.0))
        order = np.arange(len(rows), dtype=float) + 1.0
        coo = scipy.sparse.coo_matrix((order, (rows, cols)), shape=(nx + nu, nu + nx))
        csc = coo.tocsc()
        csc.sort_indices()
        self._perm = (csc.data - 1.0).astype(int)  # CSC position -> entry number
        self._tags = tags
        self._kind = np.array([t[0] for t in tags])
        self._const = np.array([t[1] if t[0] == 0 else 0.0 for t in tags])
        self._a_pos = np.array([i for i, t in enumerate(tags) if t[0] == 1], dtype=int)
        self._a_ij = np.array([(t[1], t[2]) for t in tags if t[0] == 1], dtype=int).reshape(-1, 2)
        self._b_pos = np.array([i for i, t in enumerate(tags) if t[0] == 2], dtype=int)
        self._b_ij = np.array([(t[1], t[2]) for t in tags if t[0] == 2], dtype=int).reshape(-1, 2)
        self._a_structure = csc
        self._values = self._const.copy()
        self._problem = None
        self.lower = np.concatenate([np.zeros(nx), mpc.lower])
        self.upper = np.concatenate([np.zeros(nx), mpc.upper])

    def solve_model(self, a_hat, b_hat, initial_state, previous_input, reference=None) -> QpResult:
        mpc, n, m = self.mpc, self.mpc.n, self.mpc.m
        values = self._values
        values[self._a_pos] = -a_hat[self._a_ij[:, 0], self._a_ij[:, 1]]
        values[self._b_pos] = -b_hat[self._b_ij[:, 0], self._b_ij[:, 1]]
        a_data = values[self._perm]
        first = initial_state if mpc.shift == 0 else a_hat @ initial_state
        self.lower[:n] = first
        self.upper[:n] = first
        q = np.zeros(self.nu + self.nx)
        q[:m] = -2.0 * mpc.settings.move_weight * previous_input
        if reference is not None:
            ref_state = np.zeros(n)
            ref_state[mpc.tracked] = np.asarray(reference)
            q[self.nu :] = np.tile(-2.0 * self._state_weight @ ref_state, mpc.horizon)
        if self._problem is None:
            a_matrix = scipy.sparse.csc_matrix(
                (a_data, self._a_structure.indices, self._a_structure.indptr), shape=self._a_structure.shape
            )
            self._problem = self._osqp.OSQP()
            self._problem.setup(
                self._p_matrix, q, a_matrix, self.lower, self.upper,
                verbose=False, warm_starting=True, polishing=False, **self.settings,
            )
        else:
            self._problem.update(q=q, l=self.lower, u=self.upper, Ax=a_data)
        result = self._problem.solve(raise_error=False)
        ok = result.info.status_val == self._osqp.SolverStatus.OSQP_SOLVED  # "inaccurate" counts as failed
        if not ok:
            return QpResult(np.zeros(self.nu), QP_FAILED, int(result.info.iter), 0.0, 0)
        u = np.asarray(result.x[: self.nu])
        return QpResult(u, QP_SOLVED, int(result.info.iter), 0.0, _count_active(u, mpc.lower, mpc.upper))
