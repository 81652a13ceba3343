"""CLI ``pcac``: feedback linearization + robust gain + PCAC augmentation (Algorithm 2).

Per contact step k (Algorithm 2):

1. measure zeta_k = y_k = [theta1_dot, theta2_dot, x_dot, y_dot, e] (Eq. 34);
2. u_robust,k = K chi_k (Sec. III.B);
3. PCAC_ID (Algorithm 1, :class:`Identifier`) with y_k and the regressor of the
   previous outputs and *total* inputs tau_f = u_robust + u_aug (the
   identification models the feedback-linearized plant without the robust
   loop, Sec. III.C);
4. BOCF (53)-(57) from w_{k+1} augmented with Kbar = [0 K];
5. the QP (61) (:mod:`mpc`, built once in the constructor); a QP failure
   gives u_aug = 0 for that step and is counted;
6. tau_f,k = u_robust,k + u_aug,k into the feedback linearization (31).

Choices the paper leaves open (documented, with options):

* ``timing="next_step"`` (default): the paper's T-hat in (58) has a zero first
  block row, so the MPC solved at step k supplies the augmentation of step
  k + 1 (x_{1|k} = Ahat xhat_k + Bhat u_aug,k with the augmentation already
  applied at k; the PCAC convention). ``"current_step"`` applies u_{1|k} at k
  (the literal reading of Algorithm 2).
* w_0 (Sec. IV): F_1 = -A_d, G_1 = B_d of the zero-order-hold model of (35)-(36)
  (as re-derived in :mod:`linearized_model`, without the affine and friction
  terms, which (42) cannot represent) with k = 100 N/m, c = 1e3 N s/m at the
  configuration and velocities of the first contact step. Higher orders n > 1
  start with F_i = G_i = 0 for i >= 2.
* The first regressor of a contact phase needs one (n) contact step of data:
  identification starts at the second contact step; before that the model is
  w_0 (resp. the carried-over estimate).
* Double sampling: ``carry_identification=True`` (default) keeps w, P, the error
  buffer and k across contact phases (the paper's Fig. 7/8 show lambda_k
  dropping and tr(P_k) rising at the second contact, which needs the first
  contact's estimate and error statistics); only the regressor history and the
  augmentation restart. ``False`` re-initializes w_0 and P_0 at every contact.
* No Delta U limits (the paper gives none).

Implementation (``implementation=``): ``"fast"`` (default) runs each contact
step in the compiled kernel of :mod:`fast` (numba) when the configuration is
the paper's (order 1, ``next_step`` timing, ``dense`` solver) and numba is
installed; otherwise, and with ``"reference"``, the readable numpy path below
runs. Both give the same inputs, RLS state and QP solutions to rounding
(tests/test_pcac_fast_path.py).

Performance: the per-step matrices are small (100 x 150 at most), where
OpenBLAS's threading costs more than it gains — on the 2-core machines the QP
median was 377 us with two BLAS threads and 171 us with one. ``blas_threads=1``
(default) therefore limits the process's BLAS pool (through threadpoolctl, if
installed) when the controller is reset; ``None`` leaves it alone.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from interaction_bench import compiled

from interaction_bench.controllers.spacecraft.contact_control import Measurement
from interaction_bench.controllers.spacecraft.linearized_model import (
    INPUT_DIM,
    STATE_DIM,
    linearized_contact_model,
    zero_order_hold,
)
from interaction_bench.controllers.spacecraft.pcac import bocf, fast, mpc, rls
from interaction_bench.controllers.spacecraft.pcac.identifier import Identifier
from interaction_bench.controllers.spacecraft.robust import RobustController, RobustOptions
from interaction_bench.controllers.spacecraft.robust_lmi import (
    DEFAULT_LMI_OBJECTIVE,
    PAPER_DAMPING_VERTICES_N_S_PER_M,
    PAPER_DECAY_RATE_PER_S,
    PAPER_STIFFNESS_VERTICES_N_PER_M,
)
from interaction_bench.options import option, require

LOGGER = logging.getLogger("interaction_bench.pcac")

#: Sec. IV surface of the initial PCAC model w_0.
INITIAL_MODEL_STIFFNESS_N_PER_M = 100.0
INITIAL_MODEL_DAMPING_N_S_PER_M = 1.0e3


def initial_coefficients(
    theta, q_dot, params, sample_time_s, order=1,
    stiffness_N_per_m=INITIAL_MODEL_STIFFNESS_N_PER_M, damping_N_s_per_m=INITIAL_MODEL_DAMPING_N_S_PER_M,
):
    """Theta_0 = [F_1 .. F_n G_1 .. G_n] with F_1 = -A_d, G_1 = B_d (ZOH of Eqs. 35-36), Sec. IV."""
    model = linearized_contact_model(theta, q_dot, stiffness_N_per_m, damping_N_s_per_m, params)
    a_d, b_d = zero_order_hold(model.state_matrix, model.input_matrix, sample_time_s)
    p, m = STATE_DIM, INPUT_DIM
    theta0 = np.zeros((p, order * (p + m)))
    theta0[:, :p] = -a_d
    theta0[:, order * p : order * p + m] = b_d
    return theta0


@dataclasses.dataclass(frozen=True)
class PcacOptions(RobustOptions):
    """Options of PCAC (Sec. III.C, Algorithms 1-2); defaults are Sec. IV."""

    solver: str = option("dense", choices=mpc.SOLVERS, doc="QP (61) solver (mpc module docstring)",
                         source="our choice")
    timing: str = option("next_step", choices=mpc.TIMINGS,
                         doc="when the MPC move acts: next_step (PCAC convention, T-hat of (58)) or current_step "
                             "(Algorithm 2 read literally)", source="papers/000 Eq. (58), Algorithm 2")
    order: int = option(1, unit="", low=1, high=10, doc="model order n-hat of (42)", source="papers/000 Sec. IV")
    horizon: int = option(50, unit="control steps", low=1, high=1000, doc="MPC horizon l", source="papers/000 Sec. IV")
    initial_covariance_scale: float = option(10.0, unit="", low=0.0, low_open=True, high=1e12,
                                             doc="P_0 = scale * I (positive definite)", source="papers/000 Sec. IV")
    forgetting_gain: float = option(0.1, unit="", low=0.0, low_open=True, high=1e3, doc="eta of (50)",
                                    source="papers/000 Sec. IV")
    numerator_window: int = option(40, unit="control steps", low=1, high=100000, doc="tau_n of (51)",
                                   source="papers/000 Sec. IV")
    denominator_window: int = option(200, unit="control steps", low=2, high=1000000, doc="tau_d of (51)",
                                     source="papers/000 Sec. IV")
    significance: float = option(0.001, unit="", low=0.0, high=1.0, low_open=True, high_open=True,
                                 doc="alpha of the F-test threshold (51)", source="papers/000 Sec. IV")
    covariance_trace_limit: float | None = option(1e5, unit="", low=0.0, low_open=True, high=1e30,
                                                  doc="cap on tr(P_k) (identifier module docstring); None = no cap",
                                                  source="issue 12 (not in the paper)")
    tracking_weights: tuple[float, ...] = option((1000.0, 100.0, 1.0), unit="", low=0.0, high=1e12, length=3,
                                                 doc="Q = I_l kron diag(.) on [x_dot, y_dot, e]", source="papers/000 Sec. IV")
    move_weight: float = option(1.0, unit="", low=0.0, low_open=True, high=1e12,
                                doc="R = r I (positive definite)", source="papers/000 Sec. IV")
    augmentation_limit: float = option(100.0, unit="m/s^2 (units of tau_f)", low=0.0, low_open=True, high=1e6,
                                       doc="u_max = -u_min of (61)", source="papers/000 Sec. IV")
    carry_identification: bool = option(True, doc="keep the RLS state across the contacts of a double maneuver",
                                        source="our choice (Figs. 7-8 need it)")
    blas_threads: int | None = option(1, unit="threads", low=1, high=1024,
                                      doc="limit the BLAS pool while PCAC runs (threadpoolctl); None = leave it")

    def validate(self) -> None:
        super().validate()
        p = STATE_DIM
        require(p <= self.numerator_window < self.denominator_window,
                f"the F-test needs p = {p} <= numerator_window < denominator_window, got "
                f"{self.numerator_window} and {self.denominator_window}")
        require(self.denominator_window > p + 3,
                f"the F-test needs denominator_window > p + 3 = {p + 3}, got {self.denominator_window}")


class PcacController(RobustController):
    """Feedback linearization + robust LMI gain + PCAC (Algorithms 1-2 of papers/000)."""

    name = "pcac"
    options_class = PcacOptions

    def __init__(
        self,
        solver: str = "dense",
        timing: str = "next_step",
        order: int = 1,
        horizon: int = 50,
        initial_covariance_scale: float = 10.0,
        forgetting_gain: float = 0.1,
        numerator_window: int = 40,
        denominator_window: int = 200,
        significance: float = 0.001,
        covariance_trace_limit: float | None = 1e5,
        tracking_weights=(1000.0, 100.0, 1.0),
        move_weight: float = 1.0,
        augmentation_limit: float = 100.0,
        carry_identification: bool = True,
        lmi_objective: str = DEFAULT_LMI_OBJECTIVE,
        hold_stiffness: float = 2000.0,
        hold_damping: float = 200.0,
        blas_threads: int | None = 1,
        implementation: str = "fast",
        decay_rate_per_s: float = PAPER_DECAY_RATE_PER_S,
        stiffness_vertices=PAPER_STIFFNESS_VERTICES_N_PER_M,
        damping_vertices=PAPER_DAMPING_VERTICES_N_S_PER_M,
    ) -> None:
        super().__init__(lmi_objective=lmi_objective, decay_rate_per_s=decay_rate_per_s,
                         stiffness_vertices=stiffness_vertices, damping_vertices=damping_vertices,
                         hold_stiffness=hold_stiffness, hold_damping=hold_damping, implementation=implementation)
        self.blas_threads = blas_threads
        self._blas_limit = None
        self.order = int(order)
        self.carry_identification = bool(carry_identification)
        self.identifier_options = dict(
            initial_covariance_scale=initial_covariance_scale,
            forgetting_gain=forgetting_gain,
            numerator_window=numerator_window,
            denominator_window=denominator_window,
            significance=significance,
            covariance_trace_limit=covariance_trace_limit,
        )
        self.mpc_settings = mpc.MpcSettings(
            horizon=int(horizon),
            tracking_weights=tuple(float(w) for w in tracking_weights),
            move_weight=float(move_weight),
            input_min=-float(augmentation_limit),
            input_max=float(augmentation_limit),
            timing=timing,
            solver=solver,
        )
        # the QP structure is fixed: build it once (only numeric data change per step)
        self.mpc = mpc.CondensedMpc(self.order * STATE_DIM, STATE_DIM, INPUT_DIM, self.mpc_settings)
        self.identifier: Identifier | None = None
        self.uses_fast_path = implementation == "fast" and self._fast_path_applies()
        if self.uses_fast_path:
            horizon = self.mpc_settings.horizon
            self._fast_settings = {
                "tracked": np.asarray(self.mpc_settings.tracked_outputs, dtype=np.int64),
                "sqrt_weights": np.sqrt(np.asarray(self.mpc_settings.tracking_weights, dtype=float)),
                "move_weight": float(self.mpc_settings.move_weight),
                "horizon": int(horizon),
                "input_limit": float(self.mpc_settings.input_max),
            }
            nu = horizon * INPUT_DIM
            self._fast_work = (np.zeros((nu, nu)), np.zeros(nu), np.zeros(nu))
            self._fast_scratch = fast.scratch_buffers(horizon, STATE_DIM, INPUT_DIM, len(self.mpc_settings.tracked_outputs))
            #: the kernel's unconstrained solver (fast.METHOD_RICCATI or fast.METHOD_DENSE) and whether it
            #: forms (H, f) at every step (otherwise only when the box QP needs them); for tests and profiling
            self.fast_method = fast.METHOD_RICCATI
            self.fast_build_qp_data = False
            self._fast_io = np.zeros(2 * INPUT_DIM)  # u_robust, tau_f written by the kernel
            self._fast_regressor = np.zeros(STATE_DIM + INPUT_DIM)
        self._reset_episode_state()

    def _fast_path_applies(self) -> bool:
        settings = self.mpc_settings
        config_ok = (self.order == 1 and settings.timing == "next_step" and settings.solver == "dense"
                     and settings.input_min == -settings.input_max)
        if not config_ok:
            return False
        if not fast.AVAILABLE:
            compiled.note_fallback("PCAC", "numpy contact step, about 3x slower")
            return False
        return True

    def _reset_episode_state(self) -> None:
        self.identifier = None
        self.qp_failures = 0
        self.qp_solves = 0
        self.qp_solve_times = []
        self.forgetting_min = 1.0
        self.covariance_trace_max = 0.0
        self._clear_contact_state()
        self._last = {}

    def _clear_contact_state(self) -> None:
        p, m, n = STATE_DIM, INPUT_DIM, self.order
        self.past_outputs = np.zeros((n, p))  # rows y_{k-1}, ..., y_{k-n}
        self.past_inputs = np.zeros((n, m))  # rows tau_{f,k-1}, ...
        self.samples_in_contact = 0
        self.augmentation = np.zeros(m)  # u_aug applied at the current step (next_step timing)
        self.previous_augmentation = np.zeros(m)  # u_aug of the previous step (current_step timing)

    def reset(self, task_info: Mapping[str, Any]) -> None:
        super().reset(task_info)
        self._reset_episode_state()
        if self.blas_threads is not None and self._blas_limit is None:
            try:
                from threadpoolctl import threadpool_limits
            except ImportError:  # optional: only speed depends on it
                pass
            else:
                self._blas_limit = threadpool_limits(limits=int(self.blas_threads), user_api="blas")
        if hasattr(self.mpc._solver, "fallback_calls"):
            self.mpc._solver.fallback_calls = 0

    # ------------------------------------------------------------ contact hooks
    def start_contact(self, measurement: Measurement) -> None:
        if self.identifier is None or not self.carry_identification:
            theta0 = initial_coefficients(
                measurement.theta, measurement.q_dot, self.params, self.sample_time_s, self.order
            )
            self.identifier = Identifier(STATE_DIM, INPUT_DIM, self.order, theta0, **self.identifier_options)
            if self.uses_fast_path:
                self.identifier = fast.FastIdentifierState(self.identifier)
        self._clear_contact_state()

    def contact_feedforward(self, measurement: Measurement) -> np.ndarray:
        p, m, n = STATE_DIM, INPUT_DIM, self.order
        zeta = measurement.zeta(self.desired_force_N)
        if self.uses_fast_path:
            return self._fast_contact_feedforward(zeta)
        robust = self.output_feedback_gain @ zeta  # u_robust = K chi
        ident = self.identifier
        if self.samples_in_contact >= n:  # Algorithm 1 with phi_k from the last n steps
            ident.update(zeta, rls.regressor_vector(self.past_outputs, self.past_inputs))
        output_coefficients, input_coefficients = rls.split_coefficients(ident.coefficients, n, p, m)
        a_hat, b_hat, _ = bocf.bocf_matrices(output_coefficients, input_coefficients, self.output_feedback_gain)
        x_hat = bocf.bocf_state(zeta, self.past_outputs, self.past_inputs, output_coefficients, input_coefficients)
        if self.mpc_settings.timing == "next_step":
            applied = self.augmentation
            initial_state = a_hat @ x_hat + b_hat @ applied  # x_{1|k}, Eq. (53)
            result = self.mpc.solve(a_hat, b_hat, initial_state, applied)
            self.augmentation = result.solution[:m] if result.status == mpc.QP_SOLVED else np.zeros(m)
        else:
            result = self.mpc.solve(a_hat, b_hat, x_hat, self.previous_augmentation)
            applied = result.solution[:m] if result.status == mpc.QP_SOLVED else np.zeros(m)
            self.previous_augmentation = applied
        self.qp_solves += 1
        self.qp_failures += int(result.status != mpc.QP_SOLVED)
        self.qp_solve_times.append(result.solve_time_s)
        self.forgetting_min = min(self.forgetting_min, ident.forgetting_factor)
        self.covariance_trace_max = max(self.covariance_trace_max, ident.covariance_trace)
        feedforward = robust + applied  # tau_f,k (Algorithm 2)
        # regressor history for the next step (Eq. 46)
        if n > 1:
            self.past_outputs[1:] = self.past_outputs[:-1]
            self.past_inputs[1:] = self.past_inputs[:-1]
        self.past_outputs[0] = zeta
        self.past_inputs[0] = feedforward
        self.samples_in_contact += 1
        self._last = {"result": result, "robust": robust, "applied": applied}
        return feedforward

    def _fast_contact_feedforward(self, zeta: np.ndarray) -> np.ndarray:
        """The same step as the reference branch of :meth:`contact_feedforward`, compiled (:mod:`fast`).

        One kernel call does the regressor, identification, BOCF, the QP and
        u_robust, tau_f and the history update; Python only runs the box-QP
        fallback (DAQP) when the kernel's unconstrained minimizer leaves the bounds.
        """
        m = INPUT_DIM
        ident = self.identifier
        applied = self.augmentation
        hessian, gradient, solution = self._fast_work
        settings = self._fast_settings
        io = self._fast_io
        start = time.perf_counter()
        try:
            status = fast._pcac_step_jit(
                zeta, self.samples_in_contact >= 1, applied, self.past_outputs, self.past_inputs, *ident.kernel_state,
                io, self._fast_regressor, self.output_feedback_gain, settings["tracked"], settings["sqrt_weights"],
                settings["move_weight"], settings["horizon"], settings["input_limit"], hessian, gradient, solution,
                self.fast_method, self.fast_build_qp_data, *self._fast_scratch)
            robust, feedforward = io[:m].copy(), io[m:].copy()
        except np.linalg.LinAlgError:  # a LAPACK failure inside the kernel: the box QP solver decides
            status = 1
            robust = self.output_feedback_gain @ zeta
            feedforward = robust + applied
            self.past_outputs[0] = zeta
            self.past_inputs[0] = feedforward
        if status == 0:
            result = mpc.QpResult(solution.copy(), mpc.QP_SOLVED, 0, 0.0, 0)
        else:
            solver = self.mpc._solver
            solver.fallback_calls += 1
            try:
                result = solver._fallback.solve(hessian, gradient)
            except (np.linalg.LinAlgError, ValueError, RuntimeError, ArithmeticError):
                result = mpc.QpResult(np.zeros(self.mpc.num_variables), mpc.QP_FAILED, 0, 0.0, 0)
            if result.status == mpc.QP_SOLVED and not np.all(np.isfinite(result.solution)):
                result = mpc.QpResult(np.zeros(self.mpc.num_variables), mpc.QP_FAILED, result.iterations, 0.0, 0)
        result.solve_time_s = time.perf_counter() - start
        self.mpc.last_hessian = hessian
        self.augmentation = result.solution[:m].copy() if result.status == mpc.QP_SOLVED else np.zeros(m)
        self.qp_solves += 1
        self.qp_failures += int(result.status != mpc.QP_SOLVED)
        self.qp_solve_times.append(result.solve_time_s)
        floats = ident.floats
        if floats[fast.LAMBDA] < self.forgetting_min:
            self.forgetting_min = float(floats[fast.LAMBDA])
        if floats[fast.TRACE] > self.covariance_trace_max:
            self.covariance_trace_max = float(floats[fast.TRACE])
        self.samples_in_contact += 1
        self._last = {"result": result, "robust": robust, "applied": applied}
        return feedforward

    # -------------------------------------------------------------- reporting
    def diagnostics(self) -> Mapping[str, Any]:
        ident = self.identifier
        out: dict[str, Any] = {"in_contact": float(self.in_contact), "tau_f": self.last_feedforward}
        if ident is None:
            return out
        out.update(
            forgetting_factor=ident.forgetting_factor,
            covariance_trace=ident.covariance_trace,
            f_test_statistic=ident.statistic,
            model_coefficients=ident.coefficient_vector,
        )
        last = self._last
        if self.in_contact and last:
            result = last["result"]
            out.update(
                qp_status=float(result.status),
                qp_solve_time_s=result.solve_time_s,
                qp_iterations=float(result.iterations),
                qp_active_bounds=float(result.active_bounds),
                u_robust=last["robust"],
                u_aug=last["applied"],
            )
        return out

    def episode_metrics(self) -> Mapping[str, Any]:
        times = np.asarray(self.qp_solve_times) * 1e6
        metrics = dict(super().episode_metrics())
        metrics.update(
            qp_solver=self.mpc_settings.solver,
            fast_path=float(self.uses_fast_path),
            qp_solves=self.qp_solves,
            qp_failures=self.qp_failures,
            qp_solve_us_median=float(np.median(times)) if times.size else None,
            qp_solve_us_p99=float(np.percentile(times, 99)) if times.size else None,
            min_forgetting_factor=self.forgetting_min,
            forgetting_capped_steps=self.identifier.forgetting_capped_steps if self.identifier else 0,
            max_covariance_trace=self.covariance_trace_max,
        )
        solver = self.mpc._solver
        if hasattr(solver, "fallback_calls"):
            metrics["qp_active_set_fallbacks"] = solver.fallback_calls
        return metrics
