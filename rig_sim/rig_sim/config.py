"""Parameters of the ``rig_sim`` node: declaration (types, descriptions, ranges) and validation.

Every parameter is declared with a ``ParameterDescriptor`` (numeric ranges are enforced by
rclpy; string choices are checked here). :func:`declare_config` returns a frozen
:class:`SimConfig` or raises :class:`ConfigError` whose message names the parameter, the value
and the allowed range, before the node creates a single publisher.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any, Literal, cast

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.exceptions import ParameterException
from rclpy.node import Node

from rig_core.pacing import SafeState


class ConfigError(ValueError):
    """A bad parameter value; the message names the parameter, the value and the allowed range."""


class Mode(enum.Enum):
    """How the loop is paced."""

    REALTIME = "realtime"  # absolute deadlines of the monotonic clock, one frame per period
    FAST = "fast"  # as fast as the machine allows, /clock published
    LOCKSTEP = "lockstep"  # each control period waits for the controller's answer


@dataclass(frozen=True, slots=True)
class SimConfig:
    """Validated parameters of the node (units in the field names' descriptions)."""

    variant: Literal["realtime", "full"]
    scenario: str
    model_parameters: str
    mode: Mode
    frame_period: float
    contact_rate_divider: int
    stream_depth: int
    command_timeout: float
    safe_state: SafeState
    max_brake_torque: float
    lockstep_timeout: float
    lockstep_start_timeout: float
    start_subscribers: int
    lockstep_divider: int
    lockstep_lag: int
    lockstep_spin: float
    publish_clock: bool
    duration: float
    exit_when_done: bool
    diagnostics_rate: float
    max_backlog_frames: int
    realtime_priority: int
    spin_margin: float
    statistics_warmup: float


@dataclass(frozen=True, slots=True)
class _Spec:
    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()
    #: numeric range open at the low end (value must be > lo), checked here.
    lo_open: bool = False


VARIANTS = ("realtime", "full")

_SPECS: tuple[_Spec, ...] = (
    _Spec("variant", "realtime", "model variant", choices=VARIANTS),
    _Spec("scenario", "braking", "scenario name (rig_core.model.list_scenarios())"),
    _Spec("model_parameters", "", "rig parameter YAML file ('' = the core's default file)"),
    _Spec("mode", "realtime", "pacing mode", choices=tuple(m.value for m in Mode)),
    _Spec(
        "frame_period",
        0.001,
        "output frame period [s]; must equal the model's step_size * steps_per_frame",
        0.0001,
        0.1,
    ),
    _Spec("contact_rate_divider", 10, "publish /rig/contacts every N-th frame", 1, 10000),
    _Spec(
        "stream_depth", 1000,
        "history depth of the stream QoS (1 kHz topics): a reliable reader that falls behind "
        "by more samples than this loses the oldest ones",
        1, 10000,
    ),
    _Spec(
        "command_timeout",
        0.05,
        "a brake command older than this [s] of plant time puts the rig in the safe state",
        0.001,
        60.0,
    ),
    _Spec(
        "safe_state",
        "release",
        "safe state on a stale brake command",
        choices=tuple(s.value for s in SafeState),
    ),
    _Spec(
        "max_brake_torque",
        100.0,
        "brake commands above this torque [N m] are rejected",
        0.0,
        10000.0,
        lo_open=True,
    ),
    _Spec(
        "lockstep_timeout",
        1.0,
        "lockstep: wall time [s] to wait for the controller's answer before the safe state",
        0.001,
        600.0,
    ),
    _Spec(
        "lockstep_start_timeout",
        30.0,
        "lockstep: wall time [s] to wait for a controller (matched endpoints) before starting",
        0.0,
        3600.0,
    ),
    _Spec(
        "start_subscribers",
        0,
        "any mode: before frame 1 wait (up to lockstep_start_timeout) until this many "
        "subscribers listen to /rig/state, so recorder and monitor see the first frame",
        0,
        64,
    ),
    _Spec("lockstep_divider", 1, "lockstep: frames per control period", 1, 1000),
    _Spec(
        "lockstep_lag",
        0,
        "lockstep: frame k+1 waits for the answer to frame k - lag (0: to the last state; "
        "1: pipelined, the answer to k is applied from frame k+2)",
        0,
        10,
    ),
    _Spec(
        "lockstep_spin",
        0.0,
        "lockstep: poll for the controller's answer this long [s] before blocking (saves a "
        "thread wake-up per frame, for up to that much CPU per frame; 0: block at once)",
        0.0,
        0.1,
    ),
    _Spec("publish_clock", True, "publish /clock in fast and lockstep modes"),
    _Spec(
        "duration",
        0.0,
        "simulated time [s] after which the loop stops (0 = run until shut down)",
        0.0,
        1.0e7,
    ),
    _Spec("exit_when_done", False, "exit (code 0) when the duration is reached"),
    _Spec("diagnostics_rate", 1.0, "periodic /diagnostics rate [Hz]", 0.01, 100.0),
    _Spec(
        "max_backlog_frames",
        100,
        "realtime: frames of backlog caught up before the schedule is re-anchored",
        1,
        100000,
    ),
    _Spec(
        "realtime_priority",
        0,
        "SCHED_FIFO priority of the loop thread in realtime mode (0: normal scheduling; "
        "needs CAP_SYS_NICE or an rtprio limit, else a warning)",
        0,
        99,
    ),
    _Spec(
        "spin_margin",
        0.0,
        "realtime: wake this long [s] before each frame and busy-wait the rest (absorbs late "
        "timer wake-ups on a virtual machine at the cost of that much CPU per frame; 0: sleep "
        "to the frame start); must be below frame_period",
        0.0,
        0.001,
    ),
    _Spec(
        "statistics_warmup",
        0.0,
        "simulated time [s] before late frames and loop latency are counted (start-up)",
        0.0,
        1.0e6,
    ),
)


def _range_text(spec: _Spec) -> str:
    if spec.choices:
        return "one of " + ", ".join(repr(c) for c in spec.choices)
    if spec.lo is not None:
        left = "(" if spec.lo_open else "["
        return f"{left}{spec.lo:g}, {spec.hi:g}]"
    return f"a {type(spec.default).__name__}"


def _descriptor(spec: _Spec) -> ParameterDescriptor:
    desc = ParameterDescriptor(name=spec.name, description=spec.description)
    if isinstance(spec.default, bool):
        desc.type = ParameterType.PARAMETER_BOOL
    elif isinstance(spec.default, int):
        desc.type = ParameterType.PARAMETER_INTEGER
        if spec.lo is not None and spec.hi is not None:
            desc.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi))]
    elif isinstance(spec.default, float):
        desc.type = ParameterType.PARAMETER_DOUBLE
        if spec.lo is not None and spec.hi is not None:
            desc.floating_point_range = [
                FloatingPointRange(from_value=float(spec.lo), to_value=float(spec.hi))
            ]
    else:
        desc.type = ParameterType.PARAMETER_STRING
        if spec.choices:
            desc.additional_constraints = "one of " + ", ".join(spec.choices)
    return desc


