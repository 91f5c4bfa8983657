"""Iwnicki similitude of the rig, Table 1 of Shrestha et al. (2020), as code.

The rig is a 1:4 scale (scale factor d = 4) of a 26.5 t axle-load freight bogie. Table 1 gives
the factor of each quantity as a power of 1/d. Quantities the table does not list follow from
it by dimensional analysis and are marked ``derived`` (time = length / velocity = 1, so
frequencies are unscaled and angles are unscaled; rotational stiffness = torque / angle).

Note (stated in docs/model.md): gravity is not scaled, so the rig's dead loads are what its
masses weigh (mass scale 1/64), not the force law's 1/256.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping

from rig_core.model.errors import ParameterError


class Quantity(enum.Enum):
    """Kinds of physical quantity (their exponents are in ``EXPONENT``)."""

    LENGTH = "length"  # Table 1 "Dimension"
    AREA = "area"  # Table 1
    VOLUME = "volume"  # Table 1
    MASS = "mass"  # Table 1
    VELOCITY = "velocity"  # Table 1
    ACCELERATION = "acceleration"  # Table 1
    FORCE = "force"  # Table 1
    TORQUE = "torque"  # Table 1
    STIFFNESS = "stiffness"  # Table 1 (translational, N/m)
    DAMPING = "damping"  # Table 1 (translational, N s/m)
    INERTIA = "inertia"  # Table 1 (moment of inertia)
    ROTATIONAL_STIFFNESS = "rotational_stiffness"  # derived: torque / angle
    ROTATIONAL_DAMPING = "rotational_damping"  # derived: torque * time / angle
    TIME = "time"  # derived: length / velocity
    DIMENSIONLESS = "dimensionless"  # angles, friction coefficients, ratios


#: Exponent n of the factor (1/d)**n for each quantity.
EXPONENT: Mapping[Quantity, int] = {
    Quantity.LENGTH: 1,
    Quantity.AREA: 2,
    Quantity.VOLUME: 3,
    Quantity.MASS: 3,
    Quantity.VELOCITY: 1,
    Quantity.ACCELERATION: 1,
    Quantity.FORCE: 4,
    Quantity.TORQUE: 5,
    Quantity.STIFFNESS: 3,
    Quantity.DAMPING: 3,
    Quantity.INERTIA: 5,
    Quantity.ROTATIONAL_STIFFNESS: 5,
    Quantity.ROTATIONAL_DAMPING: 5,
    Quantity.TIME: 0,
    Quantity.DIMENSIONLESS: 0,
}

#: The rig's scale factor d (1:4).
RIG_SCALE = 4.0


def factor(quantity: Quantity, *, scale: float = RIG_SCALE) -> float:
    """Similitude factor model/full-scale of ``quantity`` for scale ``scale`` (d).

    Raises:
        ParameterError: if scale is not in [1, 100].
    """
    if not 1.0 <= scale <= 100.0:
        raise ParameterError(f"similitude scale = {scale!r} outside the allowed range [1, 100]")
    return float((1.0 / scale) ** EXPONENT[quantity])


def to_model(value: float, quantity: Quantity, *, scale: float = RIG_SCALE) -> float:
    """Convert a full-scale value (SI) to the scaled rig (SI)."""
    return value * factor(quantity, scale=scale)


def to_full_scale(value: float, quantity: Quantity, *, scale: float = RIG_SCALE) -> float:
    """Convert a scaled-rig value (SI) back to full scale (SI)."""
    return value / factor(quantity, scale=scale)


def quantity_from_name(name: str) -> Quantity:
    """Parse a quantity name as written in the parameter file ("stiffness", "mass", ...).

    Raises:
        ParameterError: naming the value and the allowed names.
    """
    try:
        return Quantity[name.strip().upper()]
    except KeyError:
        allowed = ", ".join(q.name.lower() for q in Quantity)
        raise ParameterError(f"unknown similitude quantity {name!r}; allowed: {allowed}") from None
