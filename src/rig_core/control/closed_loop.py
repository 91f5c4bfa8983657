"""Run the slip controller in closed loop with any :class:`rig_core.plant.Plant`, without ROS.

The loop is the one the topics close: the plant reports a frame, the controller answers with a
torque that the plant applies from the next frame (one frame of transport delay, as in
docs/interfaces.md). The friction condition of the open-loop inputs plays the operator's
``/rig/friction_condition`` command: the controller's reference follows it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from rig_core.control.law import SlipController
from rig_core.control.reference import BrakeTrigger, FrictionReference
from rig_core.plant import (
    CONTACT_FIELDS,
    MAX_POINTS_PER_WHEEL,
    N_WHEELSETS,
    FrameOutput,
    Plant,
    PlantInputs,
)

FloatArray = npt.NDArray[np.float64]
_ADH = CONTACT_FIELDS.index("adhesion_coefficient")
_ACTIVE = CONTACT_FIELDS.index("active")
_NORMAL = CONTACT_FIELDS.index("normal_force")
_FX = CONTACT_FIELDS.index("creep_force_longitudinal")


@dataclass(frozen=True)
class ClosedLoopTrace:
    """Time series of a closed-loop run, one row per output frame (shapes (n,) or (n, 2)).

    Attributes:
        time: frame time [s].
        slip: the plant's wheelset slip [-] (its own 1 - omega r0 / v).
        slip_estimate: the controller's estimate [-] (NaN where not trusted).
        slip_reference: reference tracked [-] (NaN while not braking).
        torque: brake torque commanded [N m].
        adhesion: longitudinal adhesion coefficient per wheelset, sum |F_x| / sum N of its
            wheels' active contact points [-].
        speed: mean roller surface speed [m/s].
        braking: braking on (bool).
        healthy: the plant stayed healthy to the end; fault: its fault text.
    """

    time: FloatArray
    slip: FloatArray
    slip_estimate: FloatArray
    slip_reference: FloatArray
    torque: FloatArray
    adhesion: FloatArray
    speed: FloatArray
    braking: npt.NDArray[np.bool_]
    healthy: bool
    fault: str


def wheelset_adhesion(out: FrameOutput) -> FloatArray:
    """Longitudinal adhesion coefficient per wheelset: sum |F_x| / sum N over active points."""
    res = np.full(N_WHEELSETS, np.nan)
    c = out.contacts
    per_ws = 2 * MAX_POINTS_PER_WHEEL
    for w in range(N_WHEELSETS):
        rows = c[w * per_ws:(w + 1) * per_ws]
        act = rows[:, _ACTIVE] > 0.5
        n = float(np.sum(rows[act, _NORMAL]))
        if n > 0.0:
            res[w] = float(np.sum(np.abs(rows[act, _FX]))) / n
    return res


def run_closed_loop(
    *,
    plant: Plant,
    controller: SlipController,
    reference: FrictionReference,
    trigger: BrakeTrigger,
    inputs_at: Callable[[float], PlantInputs],
    duration: float,
) -> ClosedLoopTrace:
    """Reset ``plant`` and run it for ``duration`` s with the controller closing the loop.

    ``inputs_at(t)`` gives the open-loop inputs (roller speed set point, friction condition per
    wheel, external forces); their brake torque is replaced by the controller's.
    """
    dt = plant.frame_period
    n = round(duration / dt)
    out = plant.reset()
    controller.reset()
    torque = np.zeros(N_WHEELSETS)
    rr = controller.config.roller_radius
    last_friction: list[int] | None = None
    cols = {k: np.full((n, N_WHEELSETS), np.nan) for k in
            ("slip", "slip_estimate", "slip_reference", "torque", "adhesion")}
    time = np.zeros(n)
    speed = np.zeros(n)
    braking_log = np.zeros(n, dtype=bool)
    k_done = 0
    for k in range(n):
        inputs = inputs_at(out.sim_time)
        friction = [int(f) for f in inputs.friction]
        if friction != last_friction:
            for wheel, cond in enumerate(friction):
                reference.apply(wheel=wheel, condition=cond)
            last_friction = friction
        inputs.brake_torque = torque.copy()
        out = plant.advance(1, inputs)
        if not out.healthy:
            break
        v = float(np.mean(out.roller_speed)) * rr
        braking = trigger.update(v)
        refs = reference.wheelset_references()
        torque = controller.step(
            dt=dt, wheelset_speed=out.wheelset_speed, roller_speed=out.roller_speed,
            slip_reference=refs, braking=braking,
        )
        time[k] = out.sim_time
        speed[k] = v
        braking_log[k] = braking
        cols["slip"][k] = out.wheelset_slip
        cols["slip_estimate"][k] = controller.slip_estimate
        cols["slip_reference"][k] = refs if braking else np.nan
        cols["torque"][k] = torque
        cols["adhesion"][k] = wheelset_adhesion(out)
        k_done = k + 1
    s = slice(0, k_done)
    return ClosedLoopTrace(
        time=time[s], speed=speed[s], braking=braking_log[s],
        healthy=bool(out.healthy), fault=out.fault,
        **{key: val[s] for key, val in cols.items()},
    )
