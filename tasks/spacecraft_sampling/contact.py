"""Contact laws of papers/000 Sec. II, applied by the task (not MuJoCo's soft contact).

Sign conventions: ``y`` is the sampler height above the surface (negative =
penetration), ``y_dot`` its vertical velocity. The normal force ``F_c`` is
positive while the surface pushes the sampler up; it is clipped at zero, so
the surface never pulls (no adhesion) — the paper's Eq. (27) goes negative
during restitution when unclipped.
"""

from __future__ import annotations

import enum

import numpy as np

#: Width of the regularization band of Eq. (29), m/s.
FRICTION_REGULARIZATION_SPEED_M_S = 1e-4


class ContactModel(str, enum.Enum):
    KELVIN_VOIGT = "kelvin_voigt"
    HUNT_CROSSLEY = "hunt_crossley"


def kelvin_voigt_force(y: float, y_dot: float, stiffness: float, damping: float) -> float:
    """Eq. (27): F_c = -k_s y - c_s y_dot while in contact (y < 0), clipped at F_c >= 0."""
    if y >= 0.0:
        return 0.0
    return max(0.0, -stiffness * y - damping * y_dot)


def hunt_crossley_force(
    y: float, y_dot: float, stiffness: float, restitution: float, impact_velocity: float
) -> float:
    """Eq. (28): F_c = k_s (-y)^(3/2) (1 + 3(1 - c_r)/2 * y_dot / y_dot_0), clipped at F_c >= 0.

    ``impact_velocity`` is y_dot_0, the vertical velocity at first contact of
    the current contact event (negative while descending). While pressing in
    (y_dot < 0) the ratio y_dot / y_dot_0 is positive and the damping term adds
    force; during restitution (y_dot > 0) it removes force. This is Hunt and
    Crossley's damping factor 3(1 - e)/2 (not Lankarani-Nikravesh's
    3(1 - e^2)/4 nor Flores' 8(1 - e)/(5e)).
    """
    if y >= 0.0:
        return 0.0
    if impact_velocity >= 0.0:
        raise ValueError(f"impact velocity y_dot_0 must be negative, got {impact_velocity}")
    force = stiffness * (-y) ** 1.5 * (1.0 + 1.5 * (1.0 - restitution) * y_dot / impact_velocity)
    return max(0.0, force)


def regularized_coulomb_friction(
    x_dot: float,
    contact_force: float,
    friction_coefficient: float,
    regularization_speed: float = FRICTION_REGULARIZATION_SPEED_M_S,
) -> float:
    """Eq. (29): F_f = -mu F_c sgn(x_dot) min(|x_dot| / 1e-4, 1)."""
    ratio = min(abs(x_dot) / regularization_speed, 1.0)
    return -friction_coefficient * contact_force * ratio * float(np.sign(x_dot))


def friction_damping_coefficient(
    contact_force: float,
    friction_coefficient: float,
    regularization_speed: float = FRICTION_REGULARIZATION_SPEED_M_S,
) -> float:
    """Slope of Eq. (29) inside its regularization band: mu F_c / 1e-4 (N s/m).

    Inside the band Eq. (29) is a linear damper of this coefficient. With
    F_c = 25 N it is 1.25e5 N s/m on a sampler of ~1.8 kg effective mass, a
    time constant of ~15 us: the task integrates it implicitly (MuJoCo's Euler
    integrator treats joint damping implicitly) instead of with ~5 us steps.
    """
    return friction_coefficient * contact_force / regularization_speed
