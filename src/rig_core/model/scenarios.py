"""Scenarios: open-loop inputs over time, defined in ``config/scenarios.yaml``.

A scenario fixes the roller speed profile (initial speed, constant rate, floor), piecewise
constant brake torques and friction conditions, external force pulses on named bodies, and
optionally a quasi-static actuator that displaces one position DOF (a stiff spring to the rig
frame whose anchor ramps to the target displacement).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from rig_core.model.errors import ParameterError
from rig_core.model.layout import BODY_NAMES, STATE_INDEX
from rig_core.model.parameters import safe_load
from rig_core.plant import FloatArray, FrictionCondition, PlantInputs

_CONDITIONS = {"dry": FrictionCondition.DRY, "wet": FrictionCondition.WET}


@dataclass(frozen=True, slots=True)
class ForcePulse:
    """External force [N] (body axes x, y, z) on ``body`` from ``start`` for ``duration`` s."""

    body: str
    start: float
    duration: float
    force: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class Actuator:
    """Quasi-static displacement of state ``dof`` (a position name) by ``displacement``.

    The anchor ramps linearly from 0 at ``start`` to ``displacement`` at ``start + ramp``.
    """

    dof: str
    displacement: float
    start: float
    ramp: float
    stiffness: float
    damping: float

    def setpoint(self, t: float) -> float:
        """Anchor position at time t [m or rad]."""
        if t <= self.start:
            return 0.0
        return self.displacement * min(1.0, (t - self.start) / self.ramp)


@dataclass(frozen=True, slots=True)
class Scenario:
    """One open-loop scenario (see the module docstring)."""

    name: str
    description: str
    duration: float
    initial_speed: float
    speed_rate: float
    speed_floor: float
    brake_times: tuple[float, ...]
    brake_torques: tuple[tuple[float, float], ...]
    friction_times: tuple[float, ...]
    friction_conditions: tuple[tuple[int, int, int, int], ...]
    forces: tuple[ForcePulse, ...]
    actuator: Actuator | None

    def speed_at(self, t: float) -> float:
        """Roller surface speed set point at time t [m/s]."""
        return max(self.speed_floor, self.initial_speed + self.speed_rate * t)

    @staticmethod
    def _segment(times: Sequence[float], t: float) -> int:
        i = 0
        for k, tk in enumerate(times):
            if t >= tk:
                i = k
        return i

    def inputs_at(self, t: float) -> PlantInputs:
        """Open-loop plant inputs at time t [s] (``external_force`` None while no pulse acts)."""
        torque = np.array(self.brake_torques[self._segment(self.brake_times, t)], dtype=float)
        fr = np.array(
            self.friction_conditions[self._segment(self.friction_times, t)], dtype=np.int64
        )
        ext = None  # no force acting (most frames): nothing to build or check
        for f in self.forces:
            if f.start <= t < f.start + f.duration:
                if ext is None:
                    ext = np.zeros((len(BODY_NAMES), 3))
                ext[BODY_NAMES.index(f.body)] += f.force
        return PlantInputs(
            brake_torque=torque,
            roller_speed_setpoint=self.speed_at(t),
            friction=fr,
            external_force=ext,
        )

    def brake_matrix(self, times: FloatArray) -> FloatArray:
        """Brake torques [n, 2] at the given times (vectorised inputs for batch runs)."""
        idx = np.searchsorted(np.asarray(self.brake_times), times, side="right") - 1
        return np.asarray(self.brake_torques, dtype=float)[np.clip(idx, 0, None)]


def default_scenario_path() -> Path:
    """Path of the packaged scenario file."""
    return Path(str(resources.files("rig_core") / "config" / "scenarios.yaml"))


def _num(name: str, key: str, v: Any, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not lo <= float(v) <= hi:
        raise ParameterError(
            f"scenario {name}: {key} = {v!r} outside the allowed range [{lo:g}, {hi:g}]"
        )
    return float(v)


def _schedule(
    name: str, key: str, raw: Any, field: str, parse: Any
) -> tuple[list[float], list[Any]]:
    if not isinstance(raw, list) or not raw:
        raise ParameterError(f"scenario {name}: {key} must be a non-empty list")
    times: list[float] = []
    vals: list[Any] = []
    for i, item in enumerate(raw):
        if not isinstance(item, Mapping) or set(item) != {"t", field}:
            raise ParameterError(f"scenario {name}: {key}[{i}] = {item!r} needs keys t, {field}")
        t = _num(name, f"{key}[{i}].t", item["t"], 0.0, 1e5)
        if times and t <= times[-1]:
            raise ParameterError(f"scenario {name}: {key}[{i}].t = {t} must increase")
        times.append(t)
        vals.append(parse(f"{key}[{i}].{field}", item[field]))
    if times[0] != 0.0:
        raise ParameterError(f"scenario {name}: {key}[0].t = {times[0]} must be 0")
    return times, vals


_KEYS = {"description", "duration", "speed", "brake", "friction", "forces", "actuator"}


def parse_scenario(name: str, tree: Mapping[str, Any]) -> Scenario:
    """Validate one scenario entry.

    Raises:
        ParameterError: naming the scenario, key, value and allowed range.
    """
    extra = set(tree) - _KEYS
    if extra:
        raise ParameterError(
            f"scenario {name}: unknown key(s) {sorted(extra)}; allowed {sorted(_KEYS)}"
        )
    duration = _num(name, "duration", tree.get("duration"), 1e-3, 1e4)
    speed = tree.get("speed", {})
    if not isinstance(speed, Mapping) or not set(speed) <= {"initial", "rate", "floor"}:
        raise ParameterError(f"scenario {name}: speed = {speed!r} needs initial[, rate, floor]")
    v0 = _num(name, "speed.initial", speed.get("initial"), 0.0, 40.0)
    rate = _num(name, "speed.rate", speed.get("rate", 0.0), -20.0, 20.0)
    floor = _num(name, "speed.floor", speed.get("floor", 0.0), 0.0, 40.0)

    def torque(key: str, v: Any) -> tuple[float, float]:
        if not isinstance(v, list) or len(v) != 2:
            raise ParameterError(f"scenario {name}: {key} = {v!r} must be [front, rear] in N m")
        return (_num(name, key, v[0], 0.0, 1e3), _num(name, key, v[1], 0.0, 1e3))

    def cond(key: str, v: Any) -> tuple[int, int, int, int]:
        vals = v if isinstance(v, list) else [v] * 4
        if len(vals) != 4 or any(str(c).lower() not in _CONDITIONS for c in vals):
            raise ParameterError(
                f"scenario {name}: {key} = {v!r} must be dry|wet or a list of 4 of them"
            )
        c = [int(_CONDITIONS[str(x).lower()]) for x in vals]
        return (c[0], c[1], c[2], c[3])

    bt, bv = _schedule(
        name, "brake", tree.get("brake", [{"t": 0.0, "torque": [0.0, 0.0]}]), "torque", torque
    )
    ft, fv = _schedule(
        name, "friction", tree.get("friction", [{"t": 0.0, "condition": "dry"}]), "condition", cond
    )
    forces: list[ForcePulse] = []
    for i, f in enumerate(tree.get("forces", []) or []):
        if not isinstance(f, Mapping) or set(f) != {"body", "start", "duration", "force"}:
            raise ParameterError(f"scenario {name}: forces[{i}] needs body, start, duration, force")
        if f["body"] not in BODY_NAMES:
            raise ParameterError(
                f"scenario {name}: forces[{i}].body = {f['body']!r}; "
                f"allowed: {', '.join(BODY_NAMES)}"
            )
        vec = f["force"]
        if not isinstance(vec, list) or len(vec) != 3:
            raise ParameterError(f"scenario {name}: forces[{i}].force must be [x, y, z] in N")
        forces.append(
            ForcePulse(
                body=str(f["body"]),
                start=_num(name, f"forces[{i}].start", f["start"], 0.0, 1e4),
                duration=_num(name, f"forces[{i}].duration", f["duration"], 0.0, 1e4),
                force=(
                    _num(name, f"forces[{i}].force", vec[0], -1e5, 1e5),
                    _num(name, f"forces[{i}].force", vec[1], -1e5, 1e5),
                    _num(name, f"forces[{i}].force", vec[2], -1e5, 1e5),
                ),
            )
        )
    act = None
    if tree.get("actuator") is not None:
        ra = tree["actuator"]
        keys = {"dof", "displacement", "start", "ramp", "stiffness", "damping"}
        if not isinstance(ra, Mapping) or set(ra) != keys:
            raise ParameterError(f"scenario {name}: actuator needs keys {sorted(keys)}")
        if ra["dof"] not in STATE_INDEX or "_rate" in ra["dof"] or "." not in ra["dof"]:
            raise ParameterError(f"scenario {name}: actuator.dof = {ra['dof']!r} is not a position")
        act = Actuator(
            dof=str(ra["dof"]),
            displacement=_num(name, "actuator.displacement", ra["displacement"], -0.05, 0.05),
            start=_num(name, "actuator.start", ra["start"], 0.0, 1e4),
            ramp=_num(name, "actuator.ramp", ra["ramp"], 1e-3, 1e4),
            stiffness=_num(name, "actuator.stiffness", ra["stiffness"], 0.0, 1e8),
            damping=_num(name, "actuator.damping", ra["damping"], 0.0, 1e6),
        )
    return Scenario(
        name=name,
        description=str(tree.get("description", "")),
        duration=duration,
        initial_speed=v0,
        speed_rate=rate,
        speed_floor=floor,
        brake_times=tuple(bt),
        brake_torques=tuple(bv),
        friction_times=tuple(ft),
        friction_conditions=tuple(fv),
        forces=tuple(forces),
        actuator=act,
    )


def _load_all(path: str | Path | None) -> dict[str, Any]:
    p = Path(path) if path is not None else default_scenario_path()
    try:
        tree = safe_load(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ParameterError(f"cannot read scenario file {p}: {exc}") from exc
    if not isinstance(tree, Mapping) or not isinstance(tree.get("scenarios"), Mapping):
        raise ParameterError(f"{p}: needs a top-level 'scenarios' mapping")
    return dict(tree["scenarios"])


def list_scenarios(path: str | Path | None = None) -> tuple[str, ...]:
    """Names of the scenarios in the file (default: the packaged one)."""
    return tuple(_load_all(path))


def load_scenario(name: str, path: str | Path | None = None) -> Scenario:
    """Load and validate scenario ``name``.

    Raises:
        ParameterError: unknown name (listing the known ones) or invalid entry.
    """
    all_ = _load_all(path)
    if name not in all_:
        raise ParameterError(f"unknown scenario {name!r}; known: {', '.join(all_)}")
    tree = all_[name]
    if not isinstance(tree, Mapping):
        raise ParameterError(f"scenario {name}: must be a mapping")
    return parse_scenario(name, tree)
