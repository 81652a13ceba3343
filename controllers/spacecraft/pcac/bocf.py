"""Block-observable canonical form of the identified model, Eqs. (53)-(57) of papers/000.

The model (42) with coefficients F_i, G_i (from w_{k+1}) is realized as

    x_{k+1} = A0 x_k + Bhat tau_{f,k},   y_k = Chat x_k,

A0 = [[-F_1, I, 0, ...], [-F_2, 0, I, ...], ..., [-F_n, 0, ..., 0]],
Bhat = [G_1; ...; G_n], Chat = [I_p 0 ... 0] (Eqs. 56-57), whose state is known
from past data (Eqs. 54-55), so MPC needs no observer.

Augmentation with the robust controller (Eq. 56): the plant input is
tau_f = Kbar y + u_aug with Kbar = [0_{2x2} K] (Algorithm 2: K acts on
chi = [x_dot, y_dot, e], the last three entries of y = zeta), hence

    Ahat = A0 + Bhat Kbar Chat,    x_{1|k} = Ahat xhat_k + Bhat u_aug.      (Eq. 53)

The paper writes Bhat K (n = 1, Chat = I); for n > 1 the gain acts on the
output y = Chat x, i.e. Bhat Kbar Chat, which is what is implemented.
"""

from __future__ import annotations

import numpy as np


def bocf_state(
    output: np.ndarray,
    past_outputs: np.ndarray,
    past_inputs: np.ndarray,
    output_coefficients: np.ndarray,
    input_coefficients: np.ndarray,
) -> np.ndarray:
    """xhat_k of Eqs. (54)-(55).

    ``output`` is y_k; ``past_outputs``/``past_inputs`` have rows y_{k-1}, ..., y_{k-n}
    and tau_{f,k-1}, ..., (at least n - 1 rows are used); ``output_coefficients`` and
    ``input_coefficients`` are F_1..F_n (n, p, p) and G_1..G_n (n, p, m) from w_{k+1}.
    """
    order, p, _ = output_coefficients.shape
    state = np.zeros(order * p)
    state[:p] = output  # Eq. (54)
    for i in range(2, order + 1):  # Eq. (55), 1-based i as printed
        block = np.zeros(p)
        for j in range(1, order - i + 2):
            block -= output_coefficients[i + j - 2] @ past_outputs[j - 1]
            block += input_coefficients[i + j - 2] @ past_inputs[j - 1]
        state[(i - 1) * p : i * p] = block
    return state


def bocf_matrices(
    output_coefficients: np.ndarray, input_coefficients: np.ndarray, output_feedback_gain: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Ahat, Bhat, Chat) of Eqs. (56)-(57); ``output_feedback_gain`` is Kbar (m x p) or None."""
    order, p, _ = output_coefficients.shape
    m = input_coefficients.shape[2]
    n = order * p
    a0 = np.zeros((n, n))
    a0[:, :p] = -output_coefficients.reshape(n, p)
    a0[: n - p, p:] += np.eye(n - p)
    b_hat = input_coefficients.reshape(n, m)
    c_hat = np.zeros((p, n))
    c_hat[:, :p] = np.eye(p)
    if output_feedback_gain is not None:
        a0 = a0 + b_hat @ output_feedback_gain @ c_hat
    return a0, b_hat, c_hat
