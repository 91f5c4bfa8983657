"""The state layout of the multibody model, written down once.

Kinematics: small displacements and small rotations of every body about a fixed nominal
reference position (a roller rig does not travel), so the mass matrix is constant and diagonal
and all the nonlinearity sits in the forces. Spin angles never enter: the wheelset and roller
spins are carried as rates only.

State vector ``x`` (float64[N_STATE]) = [positions q | velocities v | drive integrals]:

* q: one entry per constrained-free position DOF of the mobile bodies (``POSITION_DOFS``),
  in [m] for translations x, y, z and [rad] for the small rotations roll, pitch, yaw
  (roll about x positive lifts the left side, yaw about z positive turns the nose left);
* v: the rates of q in the same order ([m/s], [rad/s]), then the spin rates of the two
  wheelsets and of the four rollers [rad/s] (positive for forward running);
* the speed-error integrals of the four roller drives [rad].

Table 2 of Shrestha et al. (2020) fixes the constraints: car body x, roll, pitch = 0; bolster
and side frames 6 DOF; wheelset pitch fixed (its spin is the braking DOF); rollers only spin.

Index names are generated from this table: ``STATE_INDEX["wheelset_front.y"]`` and the
generated module constants (``IDX_WHEELSET_FRONT_Y``, ``IDX_WHEELSET_FRONT_Y_RATE``, ...).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

#: Mobile bodies carrying position DOFs, in order; also the rows of PlantInputs.external_force.
BODY_NAMES: tuple[str, ...] = (
    "car_body",
    "bolster",
    "side_frame_left",
    "side_frame_right",
    "wheelset_front",
    "wheelset_rear",
)
N_BODIES = len(BODY_NAMES)
BODY_CAR, BODY_BOLSTER, BODY_SF_LEFT, BODY_SF_RIGHT, BODY_WS_FRONT, BODY_WS_REAR = range(6)
#: Pseudo body index for elements attached to the rig frame (ground).
GROUND = -1

#: Generalized coordinates of a rigid body, in the order of the 6-vectors used by the kernels.
GENERALIZED: tuple[str, ...] = ("x", "y", "z", "roll", "pitch", "yaw")
GEN_UNITS: tuple[str, ...] = ("m", "m", "m", "rad", "rad", "rad")

#: Free position DOFs per body (Table 2 of the paper).
BODY_DOFS: dict[str, tuple[str, ...]] = {
    "car_body": ("y", "z", "yaw"),
    "bolster": GENERALIZED,
    "side_frame_left": GENERALIZED,
    "side_frame_right": GENERALIZED,
    "wheelset_front": ("x", "y", "z", "roll", "yaw"),
    "wheelset_rear": ("x", "y", "z", "roll", "yaw"),
}

SPIN_NAMES: tuple[str, ...] = (
    "wheelset_front.spin_rate",
    "wheelset_rear.spin_rate",
    "roller_0.spin_rate",
    "roller_1.spin_rate",
    "roller_2.spin_rate",
    "roller_3.spin_rate",
)
DRIVE_NAMES: tuple[str, ...] = tuple(f"roller_{k}.drive_integral" for k in range(4))


@dataclass(frozen=True, slots=True)
class StateEntry:
    """One entry of the state vector."""

    index: int
    name: str
    unit: str
    description: str


def _build() -> tuple[StateEntry, ...]:
    entries: list[StateEntry] = []
    positions = [(b, d) for b in BODY_NAMES for d in BODY_DOFS[b]]
    for body, dof in positions:
        unit = GEN_UNITS[GENERALIZED.index(dof)]
        entries.append(
            StateEntry(len(entries), f"{body}.{dof}", unit, f"{body} {dof} displacement")
        )
    for body, dof in positions:
        unit = GEN_UNITS[GENERALIZED.index(dof)] + "/s"
        entries.append(StateEntry(len(entries), f"{body}.{dof}_rate", unit, f"{body} {dof} rate"))
    for name in SPIN_NAMES:
        entries.append(StateEntry(len(entries), name, "rad/s", "spin rate, > 0 forward running"))
    for name in DRIVE_NAMES:
        entries.append(StateEntry(len(entries), name, "rad", "integral of the drive speed error"))
    return tuple(entries)


STATE: tuple[StateEntry, ...] = _build()
STATE_INDEX: dict[str, int] = {e.name: e.index for e in STATE}
N_STATE = len(STATE)
#: Number of position DOFs (= number of their rates).
N_Q = sum(len(d) for d in BODY_DOFS.values())
#: First velocity index.
V0 = N_Q
#: Spin rates: wheelset w at SPIN0 + w, roller k at ROLLER0 + k.
SPIN0 = 2 * N_Q
ROLLER0 = SPIN0 + 2
DRIVE0 = ROLLER0 + 4
N_VEL = N_Q + 6
assert DRIVE0 + 4 == N_STATE


def _const_name(name: str) -> str:
    return "IDX_" + name.replace(".", "_").upper()


#: Generated constant names, e.g. IDX_WHEELSET_FRONT_Y -> index.
INDEX_CONSTANTS: dict[str, int] = {_const_name(e.name): e.index for e in STATE}
globals().update(INDEX_CONSTANTS)


def position_map() -> npt.NDArray[np.int64]:
    """Map (body, generalized coordinate) -> index in q, or -1 where constrained.

    Returns:
        int64[N_BODIES, 6]; the rate of a position at index i sits at V0 + i.
    """
    out = np.full((N_BODIES, 6), -1, dtype=np.int64)
    for b, body in enumerate(BODY_NAMES):
        for dof in BODY_DOFS[body]:
            out[b, GENERALIZED.index(dof)] = STATE_INDEX[f"{body}.{dof}"]
    return out


def index(name: str) -> int:
    """Index of a named state entry.

    Raises:
        KeyError: with the list of valid names when ``name`` is unknown.
    """
    try:
        return STATE_INDEX[name]
    except KeyError:
        raise KeyError(f"unknown state name {name!r}; valid: {', '.join(STATE_INDEX)}") from None


def markdown_table() -> str:
    """The state layout as a Markdown table (used by docs/model.md)."""
    lines = ["| index | name | unit | meaning |", "|---|---|---|---|"]
    lines += [f"| {e.index} | `{e.name}` | {e.unit} | {e.description} |" for e in STATE]
    return "\n".join(lines)


if __name__ == "__main__":
    print(markdown_table())