def _override_value(node: Node, name: str) -> Any:
    overrides = getattr(node, "_parameter_overrides", {})
    param = overrides.get(name)
    return None if param is None else param.value


def declare_config(node: Node, *, scenarios: tuple[str, ...] | None = None) -> SimConfig:
    """Declare every parameter on ``node`` and return the validated configuration.

    Args:
        node: the node to declare on.
        scenarios: allowed scenario names (None: not checked here).

    Raises:
        ConfigError: on the first bad value (type, range or choice).
    """
    values: dict[str, Any] = {}
    for spec in _SPECS:
        try:
            param = node.declare_parameter(spec.name, spec.default, _descriptor(spec))
        except ParameterException as exc:
            value = _override_value(node, spec.name)
            raise ConfigError(
                f"parameter {spec.name}={value!r} invalid: allowed {_range_text(spec)} "
                f"({spec.description}); rclpy says: {exc}"
            ) from exc
        value = param.value
        if spec.choices and value not in spec.choices:
            raise ConfigError(
                f"parameter {spec.name}={value!r} invalid: allowed {_range_text(spec)}"
            )
        if spec.lo_open and spec.lo is not None and not value > spec.lo:
            raise ConfigError(f"parameter {spec.name}={value!r} out of range {_range_text(spec)}")
        values[spec.name] = value
    if scenarios is not None and values["scenario"] not in scenarios:
        raise ConfigError(
            f"parameter scenario={values['scenario']!r} invalid: allowed one of "
            + ", ".join(repr(s) for s in scenarios)
        )
    if not values["spin_margin"] < values["frame_period"]:
        raise ConfigError(
            f"parameter spin_margin={values['spin_margin']!r} out of range: must be below "
            f"frame_period={values['frame_period']!r}"
        )
    return SimConfig(
        variant=cast(Literal["realtime", "full"], values["variant"]),
        scenario=str(values["scenario"]),
        model_parameters=str(values["model_parameters"]),
        mode=Mode(values["mode"]),
        frame_period=float(values["frame_period"]),
        contact_rate_divider=int(values["contact_rate_divider"]),
        stream_depth=int(values["stream_depth"]),
        command_timeout=float(values["command_timeout"]),
        safe_state=SafeState(values["safe_state"]),
        max_brake_torque=float(values["max_brake_torque"]),
        lockstep_timeout=float(values["lockstep_timeout"]),
        lockstep_start_timeout=float(values["lockstep_start_timeout"]),
        start_subscribers=int(values["start_subscribers"]),
        lockstep_divider=int(values["lockstep_divider"]),
        lockstep_lag=int(values["lockstep_lag"]),
        lockstep_spin=float(values["lockstep_spin"]),
        publish_clock=bool(values["publish_clock"]),
        duration=float(values["duration"]),
        exit_when_done=bool(values["exit_when_done"]),
        diagnostics_rate=float(values["diagnostics_rate"]),
        max_backlog_frames=int(values["max_backlog_frames"]),
        realtime_priority=int(values["realtime_priority"]),
        spin_margin=float(values["spin_margin"]),
        statistics_warmup=float(values["statistics_warmup"]),
    )


def parameter_table() -> list[tuple[str, str, str, str]]:
    """(name, default, allowed, description) of every parameter, for the documentation."""
    return [(s.name, repr(s.default), _range_text(s), s.description) for s in _SPECS]
