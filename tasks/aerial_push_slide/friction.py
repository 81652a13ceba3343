"""Stick-slip friction between the rubber ball and the wall: a bristle model.

MuJoCo's contact friction has one coefficient (static = sliding) and, in a
prototype on this machine, made a sliding ball chatter (normal force swinging
by 5-6 N, contact lost on most steps) while a stuck ball crept
(REFERENCE.md, "What a MuJoCo prototype of this platform showed"). What gave
believable stick-slip there, and what this task uses: a *frictionless* MuJoCo
contact (condim 1) for the normal direction, plus this tangential model
applied by the task on the ball every physics step.

The model is a single-bristle, reset-integrator friction law (Haessig and
Friedland, "On the modeling and simulation of friction", J. Dyn. Syst. Meas.
Control 113(3), 1991; the elastic-bristle picture of Dahl and of the LuGre
model, Canudas de Wit et al., IEEE TAC 40(3), 1995) with separate static and
sliding coefficients:

* the bristle root ("anchor") ``a`` is a point on the surface; the bristle
  deflection is ``z = x - a`` with ``x`` the contact point, both in surface
  coordinates (x_S, y_S);
* **stick**: ``F = -k z - c v``, magnitude capped at ``mu_s N``; when the
  spring part ``k |z|`` exceeds ``mu_s N`` the contact breaks away;
* **slide**: the anchor is dragged so that ``|z| <= mu_k N / k``, giving
  ``|F| = mu_k N`` opposite to the deflection (which trails the motion);
* a sliding contact re-sticks when its tangential speed drops below
  ``stick_speed``; leaving contact (``N <= 0``) resets the bristle and a new
  touchdown roots it at the touchdown point.

Breakaway therefore happens at ``mu_s N`` and sliding friction is
``mu_k N``; with ``mu_s > mu_k`` the transition has the stick-slip force drop.
The force is computed from the state at the start of a physics step and held
over it (explicit): stable for ``k dt^2 / m_eff`` far below 1 (2000 N/m with
the ball's effective mass of a few hundred grams at 2 ms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from interaction_bench.tasks.aerial_push_slide import parameters as P


@dataclass(frozen=True)
class FrictionParameters:
    """Coefficients of the bristle model (defaults: ``parameters``)."""

    static_coefficient: float = P.STATIC_FRICTION_COEFFICIENT
    sliding_coefficient: float = P.SLIDING_FRICTION_COEFFICIENT
    stiffness_N_per_m: float = P.BRISTLE_STIFFNESS_N_PER_M
    damping_N_s_per_m: float = P.BRISTLE_DAMPING_N_S_PER_M
    stick_speed_m_s: float = P.STICK_SPEED_M_S


@dataclass
class BristleState:
    """Bristle root on the surface (surface coordinates), slip flag, contact flag."""

    anchor_m: np.ndarray = field(default_factory=lambda: np.zeros(2))
    sliding: bool = False
    in_contact: bool = False

    def reset(self) -> None:
        self.anchor_m = np.zeros(2)
        self.sliding = False
        self.in_contact = False


def bristle_friction(
    state: BristleState,
    position_m: np.ndarray,
    velocity_m_s: np.ndarray,
    normal_force_N: float,
    params: FrictionParameters,
) -> np.ndarray:
    """Tangential friction force on the ball (surface coordinates, 2-vector).

    Updates ``state`` in place. ``position_m`` / ``velocity_m_s`` are the
    contact point's tangential position and velocity relative to the surface,
    ``normal_force_N`` the (non-negative) normal contact force.
    """
    if normal_force_N <= 0.0:
        state.in_contact = False
        state.sliding = False
        state.anchor_m = np.array(position_m, dtype=float)
        return np.zeros(2)
    if not state.in_contact:
        state.in_contact = True
        state.sliding = False
        state.anchor_m = np.array(position_m, dtype=float)
    k = params.stiffness_N_per_m
    deflection = position_m - state.anchor_m
    magnitude = math.hypot(deflection[0], deflection[1])
    speed = math.hypot(velocity_m_s[0], velocity_m_s[1])
    if state.sliding and speed < params.stick_speed_m_s:
        state.sliding = False
    static_limit = params.static_coefficient * normal_force_N
    if not state.sliding and k * magnitude > static_limit:
        state.sliding = True
    if state.sliding:
        max_deflection = params.sliding_coefficient * normal_force_N / k
        if magnitude > max_deflection:
            deflection = deflection * (max_deflection / magnitude)
            state.anchor_m = position_m - deflection
        return -k * deflection
    force = -k * deflection - params.damping_N_s_per_m * np.asarray(velocity_m_s, dtype=float)
    force_magnitude = math.hypot(force[0], force[1])
    if force_magnitude > static_limit:
        force = force * (static_limit / force_magnitude)
    return force
