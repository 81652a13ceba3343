"""Compiled fast path of one PCAC contact step (numba), for the paper's configuration.

The readable reference implementation is the rest of this package
(``rls``, ``forgetting``, ``identifier``, ``bocf``, ``mpc``); this module
computes the same quantities in one compiled call per control step, for the
configuration of Sec. IV: model order n = 1, the ``next_step`` timing and the
dense QP solver (any other configuration runs the reference path). What it
does differently, and why it equals the reference to rounding
(tests/test_pcac_fast_path.py checks it over whole contact phases on soft,
stiff and Hunt-Crossley surfaces):

* identification: the same a-priori error, the same running window sums with
  the same refresh schedule, the same rank-aware F statistic (eigen-
  decomposition of the unit-diagonal Sigma_d, constants per rank precomputed
  by the reference :func:`forgetting.f_test_constants`), the same trace cap,
  and the structured RLS update of :func:`rls.structured_rls_update`;
* BOCF for n = 1: x_hat = y_k, A_hat = -F_1 + G_1 Kbar (Eqs. 54-57);
* the unconstrained minimizer of the QP (61) by a backward Riccati recursion
  over the horizon (:func:`_riccati_solution`: the QP without bounds is the
  finite-horizon LQ problem it was condensed from; O(l) 7 x 7 / 2 x 2 algebra,
  no l m x l m matrix), in the steps where cond(H) <= 1e9 is guaranteed
  (trace(H) / lambda_min(2 r D^T D), an upper bound on cond(H), computed from
  the Markov parameters). There it equals the Cholesky solution of H to
  ~1e-11 (the equality tests' tolerance is 1e-6);
* (H, f) of the reference, without forming the Toeplitz matrix: with
  G_t = W^1/2 C_t A_hat^(t-1) B_hat (the weighted Markov parameters), the
  Hessian block (i, j), j >= i, of T_w^T T_w is sum_{t=1}^{l-1-j} G_{t+j-i}^T G_t,
  accumulated as running sums per block diagonal (O(l^2) 2 x 2 blocks instead
  of the 150 x 100 x 100 product). They are formed only where needed: when the
  minimizer violates |u| <= u_max (the caller then runs the reference's exact
  DAQP fallback on the same (H, f)), and in the steps where the bound above
  exceeds 1e9 (at touch-down cond(H) reaches 1e14-1e29), which run the dense
  method: Cholesky of H (LAPACK through numba) and two triangular solves,
  operation for operation the first version of this kernel, so those
  ill-posed steps keep its answer (u is defined there only to cond(H) * eps;
  the closed-loop comparison with the reference in the tests pins it).
  ``method=METHOD_DENSE`` runs the dense method everywhere;
* :func:`_pcac_step` wraps it with the controller's per-step glue (regressor,
  u_robust = Kbar zeta, tau_f, history), so a contact step is one compiled call.

numba is optional: :data:`AVAILABLE` is False without it and the controller
uses the reference path (one log line). Compilation is cached on disk
(``cache=True``, numba's cache next to this file or in its user cache
directory) and timed separately by the benchmarks.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

LOGGER = logging.getLogger("interaction_bench.pcac")

from interaction_bench.compiled import numba  # None without numba or with INTERACTION_BENCH_NO_NUMBA=1

AVAILABLE = numba is not None

# integer state slots
HEAD, COUNT, STEP, CAPPED = 0, 1, 2, 3
# float state slots
LAMBDA, STATISTIC, TRACE = 0, 1, 2
# how the kernel finds the unconstrained minimizer (both exact; tests/test_pcac_fast_path.py)
METHOD_RICCATI, METHOD_DENSE = 0, 1
#: the Riccati method runs where trace(H) / lambda_min(2 r D^T D) >= cond(H) stays below this (the
#: well-conditioned steps); above it (at touch-down, cond(H) reaches 1e14-1e29) the dense method runs,
#: operation for operation the landed kernel, so those steps keep the landed (and the reference's) answer
RICCATI_CONDITION_LIMIT = 1e9


def _njit(function):
    if numba is None:
        return None
    return numba.njit(cache=True, nogil=True)(function)


def _identify(theta, pbar, buffer, sums, ints, floats, rank_c, rank_f, output, regressor,
              numerator_window, denominator_window, refresh_interval, forgetting_gain, trace_limit, rank_tolerance):
    """One pass of Algorithm 1 (see identifier.Identifier.update), in place."""
    p, r = theta.shape
    capacity = buffer.shape[0]
    error = np.empty(p)
    for i in range(p):
        acc = 0.0
        for j in range(r):
            acc += theta[i, j] * regressor[j]
        error[i] = output[i] - acc
    # window push (forgetting.WindowCovariances.push); sums rows: 0 shift, 1 sum_n, 2 sum_d,
    # outer_n in sums[3 : 3 + p], outer_d in sums[3 + p : 3 + 2 p]
    head = ints[HEAD]
    shift = sums[0]
    leaving_d = buffer[head] - shift
    leaving_n = buffer[(head - numerator_window - 1) % capacity] - shift
    buffer[head] = error
    head = (head + 1) % capacity
    ints[HEAD] = head
    ints[COUNT] += 1
    if ints[COUNT] % refresh_interval == 0:
        for i in range(p):
            acc = 0.0
            for k in range(capacity):
                acc += buffer[k, i]
            sums[0, i] = acc / capacity
        shift = sums[0]
        newest = (head - 1) % capacity
        for i in range(p):
            sums[1, i] = 0.0
            sums[2, i] = 0.0
            for j in range(p):
                sums[3 + i, j] = 0.0
                sums[3 + p + i, j] = 0.0
        for k in range(numerator_window + 1):
            row = buffer[(newest - numerator_window + k) % capacity] - shift
            for i in range(p):
                sums[1, i] += row[i]
                for j in range(p):
                    sums[3 + i, j] += row[i] * row[j]
        for k in range(capacity):
            row = buffer[k] - shift
            for i in range(p):
                sums[2, i] += row[i]
                for j in range(p):
                    sums[3 + p + i, j] += row[i] * row[j]
    else:
        entering = error - shift
        for i in range(p):
            sums[2, i] += entering[i] - leaving_d[i]
            sums[1, i] += entering[i] - leaving_n[i]
            for j in range(p):
                outer_e = entering[i] * entering[j]
                sums[3 + p + i, j] += outer_e - leaving_d[i] * leaving_d[j]
                sums[3 + i, j] += outer_e - leaving_n[i] * leaving_n[j]
    # F statistic (forgetting.forgetting_statistic)
    statistic = 0.0
    if ints[STEP] >= denominator_window + 1:
        count_n = numerator_window + 1
        count_d = denominator_window + 1
        sigma_n = np.empty((p, p))
        sigma_d = np.empty((p, p))
        for i in range(p):
            for j in range(p):
                sigma_n[i, j] = (sums[3 + i, j] - sums[1, i] * sums[1, j] / count_n) / (count_n - 1)
                sigma_d[i, j] = (sums[3 + p + i, j] - sums[2, i] * sums[2, j] / count_d) / (count_d - 1)
        keep = np.zeros(p, dtype=np.bool_)
        kept_count = 0
        finite = True
        for i in range(p):
            if not math.isfinite(sigma_d[i, i]):
                finite = False
            if sigma_d[i, i] > 0.0:
                keep[i] = True
                kept_count += 1
        if finite and kept_count > 0:
            index = np.empty(kept_count, dtype=np.int64)
            k = 0
            for i in range(p):
                if keep[i]:
                    index[k] = i
                    k += 1
            scale = np.empty(kept_count)
            for a in range(kept_count):
                scale[a] = 1.0 / math.sqrt(sigma_d[index[a], index[a]])
            dmat = np.empty((kept_count, kept_count))
            nmat = np.empty((kept_count, kept_count))
            for a in range(kept_count):
                for b in range(kept_count):
                    outer = scale[a] * scale[b]
                    dmat[a, b] = sigma_d[index[a], index[b]] * outer
                    nmat[a, b] = sigma_n[index[a], index[b]] * outer
            eigenvalues, vectors = np.linalg.eigh(dmat)
            largest = eigenvalues[kept_count - 1]
            trace = 0.0
            rank = 0
            for c in range(kept_count):
                if eigenvalues[c] > rank_tolerance * largest:
                    rank += 1
                    projected = 0.0
                    for a in range(kept_count):
                        inner = 0.0
                        for b in range(kept_count):
                            inner += nmat[a, b] * vectors[b, c]
                        projected += vectors[a, c] * inner
                    trace += projected / eigenvalues[c]
            if math.isfinite(trace) and trace >= 0.0:
                value = numerator_window / denominator_window * trace / rank_c[rank]
                statistic = math.sqrt(value) - math.sqrt(rank_f[rank])
    # lambda_k (50) and the trace cap
    lam = 1.0 / (1.0 + forgetting_gain * max(statistic, 0.0))
    trace_p = 0.0
    for i in range(r):
        trace_p += pbar[i, i]
    trace_p *= p
    if trace_limit > 0.0 and lam < 1.0 and trace_p > lam * trace_limit:
        lam = min(1.0, trace_p / trace_limit)
        ints[CAPPED] += 1
    floats[LAMBDA] = lam
    floats[STATISTIC] = statistic
    # structured RLS (rls.structured_rls_update), P first, then w
    scaled = pbar / lam
    scaled_regressor = np.zeros(r)
    for i in range(r):
        for j in range(r):
            scaled_regressor[i] += scaled[i, j] * regressor[j]
    denominator = 1.0
    for i in range(r):
        denominator += regressor[i] * scaled_regressor[i]
    for i in range(r):
        for j in range(r):
            pbar[i, j] = scaled[i, j] - scaled_regressor[i] * scaled_regressor[j] / denominator
    gain = np.zeros(r)  # Pbar_{k+1} a, before the symmetrization (as the reference)
    for i in range(r):
        for j in range(r):
            gain[i] += pbar[i, j] * regressor[j]
    for i in range(r):  # the symmetrization of Identifier.update
        for j in range(i + 1, r):
            mean = 0.5 * (pbar[i, j] + pbar[j, i])
            pbar[i, j] = mean
            pbar[j, i] = mean
    for i in range(p):
        for j in range(r):
            theta[i, j] += error[i] * gain[j]
    trace_p = 0.0
    for i in range(r):
        trace_p += pbar[i, i]
    floats[TRACE] = trace_p * p
    ints[STEP] += 1
    return error


def _contact_step(theta, pbar, buffer, sums, ints, floats, rank_c, rank_f, output, regressor, identify,
                  numerator_window, denominator_window, refresh_interval, forgetting_gain, trace_limit,
                  rank_tolerance, output_gain, applied, tracked, sqrt_weights, move_weight, horizon,
                  input_limit, hessian, gradient, solution, method, build_qp_data, markov, free, rows, new_rows,
                  running, gain_state, gain_input, value_xx, value_xu, value_uu, scratch_pp, scratch_pu):
    """Identification (if ``identify``), BOCF (n = 1), QP data and the unconstrained QP solution.

    Returns 0 when ``solution`` is the exact QP solution (inside the bounds),
    1 when the bounds are violated or H is not positive definite (the caller
    then solves the box QP with the reference's DAQP fallback on ``hessian`` and
    ``gradient``). ``hessian`` / ``gradient`` are the reference's (H, f).
    """
    p, r = theta.shape
    m = r - p
    if identify:
        _identify(theta, pbar, buffer, sums, ints, floats, rank_c, rank_f, output, regressor,
                  numerator_window, denominator_window, refresh_interval, forgetting_gain, trace_limit,
                  rank_tolerance)
    # BOCF, n = 1: Ahat = -F_1 + G_1 Kbar, Bhat = G_1, xhat = y (Eqs. 54-57)
    a_hat = np.empty((p, p))
    b_hat = np.empty((p, m))
    for i in range(p):
        for j in range(m):
            b_hat[i, j] = theta[i, p + j]
        for j in range(p):
            acc = -theta[i, j]
            for k in range(m):
                acc += theta[i, p + k] * output_gain[k, j]
            a_hat[i, j] = acc
    # x_{1|k} = Ahat y_k + Bhat u_k (Eq. 53, next_step timing)
    x1 = np.empty(p)
    for i in range(p):
        acc = 0.0
        for j in range(p):
            acc += a_hat[i, j] * output[j]
        for j in range(m):
            acc += b_hat[i, j] * applied[j]
        x1[i] = acc
    _markov_parameters(a_hat, b_hat, x1, tracked, sqrt_weights, horizon, markov, free, rows, new_rows)
    n_var = horizon * m
    use_riccati = method == METHOD_RICCATI and (
        _hessian_trace(markov, move_weight, horizon) <= RICCATI_CONDITION_LIMIT * _move_hessian_min_eigenvalue(
            move_weight, horizon))
    inside = False
    if use_riccati:
        inside = _riccati_solution(a_hat, b_hat, x1, applied, tracked, sqrt_weights, move_weight, horizon, solution,
                                   gain_state, gain_input, value_xx, value_xu, value_uu, scratch_pp, scratch_pu)
        if inside:
            for i in range(n_var):
                if not (abs(solution[i]) <= input_limit):
                    inside = False
                    break
        if inside and not build_qp_data:
            return 0
    _qp_data(applied, move_weight, horizon, hessian, gradient, markov, free, running)
    if use_riccati:
        return 0 if inside else 1
    return _dense_solution(hessian, gradient, solution, input_limit)


def _markov_parameters(a_hat, b_hat, x1, tracked, sqrt_weights, horizon, markov, free, rows, new_rows):
    """G_t = W^1/2 C_t A_hat^(t-1) B_hat (t = 1..l-1, in ``markov[t]``) and free_i = W^1/2 C_t A_hat^i x_{1|k}."""
    p, m = b_hat.shape
    pt = tracked.shape[0]
    # rows R_i = W^1/2 C_t Ahat^i, i = 0..l-1; G_t = R_{t-1} Bhat (t = 1..l-1); free_i = R_i x1
    # (the work arrays come preallocated: markov (l, pt, m), free (l, pt), rows / new_rows (pt, p))
    for k in range(m):
        for a in range(pt):
            markov[0, a, k] = 0.0
    for a in range(pt):
        for j in range(p):
            rows[a, j] = 0.0
        rows[a, tracked[a]] = sqrt_weights[a]
    for i in range(horizon):
        for a in range(pt):
            acc = 0.0
            for j in range(p):
                acc += rows[a, j] * x1[j]
            free[i, a] = acc
            if i + 1 < horizon:
                for k in range(m):
                    acc = 0.0
                    for j in range(p):
                        acc += rows[a, j] * b_hat[j, k]
                    markov[i + 1, a, k] = acc
        if i + 1 < horizon:
            for a in range(pt):
                for j in range(p):
                    acc = 0.0
                    for k in range(p):
                        acc += rows[a, k] * a_hat[k, j]
                    new_rows[a, j] = acc
            for a in range(pt):
                for j in range(p):
                    rows[a, j] = new_rows[a, j]


def _qp_data(applied, move_weight, horizon, hessian, gradient, markov, free, running):
    """(H, f) of the condensed QP (61) from the Markov parameters, bit-identical to the landed kernel.

    Block (i, j), j >= i, of T_w^T T_w is sum_{t=1}^{l-1-j} G_{t+j-i}^T G_t:
    running sums per block diagonal, O(l^2) 2 x 2 blocks instead of the
    150 x 100 x 100 product (the reference's largest single cost).
    """
    pt, m = markov.shape[1], markov.shape[2]
    # H = 2 (T_w^T T_w + r D^T D); block (i, j), j >= i: sum_{t=1}^{l-1-j} G_{t+d}^T G_t, d = j - i,
    # accumulated in the same order as before (bit-identical H); only the last block row and
    # column, which no running sum reaches (u_l does not enter T_w), need zeroing first
    n_var = horizon * m
    for i in range(n_var):
        for v in range(m):
            hessian[i, n_var - m + v] = 0.0
            hessian[n_var - m + v, i] = 0.0
    for d in range(horizon):
        for u in range(m):
            for v in range(m):
                running[u, v] = 0.0
        # j = l - 1 - N for N = number of terms; walk N = 1 .. l-1-d, i.e. j from l-2 down to d
        for count in range(1, horizon - d):
            t = count
            j = horizon - 1 - count
            i = j - d
            for u in range(m):
                for v in range(m):
                    acc = 0.0
                    for a in range(pt):
                        acc += markov[t + d, a, u] * markov[t, a, v]
                    running[u, v] += acc
                    value = 2.0 * running[u, v]
                    hessian[i * m + u, j * m + v] = value
                    hessian[j * m + v, i * m + u] = value
    # + 2 r D^T D: 2r on the diagonal (4r except the last block), -2r on the +-m off-diagonals
    for i in range(n_var):
        hessian[i, i] += (2.0 if i >= n_var - m else 4.0) * move_weight
        if i + m < n_var:
            hessian[i, i + m] -= 2.0 * move_weight
            hessian[i + m, i] -= 2.0 * move_weight
    # f = 2 T_w^T free - 2 r [u_k; 0]
    for j in range(horizon):
        for v in range(m):
            acc = 0.0
            for t in range(1, horizon - j):
                for a in range(pt):
                    acc += markov[t, a, v] * free[j + t, a]
            gradient[j * m + v] = 2.0 * acc
    for v in range(m):
        gradient[v] -= 2.0 * move_weight * applied[v]


def _dense_solution(hessian, gradient, solution, input_limit):
    """The landed dense method, operation for operation: Cholesky of H (LAPACK) and two triangular solves.

    0 if ``solution`` = -H^-1 f lies inside the bounds, 1 if not or if H is not
    positive definite (numerically).
    """
    n_var = hessian.shape[0]
    for i in range(n_var):
        for j in range(n_var):
            if not math.isfinite(hessian[i, j]):
                return 1
    try:
        lower = np.linalg.cholesky(hessian)
    except Exception:  # numba raises LinAlgError for a matrix that is not positive definite
        return 1
    y = np.empty(n_var)
    for i in range(n_var):
        acc = -gradient[i]
        for k in range(i):
            acc -= lower[i, k] * y[k]
        y[i] = acc / lower[i, i]
    for i in range(n_var - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, n_var):
            acc -= lower[k, i] * solution[k]
        solution[i] = acc / lower[i, i]
    for i in range(n_var):
        if not (abs(solution[i]) <= input_limit):
            return 1
    return 0


def _hessian_trace(markov, move_weight, horizon):
    """trace(H) = 2 sum_{t=1}^{l-1} (l - t) ||G_t||_F^2 + 2 r m (2 l - 1)."""
    m = markov.shape[2]
    total = 0.0
    for t in range(1, horizon):
        norm = 0.0
        for a in range(markov.shape[1]):
            for k in range(m):
                norm += markov[t, a, k] * markov[t, a, k]
        total += (horizon - t) * norm
    return 2.0 * total + 2.0 * move_weight * m * (2 * horizon - 1)


def _move_hessian_min_eigenvalue(move_weight, horizon):
    """Smallest eigenvalue of 2 r D^T D, 8 r sin^2(pi / (2 (2 l + 1))): a lower bound on that of H."""
    return 8.0 * move_weight * math.sin(math.pi / (2.0 * (2.0 * horizon + 1.0))) ** 2


def _riccati_solution(a_hat, b_hat, x1, applied, tracked, sqrt_weights, move_weight, horizon, solution,
                      gain_state, gain_input, value_xx, value_xu, value_uu, scratch_pp, scratch_pu):
    """The unconstrained minimizer of (61) by a backward Riccati recursion (O(l), no l m x l m matrix).

    The QP (61) without bounds is the finite-horizon LQ problem
    min sum_{i=1}^{l} ||W^1/2 C_t x_i||^2 + r ||u_i - u_{i-1}||^2,
    x_{i+1} = A_hat x_i + B_hat u_i, x_1 = x_{1|k}, u_0 = u_k (the same minimizer
    as 1/2 U^T H U + f^T U: H and f are this cost condensed). With the value
    function V_i(x, w) = [x; w]^T [[Pxx, Pxw], [Pxw^T, Pww]] [x; w] of
    (x_i, u_{i-1}) and V_{l+1} = 0, per stage (backwards):
    S = Pxx B + Pxw, M = r I + B^T S + Pxw^T B + Pww, N = S^T A,
    u_i = -M^-1 N x_i + r M^-1 u_{i-1},
    Pxx <- Q + A^T Pxx A - N^T M^-1 N, Pxw <- r N^T M^-1, Pww <- r I - r^2 M^-1,
    with Q = C_t^T W C_t; then a forward pass gives U. False if some M is not
    positive definite (the caller then solves the box QP on (H, f)).
    """
    p, m = b_hat.shape
    pt = tracked.shape[0]
    r = move_weight
    for i in range(p):
        for j in range(p):
            value_xx[i, j] = 0.0
        for j in range(m):
            value_xu[i, j] = 0.0
    for i in range(m):
        for j in range(m):
            value_uu[i, j] = 0.0
    inverse = np.empty((m, m))
    lower = np.empty((m, m))
    for stage in range(horizon - 1, -1, -1):
        # S = Pxx B + Pxw (p x m)
        for i in range(p):
            for k in range(m):
                acc = value_xu[i, k]
                for j in range(p):
                    acc += value_xx[i, j] * b_hat[j, k]
                scratch_pu[i, k] = acc
        # M = r I + B^T S + Pxw^T B + Pww (symmetric m x m), its Cholesky and inverse
        for u in range(m):
            for v in range(m):
                acc = value_uu[u, v]
                for j in range(p):
                    acc += b_hat[j, u] * scratch_pu[j, v] + value_xu[j, u] * b_hat[j, v]
                lower[u, v] = acc
            lower[u, u] += r
        for u in range(m):
            for v in range(u):
                mean = 0.5 * (lower[u, v] + lower[v, u])
                lower[u, v] = mean
                lower[v, u] = mean
        for u in range(m):  # in-place Cholesky M = L L^T (lower triangle)
            for v in range(u + 1):
                acc = lower[u, v]
                for k in range(v):
                    acc -= lower[u, k] * lower[v, k]
                if u == v:
                    if not (acc > 0.0 and acc < math.inf):
                        return False
                    lower[u, u] = math.sqrt(acc)
                else:
                    lower[u, v] = acc / lower[v, v]
        for col in range(m):  # M^-1 column by column
            for u in range(m):
                acc = 1.0 if u == col else 0.0
                for k in range(u):
                    acc -= lower[u, k] * inverse[k, col]
                inverse[u, col] = acc / lower[u, u]
            for u in range(m - 1, -1, -1):
                acc = inverse[u, col]
                for k in range(u + 1, m):
                    acc -= lower[k, u] * inverse[k, col]
                inverse[u, col] = acc / lower[u, u]
        # N = S^T A (m x p) into gain_state[stage] for now, then K = M^-1 N
        for u in range(m):
            for j in range(p):
                acc = 0.0
                for i in range(p):
                    acc += scratch_pu[i, u] * a_hat[i, j]
                gain_state[stage, u, j] = acc
        # Pxx <- Q + A^T Pxx A - N^T M^-1 N; first T = Pxx A into scratch_pp
        for i in range(p):
            for j in range(p):
                acc = 0.0
                for k in range(p):
                    acc += value_xx[i, k] * a_hat[k, j]
                scratch_pp[i, j] = acc
        for i in range(p):
            for j in range(p):
                acc = 0.0
                for k in range(p):
                    acc += a_hat[k, i] * scratch_pp[k, j]
                value_xx[i, j] = acc
        for a in range(pt):
            value_xx[tracked[a], tracked[a]] += sqrt_weights[a] * sqrt_weights[a]
        # K = M^-1 N into scratch_pu^T layout: reuse gain_state after computing the N^T M^-1 N term
        for u in range(m):
            for j in range(p):
                acc = 0.0
                for v in range(m):
                    acc += inverse[u, v] * gain_state[stage, v, j]
                scratch_pu[j, u] = acc  # K^T (p x m)
        for i in range(p):
            for j in range(p):
                acc = 0.0
                for u in range(m):
                    acc += gain_state[stage, u, i] * scratch_pu[j, u]
                value_xx[i, j] -= acc
        for i in range(p):
            for j in range(i):
                mean = 0.5 * (value_xx[i, j] + value_xx[j, i])
                value_xx[i, j] = mean
                value_xx[j, i] = mean
        # Pxw <- r N^T M^-1 = r K^T, Pww <- r I - r^2 M^-1; store K and r M^-1
        for i in range(p):
            for u in range(m):
                value_xu[i, u] = r * scratch_pu[i, u]
        for u in range(m):
            for j in range(p):
                gain_state[stage, u, j] = scratch_pu[j, u]
            for v in range(m):
                gain_input[stage, u, v] = r * inverse[u, v]
                value_uu[u, v] = -r * r * inverse[u, v]
            value_uu[u, u] += r
    # forward: u_i = -K_i x_i + r M_i^-1 u_{i-1}, x_{i+1} = A x_i + B u_i
    state = np.empty(p)
    previous = np.empty(m)
    for i in range(p):
        state[i] = x1[i]
    for u in range(m):
        previous[u] = applied[u]
    for stage in range(horizon):
        for u in range(m):
            acc = 0.0
            for j in range(p):
                acc -= gain_state[stage, u, j] * state[j]
            for v in range(m):
                acc += gain_input[stage, u, v] * previous[v]
            solution[stage * m + u] = acc
        for u in range(m):
            previous[u] = solution[stage * m + u]
        for i in range(p):
            acc = 0.0
            for j in range(p):
                acc += a_hat[i, j] * state[j]
            for u in range(m):
                acc += b_hat[i, u] * previous[u]
            scratch_pp[0, i] = acc
        for i in range(p):
            state[i] = scratch_pp[0, i]
    return True


def _pcac_step(output, identify, applied, past_outputs, past_inputs, theta, pbar, buffer, sums, ints, floats,
               rank_c, rank_f, numerator_window, denominator_window, refresh_interval, forgetting_gain, trace_limit,
               rank_tolerance, io, regressor, output_gain, tracked, sqrt_weights, move_weight, horizon, input_limit,
               hessian, gradient, solution, method, build_qp_data, markov, free, rows, new_rows, running, gain_state,
               gain_input, value_xx, value_xu, value_uu, scratch_pp, scratch_pu):
    """One whole PCAC contact step for n = 1 (the controller's glue moved in): Algorithm 2, steps 2-5 and tau_f.

    regressor a_k = [-y_{k-1}; tau_{k-1}] (Eq. 46) from the history, then
    :func:`_contact_step` (identification, BOCF, QP), then u_robust = Kbar zeta
    into ``io[:m]``, tau_f = u_robust + u_aug,k into ``io[m:]`` and the history
    shifted (y_{k-1} <- zeta_k, tau_{k-1} <- tau_f). Returns the QP status.
    """
    p = output.shape[0]
    m = applied.shape[0]
    for i in range(p):
        regressor[i] = -past_outputs[0, i]
    for i in range(m):
        regressor[p + i] = past_inputs[0, i]
    status = _contact_step(theta, pbar, buffer, sums, ints, floats, rank_c, rank_f, output, regressor, identify,
                           numerator_window, denominator_window, refresh_interval, forgetting_gain, trace_limit,
                           rank_tolerance, output_gain, applied, tracked, sqrt_weights, move_weight, horizon,
                           input_limit, hessian, gradient, solution, method, build_qp_data, markov, free, rows,
                           new_rows, running, gain_state, gain_input, value_xx, value_xu, value_uu, scratch_pp,
                           scratch_pu)
    for u in range(m):
        acc = 0.0
        for j in range(p):
            acc += output_gain[u, j] * output[j]
        io[u] = acc
        io[m + u] = acc + applied[u]
    for i in range(p):
        past_outputs[0, i] = output[i]
    for u in range(m):
        past_inputs[0, u] = io[m + u]
    return status


_identify_jit = _njit(_identify)
_contact_step_jit = None
_pcac_step_jit = None
if numba is not None:
    # the inner calls must see the compiled functions
    _identify = _identify_jit
    _markov_parameters = _njit(_markov_parameters)
    _qp_data = _njit(_qp_data)
    _hessian_trace = _njit(_hessian_trace)
    _move_hessian_min_eigenvalue = _njit(_move_hessian_min_eigenvalue)
    _dense_solution = _njit(_dense_solution)
    _riccati_solution = _njit(_riccati_solution)
    _contact_step_jit = numba.njit(cache=True, nogil=True)(_contact_step)
    _contact_step = _contact_step_jit
    _pcac_step_jit = numba.njit(cache=True, nogil=True)(_pcac_step)


class FastIdentifierState:
    """The identification state of :class:`identifier.Identifier` as flat arrays for the kernel."""

    def __init__(self, identifier) -> None:
        window = identifier.window
        p = identifier.output_dim
        self.theta = np.array(identifier.coefficients, dtype=float)
        self.pbar = np.array(identifier.covariance_factor, dtype=float)
        self.buffer = np.array(window.buffer, dtype=float)
        self.sums = np.zeros((3 + 2 * p, p))
        self.sums[0] = window.shift
        self.sums[1] = window.sum_n
        self.sums[2] = window.sum_d
        self.sums[3 : 3 + p] = window.outer_n
        self.sums[3 + p :] = window.outer_d
        self.ints = np.array([window.head, window.count, identifier.step, identifier.forgetting_capped_steps],
                             dtype=np.int64)
        self.floats = np.array([identifier.forgetting_factor, identifier.statistic, identifier.covariance_trace])
        constants = identifier.constants
        from interaction_bench.controllers.spacecraft.pcac import forgetting

        self.rank_c = np.ones(p + 1)
        self.rank_f = np.ones(p + 1)
        for rank in range(1, p + 1):
            used = forgetting._constants_for_rank(rank, constants.numerator_window, constants.denominator_window,
                                                  constants.significance)
            self.rank_c[rank], self.rank_f[rank] = used.c, used.threshold
        self.numerator_window = constants.numerator_window
        self.denominator_window = constants.denominator_window
        self.refresh_interval = window.refresh_interval
        self.forgetting_gain = identifier.forgetting_gain
        limit = identifier.covariance_trace_limit
        self.trace_limit = -1.0 if limit is None else float(limit)
        self.rank_tolerance = forgetting.RANK_TOLERANCE
        #: the state arguments of the kernel, in its order (arrays updated in place)
        self.kernel_state = (self.theta, self.pbar, self.buffer, self.sums, self.ints, self.floats, self.rank_c,
                             self.rank_f, self.numerator_window, self.denominator_window, self.refresh_interval,
                             self.forgetting_gain, self.trace_limit, self.rank_tolerance)

    # the attributes the controller's diagnostics read (same names as Identifier)
    @property
    def coefficients(self) -> np.ndarray:
        return self.theta

    @property
    def covariance_factor(self) -> np.ndarray:
        return self.pbar

    @property
    def forgetting_factor(self) -> float:
        return float(self.floats[LAMBDA])

    @property
    def statistic(self) -> float:
        return float(self.floats[STATISTIC])

    @property
    def covariance_trace(self) -> float:
        return float(self.floats[TRACE])

    @property
    def forgetting_capped_steps(self) -> int:
        return int(self.ints[CAPPED])

    @property
    def coefficient_vector(self) -> np.ndarray:
        return self.theta.reshape(-1, order="F")


def scratch_buffers(horizon: int, output_dim: int, input_dim: int, tracked_count: int) -> tuple:
    """The kernel's preallocated work arrays, in the order of its trailing arguments.

    Markov parameters, free response, two row blocks, a 2 x 2 running sum (for (H, f));
    Riccati: gains K_i and r M_i^-1, the value blocks Pxx, Pxw, Pww and two scratch blocks.
    """
    p, m = output_dim, input_dim
    return (np.zeros((horizon, tracked_count, m)),
            np.zeros((horizon, tracked_count)), np.zeros((tracked_count, p)), np.zeros((tracked_count, p)),
            np.zeros((m, m)), np.zeros((horizon, m, p)), np.zeros((horizon, m, m)), np.zeros((p, p)),
            np.zeros((p, m)), np.zeros((m, m)), np.zeros((p, p)), np.zeros((p, m)))


def contact_step(state: FastIdentifierState, output, regressor, identify, output_gain, applied, settings, work,
                 scratch, method: int = METHOD_RICCATI, build_qp_data: bool = False):
    """Run the kernel; returns the status (0 solved inside the bounds, 1 needs the box QP).

    ``work`` = (H, f, U); H and f are filled when the status is 1 or ``build_qp_data``
    (the Riccati method does not need them otherwise).
    """
    hessian, gradient, solution = work
    return _contact_step_jit(
        state.theta, state.pbar, state.buffer, state.sums, state.ints, state.floats, state.rank_c, state.rank_f,
        output, regressor, identify, state.numerator_window, state.denominator_window, state.refresh_interval,
        state.forgetting_gain, state.trace_limit, state.rank_tolerance, output_gain, applied,
        settings["tracked"], settings["sqrt_weights"], settings["move_weight"], settings["horizon"],
        settings["input_limit"], hessian, gradient, solution, method, build_qp_data, *scratch,
    )


def compile_time_s() -> float:
    """Compile (or load from the disk cache) the kernel on a small problem; wall time in seconds."""
    if not AVAILABLE:
        return float("nan")
    start = time.perf_counter()
    p, m, horizon = 5, 2, 4
    theta = np.zeros((p, p + m))
    theta[:, :p] = -np.eye(p)
    theta[:, p:] = 0.01
    sums = np.zeros((3 + 2 * p, p))
    ints = np.zeros(4, dtype=np.int64)
    floats = np.zeros(3)
    work = (np.zeros((horizon * m, horizon * m)), np.zeros(horizon * m), np.zeros(horizon * m))
    work = work + (METHOD_RICCATI, False) + scratch_buffers(horizon, p, m, 3)
    _contact_step_jit(theta, np.eye(p + m), np.zeros((12, p)), sums, ints, floats, np.ones(p + 1), np.ones(p + 1),
                      np.ones(p), np.ones(p + m), True, 3, 11, 100, 0.1, 1e5, 1e-9, np.zeros((m, p)),
                      np.zeros(m), np.array([2, 3, 4]), np.ones(3), 1.0, horizon, 100.0, *work)
    state = (theta, np.eye(p + m), np.zeros((12, p)), sums, ints, floats, np.ones(p + 1), np.ones(p + 1), 3, 11, 100,
             0.1, 1e5, 1e-9)
    _pcac_step_jit(np.ones(p), True, np.zeros(m), np.zeros((1, p)), np.zeros((1, m)), *state, np.zeros(2 * m),
                   np.zeros(p + m), np.zeros((m, p)), np.array([2, 3, 4]), np.ones(3), 1.0, horizon, 100.0, *work)
    return time.perf_counter() - start
