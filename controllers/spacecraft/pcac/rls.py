"""Recursive least squares for the input-output model (42), Eqs. (42)-(49) of papers/000.

Model (42): y_k = -sum_i F_i y_{k-i} + sum_i G_i tau_{f,k-i}, coefficients
w = vec[F_1 ... F_n G_1 ... G_n] (Eq. 45, column-major vec), regressor
phi_k = [-y_{k-1}^T ... -y_{k-n}^T  tau_{k-1}^T ... tau_{k-n}^T] kron I_p (Eq. 46),
so phi_k w = Theta a_k with Theta = [F_1 ... G_n] (p x r) and a_k the bracket
(r = n (p + m)).

Update (Eqs. 48-49, in the form used by the authors' group, Algorithm 1):

    L = P_k / lambda_k
    P_{k+1} = L - L phi^T (I_p + phi L phi^T)^-1 phi L
    w_{k+1} = w_k + P_{k+1} phi^T (y_k - phi w_k)

(Algorithm 1 as printed updates w before P although w's update needs P_{k+1}:
P is computed first here.)

Structure: phi = a^T kron I_p. If P_k = Pbar_k kron I_p (true for the paper's
P_0 = 10 I_35 = 10 I_7 kron I_5), then phi P phi^T = (a^T Pbar a) I_p and the
update keeps the Kronecker form with the *scalar-output* RLS on Pbar (r x r):

    Pbar_{k+1} = L - L a a^T L / (1 + a^T L a),   L = Pbar_k / lambda_k
    Theta_{k+1} = Theta_k + (y_k - Theta_k a) (Pbar_{k+1} a)^T

which is exactly Eqs. (48)-(49) at 1/p^3 of the cost (7x7 instead of 35x35).
``structured_rls_update`` implements this; ``rls_update`` is the general form
(any P_0), used by tests to check the equivalence.
"""

from __future__ import annotations

import numpy as np


def regressor_vector(past_outputs: np.ndarray, past_inputs: np.ndarray) -> np.ndarray:
    """a_k = [-y_{k-1}; ...; -y_{k-n}; tau_{k-1}; ...; tau_{k-n}] (the bracket of Eq. 46).

    ``past_outputs`` has rows y_{k-1}, ..., y_{k-n}; ``past_inputs`` rows tau_{k-1}, ...
    """
    return np.concatenate([-np.ravel(past_outputs), np.ravel(past_inputs)])


def regressor_matrix(regressor: np.ndarray, output_dim: int) -> np.ndarray:
    """phi_k = a_k^T kron I_p (Eq. 46), shape (p, r p)."""
    return np.kron(regressor[None, :], np.eye(output_dim))


def coefficients_to_vector(coefficients: np.ndarray) -> np.ndarray:
    """w = vec(Theta) (Eq. 45), column-major."""
    return coefficients.reshape(-1, order="F")


def vector_to_coefficients(w: np.ndarray, output_dim: int) -> np.ndarray:
    """Theta = [F_1 ... F_n G_1 ... G_n] from w (inverse of Eq. 45)."""
    return w.reshape(output_dim, -1, order="F")


def split_coefficients(coefficients: np.ndarray, order: int, output_dim: int, input_dim: int):
    """(F_1..F_n, G_1..G_n) as arrays of shape (n, p, p) and (n, p, m)."""
    p = output_dim
    f_part = coefficients[:, : order * p].reshape(p, order, p).transpose(1, 0, 2)
    g_part = coefficients[:, order * p :].reshape(p, order, input_dim).transpose(1, 0, 2)
    return f_part, g_part


def prediction_error(coefficients: np.ndarray, regressor: np.ndarray, output: np.ndarray) -> np.ndarray:
    """z_k = y_k - phi_k w_k (Eqs. 44, 47), the a-priori error."""
    return output - coefficients @ regressor


def rls_update(
    w: np.ndarray, covariance: np.ndarray, phi: np.ndarray, output: np.ndarray, forgetting_factor: float
) -> tuple[np.ndarray, np.ndarray]:
    """General RLS step, Eqs. (48)-(49): returns (w_{k+1}, P_{k+1})."""
    scaled = covariance / forgetting_factor
    gain_t = np.linalg.solve(np.eye(phi.shape[0]) + phi @ scaled @ phi.T, phi @ scaled)
    new_covariance = scaled - scaled @ phi.T @ gain_t
    new_covariance = 0.5 * (new_covariance + new_covariance.T)
    new_w = w + new_covariance @ phi.T @ (output - phi @ w)
    return new_w, new_covariance


def structured_rls_update(
    coefficients: np.ndarray,
    covariance_factor: np.ndarray,
    regressor: np.ndarray,
    output: np.ndarray,
    forgetting_factor: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. (48)-(49) for P = Pbar kron I_p (module docstring): returns (Theta_{k+1}, Pbar_{k+1})."""
    scaled = covariance_factor / forgetting_factor
    scaled_regressor = scaled @ regressor
    new_factor = scaled - (scaled_regressor[:, None] * scaled_regressor) / (1.0 + regressor @ scaled_regressor)
    error = output - coefficients @ regressor
    new_coefficients = coefficients + error[:, None] * (new_factor @ regressor)
    return new_coefficients, new_factor
